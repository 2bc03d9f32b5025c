"""``dde controllability SPEC``: the controllability report along a spec's nominal trajectory."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def controllability(
    spec: Annotated[Path, typer.Argument(help="a spec with an lqr controller and a reference")],
    overrides: Annotated[list[str] | None, typer.Option("--set", "-s")] = None,
    method: Annotated[str, typer.Option(help="staircase | pbh | svd | scaled")] = "staircase",
    every: Annotated[float, typer.Option(help="report every this many seconds")] = 1.0,
    basis: Annotated[bool, typer.Option(help="print the uncontrollable directions")] = True,
) -> None:
    """Rank of the controllability matrix (3.37) over time, controllable dimension, basis."""
    import math

    import numpy as np

    from dde.control.controllability import controllability_rank, kalman_decomposition
    from dde.errors import SpecError
    from dde.run.assemble import build
    from dde.spec import load_spec

    if not (math.isfinite(every) and every > 0):
        typer.echo(f"error: --every: must be a finite number of seconds > 0 (got {every})",
                   err=True)
        raise typer.Exit(2)
    try:
        raw = load_spec(spec, overrides or [])
        if isinstance(raw.get("controller"), dict) and raw["controller"].get("type") == "lqr":
            # the linearization along the nominal is what is reported: one gain at t = 0
            # instead of a whole frozen or Riccati schedule (21.6 s on fig-5.14)
            raw["controller"] = {**raw["controller"], "flavour": "constant"}
        b = build(raw)
    except SpecError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    ctrl = b.experiment.controller
    if not hasattr(ctrl, "A_seq"):
        typer.echo("error: controller: needs type lqr with a reference (the nominal trajectory)",
                   err=True)
        raise typer.Exit(2)
    names = b.experiment.fos.state_names
    t = ctrl.t_grid
    step = max(1, int(round(every / (t[1] - t[0])))) if len(t) > 1 else 1
    typer.echo(f"{b.spec.name}: n = {len(names)} states, m = {b.experiment.fos.nu} inputs, "
               f"method {method}")
    typer.echo(f"{'t [s]':>8} {'rank':>5} {'naive':>6}  singular values of [B, AB, …] (max/min)")
    for k in range(0, len(t), step):
        try:
            r = controllability_rank(ctrl.A_seq[k], ctrl.B_seq[k], method=method)
        except ValueError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from None
        sv = np.asarray(r.singular_values)
        span = f"{sv.max():.2e}/{sv[sv > 0].min():.2e}" if sv.size else "-"
        typer.echo(f"{t[k]:8.2f} {r.rank:5d} {r.naive_rank:6d}  {span}")
    if basis:
        dec = kalman_decomposition(ctrl.A_seq[0], ctrl.B_seq[0], state_names=names)
        typer.echo(f"controllable dimension at t = 0: {dec.c} of {len(names)}")
        typer.echo("uncontrollable directions (largest state weights):")
        for d in dec.uncontrollable_directions():
            typer.echo(f"  {d.label}")

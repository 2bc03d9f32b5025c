"""``dde optimize SPEC``: optimal open-loop inputs by direct collocation (registered on the
typer app in :mod:`pipeline.cli.main`; the work is :mod:`pipeline.optimize.problem`).

Exit codes: 0 solved and replayed, 2 invalid spec or ``optimize:`` section (the field
is named), 3 IPOPT failed (status printed; the best iterate kept with complete = false)
or the replay failed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def _err(msg: str) -> None:
    typer.echo(msg, err=True)


def optimize(
    spec: Annotated[Path, typer.Argument(help="experiment spec (YAML) with an optimize: section")],
    overrides: Annotated[list[str] | None, typer.Option("--set", "-s", help="key.sub=value")]
    = None,
    out: Annotated[Path | None, typer.Option(help="output folder (default results/<name>, "
                                           "results/<name>+<hash> with -s overrides)")]
    = None,
    force: Annotated[bool, typer.Option(help="solve again even if up to date")] = False,
    quick: Annotated[bool, typer.Option(help="the optimize.quick settings (coarser mesh)")]
    = False,
    no_replay: Annotated[bool, typer.Option("--no-replay", help="skip the dde run replay")]
    = False,
) -> None:
    """Solve the spec's optimal-control problem (collocation + IPOPT), write
    optimization.h5, inputs.csv, replay.yaml, and verify the optimum by replaying it with
    dde run (CVODES) into replay/."""
    from pipeline.errors import SimulationFailure, SpecError
    from pipeline.optimize.problem import optimize_spec
    from pipeline.spec import load_spec

    try:
        res = optimize_spec(load_spec(spec, overrides or []), out, force, quick,
                            replay=not no_replay, variant=bool(overrides))
    except SpecError as exc:
        _err(f"error: {exc}")
        raise typer.Exit(2) from None
    except SimulationFailure as exc:
        _err(f"optimization failed: {exc}")
        for k, v in exc.diagnostics.items():
            _err(f"  {k}: {v}")
        if exc.partial:
            _err(f"  best iterate kept (complete = false) in {exc.partial}")
        raise typer.Exit(3) from None
    except KeyboardInterrupt:
        _err("interrupted")
        raise typer.Exit(130) from None
    i = res.info
    if res.skipped:
        typer.echo(f"{res.name}: up to date in {res.folder}; use --force to solve again")
        return
    line = (f"{res.name}: {i['status']} in {i['iterations']} IPOPT iterations "
            f"({i['solve_s']:.2f} s), objective {i['objective']:.6g}, T = {i['t_final']:.6g} s")
    if "bisection" in i:
        lo, hi = i["bisection_bracket"]
        line += (f"; minimum time by bisection: {len(i['bisection'])} fixed-T problems, "
                 f"T* in ({lo:.6g}, {hi:.6g}] s")
    if "replay_position_error" in i:
        line += (f"; replay position error {i['replay_position_error']:.3g} m "
                 f"(optimizer {i['optimizer_position_error']:.3g} m)")
    typer.echo(line + f"; wrote {res.folder}")

"""``dde optimize SPEC``: optimal open-loop inputs by direct collocation (registered on the
typer app in :mod:`dde.cli.main`; the kind is :mod:`dde.optimize.kind`).

Exit codes (the same for every command, :func:`dde.cli.options.exit_codes`): 0 solved
and replayed, 2 invalid spec or ``optimize:`` section (the field is named), 3 IPOPT failed
or the replay failed (status printed; the best iterate kept in ``<name>-failed/``, the
previous optimum untouched), 130 interrupted (nothing written).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def optimize(
    spec: Annotated[Path, typer.Argument(help="experiment spec (YAML) with an optimize: section")],
    overrides: Annotated[list[str] | None, typer.Option("--set", "-s", help="key.sub=value")]
    = None,
    out: Annotated[Path | None, typer.Option(help="output folder (default results/<name>, "
                                           "results/<name>+<hash> with -s overrides)")]
    = None,
    results: Annotated[Path, typer.Option(
        "--results", help="the results root of the default folder")] = Path("results"),
    force: Annotated[bool, typer.Option(help="solve again even if up to date")] = False,
    quick: Annotated[bool, typer.Option(help="the optimize.quick settings (coarser mesh)")]
    = False,
    no_replay: Annotated[bool, typer.Option("--no-replay", help="skip the dde run replay")]
    = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q")] = False,
) -> None:
    """Solve the spec's optimal-control problem (collocation + IPOPT), write
    optimization.h5, inputs.csv, replay.yaml, and verify the optimum by replaying it with
    dde run (CVODES) into replay/."""
    from dde.cli.launch import launch
    from dde.cli.options import exit_codes

    asked = ["dde", "optimize", str(spec), *(a for o in overrides or [] for a in ("-s", o)),
             *(["--out", str(out)] if out is not None else []),
             *(["--results", str(results)] if str(results) != "results" else []),
             *(["--force"] if force else []),
             *(["--quick"] if quick else []), *(["--no-replay"] if no_replay else [])]
    with exit_codes("optimization failed", partial="best iterate"):
        launch(spec, overrides or [], out, force, None, quiet, asked, quick=quick,
               extra={"replay": not no_replay}, kind="optimization", results=results)

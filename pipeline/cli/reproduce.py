"""``dde reproduce``: every thesis experiment, figure and table (registered on the app in
:mod:`dde.cli.main`)."""

from __future__ import annotations

from typing import Annotated

import typer


def reproduce(
    jobs: Annotated[int, typer.Option("--jobs", "-j", min=1, help="worker processes")] = 2,
    quick: Annotated[bool, typer.Option(help="shortened horizons (a smoke test)")] = False,
    thesis_only: Annotated[bool, typer.Option(
        "--thesis-only", help="leave out the studies beyond the thesis (ext-* specs, "
        "sweeps and entries)")] = False,
    check_figures: Annotated[bool, typer.Option(
        "--check-figures", help="only check that every figure and table exists")] = False,
    debug: Annotated[bool, typer.Option(
        "--debug", help="print the traceback of every failed figure or run")] = False,
    figures: Annotated[str | None, typer.Option(
        "--figures", help="also vector copies of every figure beside its PNG: svg, pdf or "
                          "svg,pdf (make reproduce FIGURES=svg)")] = None,
) -> None:
    """Run every spec in experiments/ (up-to-date ones skipped), draw every thesis figure
    and table into results/, write results/REPRODUCTION.md. Exits 1 if anything failed
    (one line per failure; tracebacks only with --debug) and ends with the tally of
    verdicts."""
    import os

    from dde.figures.style import FORMATS_VAR, figure_formats
    from dde.reproduce.build import report_figure_check
    from dde.reproduce.build import reproduce as build

    if figures is not None:
        os.environ[FORMATS_VAR] = figures
    try:
        figure_formats()
    except ValueError as exc:
        typer.echo(f"error: --figures: {exc}", err=True)
        raise typer.Exit(2) from None

    raise typer.Exit(report_figure_check() if check_figures
                     else build(jobs, quick, thesis_only, debug))

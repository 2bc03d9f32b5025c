"""One run from the command line, whatever its kind (``dde run``, ``dde optimize``): load
the spec, prepare its job, run it through :func:`dde.run.job.run_one` with a
progress bar, print the kind's one-line summary."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import typer

CONSOLE = [False]  # set by dde.cli.main.main(): this process is the dde command


def spec_folder(spec: str | Path) -> Path:
    """The folder a spec file's relative file names are read from (``thesis:NAME``: the
    shipped experiments)."""
    from dde.spec import thesis

    return Path(thesis.resolve(spec)).resolve().parent


def launch(spec: Path, overrides: list[str], out: Path | None, force: bool,
           recording: bool | None, quiet: bool, asked: list[str], *,
           quick: bool = False, extra: Mapping[str, Any] | None = None,
           kind: str | None = None, results: Path | None = None,
           strict: bool = False) -> None:
    """Run ``spec`` (see the module docstring); ``asked`` is the command it stands for
    (recorded as provenance when not run from the ``dde`` command itself); ``kind``: the
    kind the command runs (``dde optimize``: optimization), else any; ``strict``: a
    result with warnings is exit 3 (as a missed ``outputs.expect`` always is)."""
    from dde.cli.options import check_folder
    from dde.errors import SpecError
    from dde.run.job import JobOptions, prepare, run_one
    from dde.spec import load_spec
    from dde.spec.kinds import kind_of

    check_folder(out, "out")  # before anything is created on disk
    check_folder(results, "--results", last_is_destination=False)
    raw = load_spec(spec, overrides)
    chosen = kind_of(raw)
    if kind is not None and chosen.name != kind:
        from dde.spec.kinds import KINDS

        wanted = KINDS.get(kind)
        raise SpecError(wanted.section or kind, f"is required for dde {Path(asked[1]).name} "
                        f"(this spec is a {chosen.name}: run it with dde run)")
    if quick:
        raw = chosen.quick(raw)
    job = prepare(raw, JobOptions(recording, spec_folder(spec), dict(extra or {}),
                                  strict=strict))
    invocation = {"argv": ["dde", *sys.argv[1:]] if CONSOLE[0] else asked,
                  "spec": str(spec), "overrides": list(overrides)}
    run = dict(out=out, force=force, variant=bool(overrides), invocation=invocation,
               results_root=Path(results) if results is not None else Path("results"))
    if quiet:
        res = run_one(job, **run)
    else:
        from rich.progress import (
            BarColumn,
            Progress,
            SpinnerColumn,
            TextColumn,
            TimeElapsedColumn,
        )

        total = job.progress_total
        columns = ([BarColumn(), TextColumn("{task.completed:.1f}/{task.total:.1f} s "
                                            "simulated")] if total is not None
                   else [SpinnerColumn(), TextColumn(f"{job.kind.name} running")])
        with Progress(TextColumn("[bold]{task.description}"), *columns, TimeElapsedColumn(),
                      transient=True) as bar:
            task = bar.add_task(job.name, total=total)
            res = run_one(job, progress=lambda t: bar.update(task, completed=t), **run)
    if res.skipped:
        typer.echo(f"{res.name}: up to date (spec_hash {res.key}) in {res.folder}; "
                   "use --force to rerun")
    elif not quiet:
        typer.echo(job.kind.describe(res))

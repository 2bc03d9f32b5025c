"""``dde sweep``: the command (registered on the typer app in :mod:`dde.cli.main`).

Exit codes: 0 every run complete, 2 invalid sweep or spec (the field is named),
3 at least one run failed (recorded in the sweep table), 130 interrupted.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

SWEEP_SET_HELP = ("key=value override for every run; key=v1,v2,... or key=range(a,b,step) or "
                  "key=linspace(a,b,n) adds a grid axis; key=uniform(a,b) (loguniform, normal, "
                  "choice) a distribution for --method random|lhs")


def _err(msg: str) -> None:
    typer.echo(msg, err=True)


def _check_options(count, seed, method, scheduler, results: str) -> None:
    """The options the backend check leaves (dde.batch.sweep.check_backend_options),
    checked before anything is created on disk (exit 2 naming the option)."""
    from dde.cli import options
    from dde.errors import SpecError
    from dde.spec.sweep import METHODS

    options.check_positive_int(count, "--count")
    options.check_positive_int(seed, "--seed", 0)
    if method is not None and method not in METHODS:
        raise SpecError("--method", "not one of the valid choices", method, list(METHODS))
    options.check_scheduler(scheduler)
    if "://" not in str(results):  # a local folder
        options.check_folder(Path(results), "--results", last_is_destination=False)
    else:  # a URL: a persistent protocol (memory:// vanishes with the process)
        from dde.batch.store import check_url

        check_url(str(results))


def _check_points(spec: Path, overrides: list[str], n: int) -> None:
    """The sweep's points (command-line axes included) within the spec's budget."""
    from dde.errors import SpecError
    from dde.spec import load_spec
    from dde.spec.limits import LimitsSection, check_sweep_points
    from dde.spec.sweep import split_overrides

    raw = load_spec(spec, split_overrides(overrides)[0])
    try:
        limits = LimitsSection.model_validate(raw.get("limits") or {})
    except ValueError:
        raise SpecError("limits", "invalid (dde validate names the field)") from None
    check_sweep_points(n, limits)


def sweep(
    spec: Annotated[Path, typer.Argument(help="experiment spec (YAML), with or without sweep:")],
    overrides: Annotated[list[str] | None,
                         typer.Option("--set", "-s", help=SWEEP_SET_HELP)] = None,
    jobs: Annotated[int | None, typer.Option("--jobs", "-j",
                                             help="local worker processes (default: cores)")]
    = None,
    scheduler: Annotated[str | None, typer.Option(
        help="run on a Dask cluster, e.g. tcp://host:8786 (workers return the outputs; "
             "no shared file system needed)")] = None,
    dask_local: Annotated[int | None, typer.Option(
        "--dask-local", help="run on a Dask LocalCluster of N workers on 127.0.0.1")] = None,
    method: Annotated[str | None, typer.Option(help="grid|random|lhs|monte_carlo")] = None,
    count: Annotated[int | None, typer.Option(help="number of random/LHS draws")] = None,
    seed: Annotated[int | None, typer.Option(help="seed of the random/LHS draws")] = None,
    name: Annotated[str | None, typer.Option(help="sweep name (default sweep.name, else "
                                                  "<spec name>-sweep): results/<name>/")] = None,
    results: Annotated[str, typer.Option(
        help="results root: a folder, or an fsspec URL (s3://bucket/prefix, file:///...)")]
    = "results",
    out: Annotated[str | None, typer.Option(
        "--out", help="the sweep's own folder, as given (default: <results>/<name>, or "
                      "<results>/<name>+<short sweep key> for a sweep changed by -s)")]
    = None,
    recording: Annotated[bool | None, typer.Option(
        "--recording/--no-recording", help="also write recording.rrd per run (default off)")]
    = None,
    rerun: Annotated[bool, typer.Option("--rerun", hidden=True,
                                        help="deprecated: --recording")] = False,
    force: Annotated[bool, typer.Option(help="run finished points again too")] = False,
    dry_run: Annotated[bool, typer.Option("--dry-run", help="list the points, run nothing")]
    = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar")] = False,
    shared_results: Annotated[bool, typer.Option(
        "--shared-results", help="Dask workers write into the results folder themselves "
                                 "(needs it at the same path on every worker: NFS)")] = False,
) -> None:
    """Run a parameter sweep: results/<name>/runs/<spec_hash>/ and sweep.parquet|csv.

    A sweep changed on the command line (-s axes or overrides, --method, --count, --seed)
    goes to results/<name>+<short sweep key>/ unless --name or --out names its folder: two
    sweeps of one spec over different axes keep two tables."""
    from dde.batch.sweep import check_backend_options, plan_sweep, run_sweep
    from dde.cli.options import check_folder, exit_codes
    from dde.cli.vocabulary import recording_choice

    with exit_codes(interrupted="interrupted: finished runs are kept; run the same command "
                    "again to resume"):
        recording = recording_choice(recording, rerun, "--rerun", True)
        check_backend_options(jobs, scheduler, dask_local, shared_results)
        _check_options(count, seed, method, scheduler, results)
        if out is not None and "://" not in out:
            check_folder(Path(out), "--out")
        plan = plan_sweep(spec, overrides or [], method=method, count=count, seed=seed,
                          name=name)
        _check_points(spec, overrides or [], len(plan.runs))  # limits.sweep_points
        if dry_run:
            typer.echo(f"{plan.name}: {len(plan.runs)} points, {len(plan.unique())} distinct "
                       f"runs ({plan.definition.method}) -> "
                       f"{out if out is not None else f'{results}/{plan.folder_name}'}")
            for r in plan.runs:
                shown = "  ".join(f"{k}={v!r}" for k, v in r.values.items())
                typer.echo(f"  {r.index:>5}  {r.spec_hash}  {shown}")
            return
        res = run_sweep(plan, results, jobs=jobs, scheduler=scheduler, dask_local=dask_local,
                        recording=bool(recording), force=force, progress=not quiet,
                        shared_results=shared_results, out=out)
    recompiled = ("; a run recompiled the model!" if res.recompiled else "")
    typer.echo(f"{res.name}: {res.total} points, {res.ran} ran, {res.cached} up to date, "
               f"{res.failed} failed, {res.errors} errors in {res.wall_s:.1f} s "
               f"[{res.backend}]{recompiled} -> {res.folder}/sweep.parquet")
    if not res.ok:
        bad = res.table[res.table["status"].isin(["failed", "error"])]
        for _, row in bad.head(10).iterrows():
            first = str(row["error"]).strip().splitlines()[0] if row["error"] else ""
            _err(f"  run {row['run']} {row['status']}: {first}")
        raise typer.Exit(3)

"""``dde runs``: the results under ``results/`` listed (name, key, canonical or override,
overrides, status, key metrics, age) with filters, and ``dde runs diff A B``: the spec and
metric differences of two runs (registered in :mod:`dde.cli.main`; the reading is
:mod:`dde.run.listing`)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any

import typer

APP = typer.Typer(name="runs", invoke_without_command=True, no_args_is_help=False,
                  help="List the runs under results/ (filters: --name, --kind, --status, "
                       "--origin, --since), or compare two: dde runs diff A B.")


def _err(msg: str) -> None:
    typer.echo(msg, err=True)


@APP.callback()
def runs(
    ctx: typer.Context,
    results: Annotated[Path, typer.Option("--results", help="the results root")]
    = Path("results"),
    name: Annotated[str | None, typer.Option(
        "--name", help="a glob on the spec name or the folder (fig-4.*, *+3f2a*)")] = None,
    kind: Annotated[str | None, typer.Option(
        help="simulation, optimization, sweep, or a plugin's kind")] = None,
    status: Annotated[str | None, typer.Option(help="ok | failed | incomplete")] = None,
    origin: Annotated[str | None, typer.Option(
        help="canonical (the spec as written) | override (changed by -s, or --out) | "
             "sweep | point (a sweep's run: with --points)")] = None,
    since: Annotated[str | None, typer.Option(
        help="modified within this long: 90s, 15m, 2h, 3d, 1w")] = None,
    points: Annotated[bool, typer.Option(
        "--points", help="also every point of every sweep")] = False,
    metric: Annotated[list[str] | None, typer.Option(
        "--metric", "-m", help="the metrics shown (names or globs; default: the "
                               "constraint and energy checks, then model metrics)")] = None,
    sort: Annotated[str, typer.Option(help="folder | age | name | a metric's name")]
    = "folder",
    as_json: Annotated[bool, typer.Option("--json", help="one JSON object per run")] = False,
) -> None:
    """List the results under --results (default results/): one line per run with its
    name, key (spec_hash), canonical or override, overrides, status, key metrics and age;
    sweeps as one line each (their points with --points)."""
    if ctx.invoked_subcommand is not None:
        return
    import time

    from dde.run.listing import ORIGINS, STATUSES, parse_duration, render, scan, select

    if status is not None and status not in STATUSES:
        _err(f"error: --status: one of {', '.join(STATUSES)} (got {status!r})")
        raise typer.Exit(2)
    if origin is not None and origin not in ORIGINS:
        _err(f"error: --origin: one of {', '.join(ORIGINS)} (got {origin!r})")
        raise typer.Exit(2)
    try:
        since_s = parse_duration(since) if since is not None else None
    except ValueError as exc:
        _err(f"error: --since: {exc}")
        raise typer.Exit(2) from None
    if results.exists() and not results.is_dir():
        _err(f"error: --results: {results} is not a folder")
        raise typer.Exit(2)
    now = time.time()
    entries = select(scan(results, points=points or origin == "point"), name=name, kind=kind,
                     status=status, origin=origin, since_s=since_s, now=now)
    if sort == "age":
        entries.sort(key=lambda e: -e.modified if math.isfinite(e.modified) else math.inf)
    elif sort == "name":
        entries.sort(key=lambda e: (e.name, e.folder))
    elif sort != "folder":
        def by_metric(e):
            v = e.metrics.get(sort)
            ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            return (not ok, v if ok else 0.0)

        entries.sort(key=by_metric)
    if as_json:
        for e in entries:
            typer.echo(json.dumps({**e.as_dict(), "age_s": e.age_s(now)}, default=str))
        return
    if not entries:
        typer.echo(f"no runs under {results}" + (" matching the filters" if any(
            (name, kind, status, origin, since)) else ""))
        return
    for text in render(entries, metric, now):
        typer.echo(text)
    typer.echo(f"{len(entries)} runs under {results}")


@APP.command("diff")
def diff_cmd(
    a: Annotated[str, typer.Argument(help="a run: its folder, name or key prefix")],
    b: Annotated[str, typer.Argument(help="the other run")],
    results: Annotated[Path, typer.Option("--results", help="the results root")]
    = Path("results"),
    rtol: Annotated[float, typer.Option(
        help="metrics whose relative difference is at most this are not shown")] = 0.0,
    all_metrics: Annotated[bool, typer.Option(
        "--all", help="every metric, also the equal ones, and the timings")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="print JSON")] = False,
) -> None:
    """The differences of two runs: their spec (every key whose value differs, dotted),
    their metrics (a, b, b − a), and the code each ran."""
    from dde.errors import SpecError
    from dde.run.listing import cell, diff

    if not (math.isfinite(rtol) and rtol >= 0):
        _err(f"error: --rtol: a number >= 0 (got {rtol})")
        raise typer.Exit(2)
    try:
        d = diff(a, b, results)
    except SpecError as exc:
        _err(f"error: {exc}")
        raise typer.Exit(2) from None
    metrics = d.metrics if all_metrics else d.changed_metrics(rtol)
    if as_json:
        typer.echo(json.dumps({"a": d.a.as_dict(), "b": d.b.as_dict(),
                               "spec": {k: list(v) for k, v in d.spec.items()},
                               "metrics": {k: list(v) for k, v in metrics.items()},
                               "timings": {k: list(v) for k, v in d.timings.items()},
                               "code": {k: list(v) for k, v in d.code.items()}},
                              default=str, indent=1))
        return
    typer.echo(f"a: {d.a.folder}  ({d.a.kind}, key {d.a.key}, {d.a.origin}, {d.a.status})")
    typer.echo(f"b: {d.b.folder}  ({d.b.kind}, key {d.b.key}, {d.b.origin}, {d.b.status})")
    if d.a.key == d.b.key:
        typer.echo("same key: the same spec and code (the same result)")
    typer.echo(f"spec: {len(d.spec)} difference{'s' if len(d.spec) != 1 else ''}")
    for k, (x, y) in d.spec.items():
        typer.echo(f"  {k}: {_value(x)} -> {_value(y)}")
    typer.echo(f"metrics: {len(metrics)} {'shown' if all_metrics else 'different'}")
    if metrics:
        width = max(len(k) for k in metrics)
        for k, (x, y) in metrics.items():
            delta = ""
            if _num(x) and _num(y):
                delta = f"  ({y - x:+.4g}" + (f", {(y - x) / abs(x):+.2%})" if x else ")")
            typer.echo(f"  {k.ljust(width)}  {cell(x):>12} -> {cell(y):<12}{delta}")
    code = {k: v for k, v in d.code.items() if v[0] != v[1]}
    if code:
        typer.echo("code: " + ", ".join(f"{k} {x} -> {y}" for k, (x, y) in code.items()))
    if all_metrics and d.timings:
        typer.echo("timings [s]: " + ", ".join(
            f"{k.removesuffix('_s')} {cell(x)} -> {cell(y)}" for k, (x, y) in
            d.timings.items()))


def _num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _value(v: Any) -> str:
    if v is None:
        return "(absent)"
    return json.dumps(v, default=str) if isinstance(v, dict | list) else str(v)

"""``dde reproduce`` (``make reproduce``): run every spec in experiments/ (skipping
up-to-date ones) on the crash-tolerant local pool, every shipped sweep, then draw every
thesis figure and table and write results/REPRODUCTION.md (:mod:`dde.reproduce.report`).

    dde reproduce [--jobs N] [--quick] [--thesis-only] [--check-figures] [--debug]

``--thesis-only`` leaves out the studies beyond the thesis (specs and sweeps named
``ext-*``, registry entries whose key holds ``ext-``: the optimizations, the Monte-Carlo
sweeps, closed-loop Dubins following), which take most of a cold run's time.

Exit 1 if any run, sweep, figure or table failed; each failure is one line on stderr
and in REPRODUCTION.md (``--debug`` prints the tracebacks too). The progress bars name
the experiments running and the figure being drawn; the last line is the tally of
verdicts.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

EXPERIMENTS = Path("experiments")
RESULTS = Path("results")
QUICK_FRACTION = 0.25


def discover(root: Path = EXPERIMENTS) -> list[Path]:
    """Every single-run spec (files whose name starts with '_' are bases; sweeps apart)."""
    return sorted(p for p in root.rglob("*.yaml")
                  if not p.name.startswith("_") and "sweeps" not in p.relative_to(root).parts[:-1])


SWEEPS = EXPERIMENTS / "sweeps"


def is_beyond_spec(path: Path) -> bool:
    """A spec or sweep of a study beyond the thesis (``experiments/ext-*.yaml``,
    ``experiments/sweeps/ext-*.yaml``)."""
    return Path(path).stem.startswith("ext-")


def run_sweeps(jobs: int, quick: bool, thesis_only: bool = False) -> list[tuple[str, str, str]]:
    """Every shipped sweep (experiments/sweeps/), resumable: finished points are skipped
    (``thesis_only``: not the ``ext-*`` ones)."""
    from dde.batch.sweep import plan_from_raw, plan_sweep, run_sweep
    from dde.errors import SpecError

    out = []
    for path in sorted(SWEEPS.glob("*.yaml")) if SWEEPS.is_dir() else []:
        if thesis_only and is_beyond_spec(path):
            continue
        try:
            # design=False: the workers design each structure's representative anyway
            # (warm-up); a design error is then that point's error row, reported below
            plan = (plan_from_raw(quick_sweep(path), design=False, base_dir=path.parent)
                    if quick else plan_sweep(path, design=False))
            res = run_sweep(plan, RESULTS, jobs=jobs, progress=True)
            status = "failed" if res.failed or res.errors else "ran" if res.ran else "skipped"
            out.append((str(path), status, f"{res.name}: {res.ran} runs made, {res.cached} "
                        f"up to date, {res.failed + res.errors} failed"))
        except SpecError as exc:
            out.append((str(path), "failed", str(exc)))
        except Exception as exc:  # noqa: BLE001 - reported, never a traceback
            out.append((str(path), "failed", f"{type(exc).__name__}: {exc}"))
    return out


QUICK_AXIS = 3  # values per grid axis in QUICK mode: first, middle, last
QUICK_DRAWS = 1  # draws of a random / lhs / Monte-Carlo sweep in QUICK mode


def _thin(axes: dict, where: str) -> None:
    from dde.spec.sweep import parse_axis

    for key, value in axes.items():
        values = parse_axis(value, f"{where}.{key}")
        if len(values) > QUICK_AXIS:
            axes[key] = [values[0], values[len(values) // 2], values[-1]]


def quick_sweep(path: Path) -> dict:
    """The raw sweep spec of a QUICK run (a smoke test of the sweep and its figure, not
    its numbers): the spec's kind's QUICK version (a simulation's horizon shortened to
    QUICK_FRACTION; an optimization's ``optimize.quick``), every grid axis thinned to its
    first, middle and last value, and a sampled sweep (random, lhs, monte_carlo) cut to
    QUICK_DRAWS draws (of the same distributions and seed) per grid point."""
    from dde.spec import load_spec
    from dde.spec.kinds import kind_of
    from dde.spec.sweep import SAMPLING

    raw = load_spec(path)
    raw = kind_of(raw).quick(raw, QUICK_FRACTION)
    section = raw.get("sweep") or {}
    if section.get("method", "grid") in SAMPLING:
        _thin(section.get("grid") or {}, "sweep.grid")
        if section.get("count") is not None:
            section["count"] = min(int(section["count"]), QUICK_DRAWS)
    else:
        _thin(section.get("parameters") or {}, "sweep.parameters")
    return raw


def _task(path: Path, quick: bool, libraries: frozenset[str]
          ) -> tuple[str, str, tuple | None, int]:
    """(path, message, task, priority): the executor task of one spec and its kind's
    priority, or None when it is up to date or invalid (then the message says which)."""
    from dde.errors import SpecError
    from dde.io.store import is_up_to_date
    from dde.run.job import JobOptions, prepare
    from dde.spec import load_spec
    from dde.spec.kinds import kind_of

    try:
        raw = load_spec(path)
        if quick:
            raw = kind_of(raw).quick(raw, QUICK_FRACTION)
        base_dir = str(Path(path).resolve().parent)
        job = prepare(raw, JobOptions(None, Path(base_dir)))  # cheap: keyed, nothing built
    except SpecError as exc:
        return str(path), f"failed: {exc}", None, 0
    folder = RESULTS / job.name
    if is_up_to_date(folder, job.key, need=job.needs, canonical=True):
        return str(path), "skipped", None, job.kind.priority
    if is_up_to_date(folder, job.key):  # put there by --out with overrides: run it again
        print(f"rerunning {folder}: not the canonical result of {path} (canonical: false "
              "in its run.json, a run with overrides)", file=sys.stderr)
    options = {"recording": None, "base_dir": base_dir, "canonical_only": True}
    return str(path), "", (raw, str(folder), job.key, options, False, libraries), \
        job.kind.priority


def _running(order: list[str], done: set[str], jobs: int) -> str:
    """The experiments on the workers now: the pool hands runs out in submission order,
    ``jobs`` at a time, so they are the first ``jobs`` not finished."""
    names = [Path(n).stem for n in order if n not in done][:jobs]
    return ", ".join(names)


def run_all(jobs: int, quick: bool, thesis_only: bool = False) -> list[tuple[str, str, str]]:
    """Every spec not up to date, whatever its kind, on the crash-tolerant pool that sweeps
    use (a run that kills its worker is pinned on itself and the others finish), the
    kinds of higher priority first (a long optimization starts beside the short runs).
    The progress bar names the experiments running. ``thesis_only``: not the ``ext-*``
    specs."""
    from rich.progress import Progress

    from dde.batch.executors import PoolBackend
    from dde.simulate import compiled

    out, tasks, paths = [], [], {}
    libraries = compiled.snapshot()  # every run on the tiers present at the start
    for path in discover():
        if thesis_only and is_beyond_spec(path):
            continue
        name, msg, task, priority = _task(path, quick, libraries)
        if task is None:
            status = "skipped" if msg == "skipped" else "failed"
            out.append((name, status, str(RESULTS / path.stem) if status == "skipped"
                        else msg.removeprefix("failed: ")))
        else:
            tasks.append((priority, len(tasks), task))
            paths[task[2]] = name
    if not tasks:
        return sorted(out)
    tasks = [t for _, _, t in sorted(tasks, key=lambda p: (-p[0], p[1]))]
    workers = max(1, min(jobs, len(tasks)))
    backend = PoolBackend(workers, [], None, libraries)
    order, done = [paths[t[2]] for t in tasks], set()
    interrupted = True
    try:
        with Progress(transient=False) as bar:
            job = bar.add_task(f"experiments ({len(out)} up to date): running "
                               f"{_running(order, done, workers)}", total=len(tasks))
            for task, oc in backend.run(tasks):
                name = paths[task[2]]
                done.add(name)
                status = {"ok": "ran"}.get(oc["status"], "failed")
                msg = oc["folder"] if status == "ran" else oc["error"].strip()
                out.append((name, status, msg))
                now = _running(order, done, workers)
                bar.update(job, advance=1, description=(
                    f"experiments: {Path(name).stem} {status}"
                    + (f"; running {now}" if now else "")))
        interrupted = False
    finally:
        backend.close(kill=interrupted)
    return sorted(out)


def _input_key(entry, results: Path) -> str | None:
    """Hash of what a figure depends on: its code, the spec_hash of every input run and
    the table of every input sweep (``sweeps/<name>``: its sweep.csv, else .parquet)."""
    import hashlib
    import inspect

    from dde.io.store import read_record

    h = hashlib.sha256(inspect.getsource(inspect.getmodule(entry.draw)).encode())
    for name in entry.experiments:
        if name.startswith("sweeps/"):
            folder = results / name.removeprefix("sweeps/")
            table = next((folder / f for f in ("sweep.csv", "sweep.parquet")
                          if (folder / f).is_file()), None)
            if table is None:
                return None
            h.update(hashlib.sha256(table.read_bytes()).digest())
            continue
        info = read_record(results / name)  # a size cap, as for every record
        if info is None:
            return None
        h.update(str(info.get("spec_hash")).encode() + str(info.get("complete")).encode()
                 + str(info.get("canonical")).encode())
    return h.hexdigest()[:20]


def missing_inputs(entry, results: Path) -> list[str]:
    """The inputs of a figure that are not there: a run's trajectory.h5, a sweep's table."""
    missing = []
    for name in entry.experiments:
        if name.startswith("sweeps/"):
            folder = results / name.removeprefix("sweeps/")
            if not any((folder / f).is_file() for f in ("sweep.parquet", "sweep.csv")):
                missing.append(f"{folder}/sweep.parquet")
        elif not (results / name / "trajectory.h5").is_file():
            missing.append(str(results / name / "trajectory.h5"))
    return missing


def non_canonical_inputs(entry, results: Path) -> list[str]:
    """The input runs of a figure that are not canonical results (run.json
    ``canonical`` not true: a run with overrides put at ``results/<name>`` by ``--out``);
    a figure is never drawn from them. Sweeps and nested folders (an optimization's
    replay) belong to their parent's runner."""
    from dde.figures.base import is_canonical

    return [str(results / name) for name in entry.experiments
            if "/" not in name and (results / name / "run.json").is_file()
            and not is_canonical(results / name)]


def _restore(old: dict):
    """The Outcome of a stamp, or None if it no longer passes the vocabulary."""
    import json

    from dde.figures import Comparison, Outcome

    try:
        o = json.loads(json.dumps(old["outcome"]))  # a copy: stamps stay plain JSON
        o["files"] = [Path(f) for f in o["files"]]
        o["comparisons"] = [Comparison(**c) for c in o["comparisons"]]
        return Outcome(**o)
    except (KeyError, TypeError, ValueError):
        return None


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def draw_one(key: str, entry, results: Path, debug: bool = False):
    """Draw one entry: its Outcome, or a :class:`~dde.reproduce.report.Failure` with one
    clean line (the traceback is printed only with ``debug``)."""
    import traceback

    from dde.figures import BEYOND_VERDICTS, Outcome, is_beyond
    from dde.reproduce.report import Failure

    missing = missing_inputs(entry, results)
    if missing:
        return Failure(key, f"input not available (its run failed or was not run): "
                            f"{', '.join(missing)}")
    foreign = non_canonical_inputs(entry, results)
    if foreign:
        return Failure(key, "input not canonical (a run with overrides, canonical: false in "
                            f"its run.json; rerun the spec as written): {', '.join(foreign)}")
    folder = results / ("figures" if key.startswith("fig") else "tables")
    unsafe = _not_ours(folder)  # issue 31: a planted link is never drawn through
    if unsafe:
        return Failure(key, f"{folder} holds what dde does not write into (symbolic links, "
                            f"special files: {', '.join(unsafe[:5])}); remove them")
    try:
        oc = entry.draw(results, folder)
    except Exception as exc:  # noqa: BLE001 - one line in the report, never a traceback
        if debug:
            traceback.print_exception(exc, file=sys.stderr)
        return Failure(key, _one_line(exc))
    if not isinstance(oc, Outcome):
        return Failure(key, f"draw returned {type(oc).__name__}, not an Outcome")
    if is_beyond(key) and oc.verdict not in BEYOND_VERDICTS:
        return Failure(key, f"verdict {oc.verdict!r} of an entry beyond the thesis; valid: "
                            + ", ".join(repr(v) for v in BEYOND_VERDICTS))
    return oc


def _not_ours(folder: Path) -> list[str]:
    """What in the figures or tables folder (or the folder itself) a figure would write
    through: a symbolic link, a FIFO, a device (the destination rule, dde.io.store)."""
    import os
    import stat

    try:
        st = os.lstat(folder)
    except FileNotFoundError:
        return []
    if not stat.S_ISDIR(st.st_mode):
        return [folder.name]
    out = []
    for entry in sorted(os.scandir(folder), key=lambda e: e.name):
        mode = entry.stat(follow_symlinks=False).st_mode
        if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
            out.append(entry.name)
    return out


def draw_all(results: Path = RESULTS, debug: bool = False, progress: bool = True,
             thesis_only: bool = False):
    """Draw every figure/table whose inputs changed; reuse the others' outcomes.
    Returns [(key, Outcome | Failure)] in registry order (``thesis_only``: without the
    entries beyond the thesis)."""
    import dataclasses
    import json

    from rich.progress import Progress

    from dde.figures import REGISTRY
    from dde.figures.style import figure_formats
    from dde.io.store import load_json_capped, write_file
    from dde.reproduce.report import Failure

    stamp_file = results / ".figure-stamps.json"
    stamps = load_json_capped(stamp_file)[0] or {}
    outcomes = []
    from dde.figures import is_beyond

    entries = [(k, e) for k, e in REGISTRY.items() if not (thesis_only and is_beyond(k))]
    with Progress(transient=False, disable=not progress) as bar:
        job = bar.add_task("figures and tables", total=len(entries))
        for key, entry in entries:
            bar.update(job, description=f"figures and tables: drawing {key}")
            ikey = _input_key(entry, results)
            if ikey and figure_formats():  # vector copies asked for: drawn once with them
                ikey = f"{ikey}+{','.join(figure_formats())}"
            old = stamps.get(key)
            oc = None
            if ikey and old and old["key"] == ikey and all(Path(f).exists()
                                                           for f in old["files"]):
                oc = _restore(old)
            if oc is None:
                oc = draw_one(key, entry, results, debug)
                if isinstance(oc, Failure):
                    stamps.pop(key, None)
                elif ikey:
                    d = dataclasses.asdict(oc)
                    d["files"] = [str(f) for f in oc.files]
                    stamps[key] = {"key": ikey, "files": d["files"], "outcome": d}
            outcomes.append((key, oc))
            bar.advance(job)
        bar.update(job, description="figures and tables: done")
    results.mkdir(parents=True, exist_ok=True)
    write_file(stamp_file, json.dumps(stamps, indent=1, default=str).encode(), "results")
    return outcomes


def write_report(outcomes, runs, wall: float, quick: bool, results: Path = RESULTS,
                 thesis_only: bool = False) -> Path:
    """results/REPRODUCTION.md (:mod:`dde.reproduce.report`)."""
    from dde.reproduce import report

    return report.write_report(outcomes, runs, wall, quick, results, QUICK_FRACTION,
                               thesis_only)


THESIS_FIGURES = ["3.3", "3.4", "3.5", "4.2", "4.3", "4.4", "4.6", "4.7", "4.8", "4.9",
                  "4.10", "5.4", "5.5", "5.6", "5.7", "5.11", "5.12", "5.13", "5.14", "5.15",
                  "5.16", "5.17", "5.18", "5.19", "5.20"]
THESIS_TABLES = ["table-5.1", "table-5.2", "table-drift"]


def check_figures(results: Path = RESULTS) -> list[str]:
    """Every thesis figure (and every registered one) is a valid PNG; the tables exist."""
    from dde.figures import REGISTRY

    keys = sorted({*(f"fig-{n}" for n in THESIS_FIGURES),
                   *(k for k in REGISTRY if k.startswith("fig"))})
    bad = []
    for key in keys:
        f = results / "figures" / f"{key}.png"
        if not f.is_file() or f.read_bytes()[:8] != b"\x89PNG\r\n\x1a\n":
            bad.append(str(f))
    for key in THESIS_TABLES:
        if not (results / "tables" / f"{key}.csv").is_file():
            bad.append(str(results / "tables" / f"{key}.csv"))
    if not any((results / "tables").glob("table-5.3*.csv")):
        bad.append(str(results / "tables" / "table-5.3*.csv"))
    return bad + check_recordings(results) + check_trajectories(results)


def check_trajectories(results: Path = RESULTS) -> list[str]:
    """Every experiment's trajectory.h5 opens with ``xarray.open_dataset(path,
    engine="h5netcdf")`` with ``time`` as a dimension (docs/output-format.md; the
    ``xarray`` extra, else skipped with one warning)."""
    from dde.spec import load_spec

    try:
        import xarray as xr
    except ImportError:
        print("warning: xarray is not installed (pip install 'dde[xarray]'): the xarray "
              "check of the trajectories is skipped", file=sys.stderr)
        return []
    bad = []
    for path in discover():
        file = results / str(load_spec(path).get("name", path.stem)) / "trajectory.h5"
        if not file.is_file():
            continue
        try:
            with xr.open_dataset(file, engine="h5netcdf") as ds:
                if "time" not in ds.dims or "state" not in ds.data_vars:
                    bad.append(f"xarray: {file}: no time dimension or no state variable")
        except Exception as exc:  # noqa: BLE001 - one line per file that does not open
            bad.append(f"xarray: {file}: {_one_line(exc)}")
    return bad


def check_recordings(results: Path = RESULTS) -> list[str]:
    """Every experiment's recording holds its bodies (Transform3D, static geometry), a
    ground, the blueprint's views and the HDF5's poses (dde.io.recording)."""
    from dde.io.recording import check_result_recording
    from dde.run.single import recording_disabled
    from dde.spec import load_spec

    if recording_disabled():  # rerun is off in this process: nothing to read them with
        print(f"warning: RERUN={os.environ.get('RERUN', '')} in the environment disables "
              "rerun: the recording checks are skipped", file=sys.stderr)
        return []
    bad = []
    for path in discover():
        folder = results / str(load_spec(path).get("name", path.stem))
        if (folder / "run.json").is_file() and (folder / "recording.rrd").is_file():
            try:
                bad += [f"recording: {p}" for p in check_result_recording(folder)]
            except Exception as exc:  # noqa: BLE001 - an unreadable file is one line
                bad.append(f"recording: {folder}: {_one_line(exc)}")
    return bad


def report_figure_check() -> int:
    """``dde reproduce --check-figures``: one line per missing or invalid figure, table,
    recording or trajectory; 1 if any, else 0."""
    bad = check_figures()
    for b in bad:
        print(b if b.startswith(("recording: ", "xarray: "))
              else f"missing or invalid PNG: {b}", file=sys.stderr)
    print(f"{len(bad)} failed, figure, recording and trajectory check" if bad
          else "figure check: all PNG valid; every recording holds its bodies; every "
               "trajectory opens in xarray")
    return 1 if bad else 0


def reproduce(jobs: int = 2, quick: bool = False, thesis_only: bool = False,
              debug: bool = False) -> int:
    """Run every spec and sweep, draw every figure and table, write REPRODUCTION.md.
    Returns 0 when every run, sweep, figure and table succeeded, else 1; one line per
    failure on stderr (``debug`` adds the tracebacks), the tally of verdicts last."""
    from dde.reproduce.report import Failure, tally_line

    t0 = time.perf_counter()
    runs = run_all(jobs, quick, thesis_only)
    runs += run_sweeps(jobs, quick, thesis_only)
    for path, status, msg in runs:
        if status == "failed":
            text = msg.strip() if debug else (msg.strip().splitlines() or [""])[0]
            print(f"FAILED {path}: {text}", file=sys.stderr)
    outcomes = draw_all(debug=debug, thesis_only=thesis_only)
    failed = [(k, oc) for k, oc in outcomes if isinstance(oc, Failure)]
    for key, oc in failed:
        print(f"FAILED {key}: {oc.message}", file=sys.stderr)
    report = write_report(outcomes, runs, time.perf_counter() - t0, quick,
                          thesis_only=thesis_only)
    n_runs_failed = sum(s == "failed" for _, s, _ in runs)
    print(f"wrote {report} ({len(outcomes)} figures/tables) in {time.perf_counter() - t0:.1f} s")
    print(f"verdicts: {tally_line(outcomes)}"
          + (f"; {n_runs_failed} runs or sweeps failed" if n_runs_failed else ""))
    return 1 if n_runs_failed or failed else 0

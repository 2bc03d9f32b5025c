"""Parameter sweeps: many runs of one spec, on a local process pool or a Dask cluster.

    dde sweep spec.yaml -s model.params.k=100,350,1000 -s terrain.amplitude=range(0.2,1.0,0.2)
    dde sweep experiments/sweeps/disk3d-stiffness-amplitude.yaml --dask-local 2
    dde sweep spec.yaml --scheduler tcp://host:8786

Python API::

    plan = plan_sweep("spec.yaml", ["model.params.k=100,350", "horizon.t_end=5"])
    result = run_sweep(plan, results_root="results", jobs=2)   # or dask_local=2 / scheduler=...
    result.table                                                # pandas DataFrame

What a sweep is and how its points are written (grid axes, ``range``/``linspace``,
random / Latin-hypercube / Monte Carlo draws) is documented in
:mod:`dde.spec.sweep`. Every point is the base spec (after ``extends`` and
the plain ``-s key=value`` overrides) with the swept keys set and the ``sweep:``
section removed; it is validated and hashed in the driver before anything runs,
so an invalid value stops the sweep with a :class:`~dde.errors.SpecError`
naming the field (exit code 2). Only the first point of each structure is built
(derivation, controller design) on the driver: designing every point there would cost
a random LQR problem's whole design per point.

The sweep name is ``--name``, else ``sweep.name``, else ``<spec name>-sweep`` (never
the spec's own ``results/<spec name>/``, which ``dde run`` and ``make reproduce``
replace as a whole). A sweep's identity is its ``sweep_key`` (:func:`sweep_key`: the
base spec and the definition — axes and their values, distributions, method, count,
seed); a sweep changed on the command line or in the call (``-s`` axes or overrides,
``--method``/``--count``/``--seed``) goes to ``results/<name>+<sweep_key[:8]>/`` unless
``--name`` or ``--out`` names its folder, so two sweeps of one spec over different axes
leave two tables; a named folder holding another sweep's table is refused (exit 2),
never overwritten (:func:`_check_identity`). Layout of ``results/<sweep-name>/``::

    sweep.parquet, sweep.csv   one row per point: run, status, the swept values, the
                               summary-row metrics, spec_hash, folder, error, cached
    sweep.yaml                 the sweep_key, the sweep definition and the base spec
    runs/<spec_hash>/          one ordinary run folder per distinct point (run_built)
    logs/worker-*.log          solver output of the local workers
    .lock                      held while a sweep writes here

Resuming: a point whose ``runs/<spec_hash>/run.json`` says complete with the same
hash (and whose summary.csv exists) is not run again; so an interrupted or
killed sweep restarted with the same command only runs what is missing. Run
folders are swapped into place atomically by the runner, so a kill leaves at
worst a hidden ``.<hash>.tmp-*`` folder, removed at the next start. Failed runs
(``status`` ``failed``: numerical failure, partial trajectory kept; ``error``:
anything else, with the traceback, including a run that kills its worker process
three times, which is pinned on that run alone: :class:`dde.batch.executors.PoolBackend`)
are recorded and do not stop the others; they are retried by the next invocation.

Where the outputs are written: the local pool's workers write the run folders
themselves (this machine's disk). Dask workers run each point into a private folder on
their own disk and return the outputs; this process publishes them into
``runs/<spec_hash>/`` (:mod:`dde.batch.transfer`: checksums of run.json verified,
atomic swap), so a cluster needs no shared file system. ``--shared-results`` lets Dask
workers write into the results folder themselves (an NFS cluster). Whatever the
backend, a run counts as done only once its outputs are complete in this process'
results folder; a run reported done whose files are not there is an ``error`` naming
the worker and the missing files. Workers that run other code than this process
(dde version, engine source hash, numerical libraries, or a representative point's
spec_hash) are refused before any run (exit 2).

Compilation: each worker compiles every model structure of the sweep once (one
representative per :func:`structure_key`: model and terrain structure, formulation,
controller type, solver; a random field's seed is a parameter value, not a structure), before
its first run (:func:`dde.batch.executors.warm_up`: derivation, closed loop, and
the gcc-compiled functions of each solver used); runs then reuse them
(:mod:`dde.run.assemble` and :mod:`dde.simulate.compiled` cache per process).
``SweepResult.workers`` counts, per worker, the runs that still grew those caches
(``compiled_runs``); it is 0 when nothing recompiled.

A spec with a ``sweep:`` section is still an ordinary spec: ``dde validate``
checks the section (a malformed one is exit 2, naming the field), and ``dde run``
runs its base point (the spec as written, without the sweep) into
``results/<spec name>/``, with the same ``spec_hash`` as the spec without the
section (:class:`dde.spec.Spec`). ``extends`` and ``-s`` overrides apply to
the section like to any other (``-s sweep.count=50``); a child spec's ``sweep:``
is deep-merged into its parent's, and ``sweep: null`` drops an inherited one.
"""

from __future__ import annotations

import copy
import json
import math
import os
import re
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from dde.batch.store import FolderStore, is_url, open_store
from dde.errors import SpecError
from dde.io.store import FolderBusy
from dde.spec.sweep import NAME_PATTERN, SweepDef, define, set_key, split_overrides

TABLE_EVERY_S = 2.0  # partial sweep tables are rewritten at most this often
DEFAULT_SUFFIX = "-sweep"  # default sweep name: <spec name>-sweep
STATUSES = ("ok", "failed", "error", "pending")


SweepBusy = FolderBusy  # another sweep is writing the folder


@dataclass
class SweepRun:
    index: int
    values: dict[str, Any]
    raw: dict
    spec_hash: str  # the job's key (dde.run.job.Job.key)
    structure: tuple  # what the job compiles (Job.structure): one warm-up per structure


@dataclass
class SweepPlan:
    """A planned sweep. ``key``: its identity (the base spec and the definition: axes,
    distributions, method, count, seed; not the code, not the name); ``variant``: the
    sweep was changed on the command line or in the call (axes, distributions, plain
    overrides, method/count/seed), so it is not the spec's own sweep; ``named``: its name
    was given explicitly (``--name``). :attr:`folder_name` follows from them."""

    name: str
    spec_name: str
    definition: SweepDef
    base: dict
    runs: list[SweepRun]
    base_dir: str | None = None  # the sweep spec's folder: its relative file names
    key: str = ""
    variant: bool = False
    named: bool = False

    @property
    def folder_name(self) -> str:
        """``<name>`` for the spec's own sweep or an explicitly named one,
        ``<name>+<key[:8]>`` for a sweep changed on the command line (docs/output-format.md:
        two sweeps of one spec over different axes never share a table)."""
        if self.variant and not self.named and self.key:
            return f"{self.name}+{self.key[:8]}"
        return self.name

    def options(self, recording: bool = False) -> dict:
        """The job options of every point as plain data (they travel to the workers):
        ``recording`` (``dde sweep --recording``), the spec's folder."""
        return {"recording": bool(recording), "base_dir": self.base_dir}

    @property
    def keys(self) -> list[str]:
        return self.definition.keys

    def unique(self) -> dict[str, SweepRun]:
        """One run per distinct spec_hash (identical points share a folder)."""
        out: dict[str, SweepRun] = {}
        for r in self.runs:
            out.setdefault(r.spec_hash, r)
        return out

    def _representative_runs(self) -> list[SweepRun]:
        seen: dict[tuple, SweepRun] = {}
        for r in self.runs:
            seen.setdefault(r.structure, r)
        return list(seen.values())

    def representatives(self, recording: bool = False) -> list[tuple[dict, dict]]:
        """One (raw spec, options) per compiled structure (what each worker warms up with)."""
        return [(r.raw, self.options(recording)) for r in self._representative_runs()]

    def representative_hashes(self) -> list[str]:
        """The spec_hashes of :meth:`representatives` (a worker must compute the same)."""
        return [r.spec_hash for r in self._representative_runs()]


@dataclass
class SweepResult:
    name: str
    folder: Path | str  # a folder, or the sweep's fsspec URL
    table: Any  # pandas.DataFrame
    total: int
    unique: int
    ran: int
    cached: int
    failed: int
    errors: int
    wall_s: float
    backend: str
    workers: dict[str, dict] = field(default_factory=dict)
    t_first_start: float = math.nan
    t_last_end: float = math.nan
    driver_cpu_s: float = math.nan  # CPU time of the driver process (planning excluded)
    returned_bytes: int = 0  # outputs the Dask workers sent back (0: written in place)

    @property
    def recompiled(self) -> bool:
        return any(w["compiled_runs"] > 0 for w in self.workers.values())

    @property
    def ok(self) -> bool:
        return self.failed == 0 and self.errors == 0

    def throughput(self) -> float:
        """Runs per second between the first run's start and the last run's end."""
        span = self.t_last_end - self.t_first_start
        return self.ran / span if self.ran and span > 0 else math.nan


# --------------------------------------------------------------------------- planning


def _reraise_in_sweep(exc: SpecError, run: int, values: dict, d: SweepDef) -> SpecError:
    text = str(exc)
    prefix = f"{exc.path or '<spec>'}: "
    msg = text[len(prefix):] if text.startswith(prefix) else text
    key = next((k for k in values if exc.path == k or exc.path.startswith((k + ".", k + "["))
                or k.startswith((exc.path + ".", exc.path + "["))), None)
    shown = ", ".join(f"{k}={v!r}" for k, v in values.items())
    where = f" [sweep run {run}: {shown}]"
    if key is not None and d.origin.get(key):
        where += f" (from {d.origin[key]})"
    return SpecError(exc.path, msg + where)


def sweep_key(base: dict, definition: SweepDef) -> str:
    """A sweep's identity (16 hex digits): its base spec (after ``extends`` and plain
    overrides) and its definition (axes and their values, distributions, method, count,
    seed), not its name and not the code (a code change reruns its points, in place)."""
    import hashlib

    doc = {k: v for k, v in definition.describe().items() if k != "name"}
    text = json.dumps({"base": base, "sweep": doc}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def plan_from_raw(raw: dict, cli_axes: dict | None = None, cli_dists: dict | None = None, *,
                  method: str | None = None, count: int | None = None,
                  seed: int | None = None, name: str | None = None,
                  design: bool = True, base_dir: str | Path | None = None,
                  variant: bool | None = None) -> SweepPlan:
    """Expand and validate a sweep of the raw spec dict (after extends/overrides).

    Every point is prepared into its job by the kind that claims it (validated and keyed:
    cheap); with ``design`` the first point of each compiled structure is also checked
    deeply by its kind (derivation, controller design, planner probes; an optimization's
    problem), so that such an error stops the sweep before anything runs. Without it such
    an error is the ``error`` row of each point that meets it. ``base_dir``: the sweep
    spec's folder (relative file names)."""
    from dde.run.job import JobOptions, prepare

    base = copy.deepcopy(raw)
    section = base.pop("sweep", None)
    d = define(section, cli_axes, cli_dists, method, count, seed)
    if variant is None:  # changed in the call: not the spec's own sweep
        variant = bool(cli_axes or cli_dists) or any(
            v is not None for v in (method, count, seed))
    named = bool(name)
    spec_name = base.get("name")
    if not name and not d.name and isinstance(spec_name, str):
        name = f"{spec_name}{DEFAULT_SUFFIX}"  # never the spec's own results/<name>/ folder
    name = name or d.name
    if not isinstance(name, str) or not re.match(NAME_PATTERN, name) or set(name) <= {"."}:
        raise SpecError("sweep.name", "must be a file-name-safe name", name)
    folder = str(Path(base_dir).resolve()) if base_dir is not None else None
    options = JobOptions(False, Path(folder) if folder else None)
    runs, jobs = [], {}
    for i, values in enumerate(d.points()):
        run_raw = copy.deepcopy(base)
        for key, value in values.items():
            set_key(run_raw, key, value, d.origin.get(key, key))
        try:
            job = prepare(run_raw, options)
        except SpecError as exc:
            raise _reraise_in_sweep(exc, i, values, d) from None
        jobs[i] = job
        runs.append(SweepRun(i, values, run_raw, job.key, job.structure))
    plan = SweepPlan(name, str(spec_name), d, base, runs, folder, sweep_key(base, d),
                     bool(variant), named)
    for r in plan._representative_runs() if design else []:
        job = jobs[r.index]
        try:  # the deep checks (controller design, planner, a problem) once per structure
            job.kind.check(job)
        except SpecError as exc:
            raise _reraise_in_sweep(exc, r.index, r.values, d) from None
    return plan


def plan_sweep(spec_path: str | Path, overrides: list[str] | None = None, *,
               method: str | None = None, count: int | None = None, seed: int | None = None,
               name: str | None = None, design: bool = True) -> SweepPlan:
    """Load ``spec_path``, apply plain overrides, expand the sweep and validate every point
    (``design``: see :func:`plan_from_raw`)."""
    from dde.spec import load_spec, thesis

    plain, axes, dists = split_overrides(list(overrides or []))
    raw = load_spec(spec_path, plain)
    variant = bool(overrides) or any(v is not None for v in (method, count, seed))
    return plan_from_raw(raw, axes, dists, method=method, count=count, seed=seed, name=name,
                         design=design, base_dir=thesis.resolve(spec_path).parent,
                         variant=variant)


# --------------------------------------------------------------------------- folders


# --------------------------------------------------------------------------- the table


def _cell(v):
    if isinstance(v, (dict, list, tuple)):
        return json.dumps(v, sort_keys=True)
    return v


def _relative(path: str | None, folder) -> str | None:
    if not path or folder is None:
        return None
    if hasattr(folder, "relative"):  # a sweep store (folder or URL)
        return folder.relative(path)
    p = Path(path)
    return str(p.relative_to(folder)) if p.is_relative_to(folder) else str(p)


def sweep_table(plan: SweepPlan, outcomes: dict[str, dict], folder=None):
    """One row per point: run, status, swept values, summary metrics, hash, folder, error.

    ``folder`` is where the run folder of each point is, relative to the sweep
    folder (a path or a :mod:`dde.batch.store` store): ``runs/<spec_hash>``
    (``runs/<spec_hash>-failed`` for a failed run)."""
    import pandas as pd

    rows = []
    for r in plan.runs:
        oc = outcomes.get(r.spec_hash)
        row: dict[str, Any] = {"run": r.index, "status": oc["status"] if oc else "pending"}
        row.update({k: _cell(v) for k, v in r.values.items()})
        summary = dict((oc or {}).get("row") or {})
        summary.pop("spec_hash", None)
        for k, v in summary.items():
            if k not in row:
                row[k] = v
        row["spec_hash"] = r.spec_hash
        row["folder"] = _relative((oc or {}).get("folder"), folder) or f"runs/{r.spec_hash}"
        row["error"] = (oc or {}).get("error", "") or ""
        row["cached"] = bool((oc or {}).get("cached", False))
        rows.append(row)
    df = pd.DataFrame(rows)
    for col in df.columns:  # parquet needs one type per column
        if df[col].dtype == object:
            kinds = {type(v) for v in df[col] if v is not None and v == v}
            if len(kinds) > 1 and not kinds <= {int, float}:
                df[col] = df[col].map(lambda v: v if v is None else str(v))
    return df


def write_table(df, store) -> None:
    """``sweep.parquet`` and ``sweep.csv`` into a store (or a folder), each atomically."""
    import io

    if not hasattr(store, "write"):
        store = FolderStore(Path(store).parent, Path(store).name)
    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    store.write("sweep.parquet", buf.getvalue())
    store.write("sweep.csv", df.to_csv(index=False).encode())


def read_table(folder: str | Path):
    """The sweep table of ``results/<sweep-name>`` or of a sweep URL (parquet, else CSV)."""
    import pandas as pd

    if is_url(folder):
        base = str(folder).rstrip("/")
        try:
            return pd.read_parquet(f"{base}/sweep.parquet")
        except FileNotFoundError:
            return pd.read_csv(f"{base}/sweep.csv")
    folder = Path(folder)
    if (folder / "sweep.parquet").is_file():
        return pd.read_parquet(folder / "sweep.parquet")
    return pd.read_csv(folder / "sweep.csv")


def _existing_key(store) -> str | None:
    """The ``sweep_key`` recorded in the sweep.yaml of a store's folder (None: no sweep
    there yet, or one written before sweeps had keys)."""
    try:
        if hasattr(store, "_read"):  # a URL store
            data = store._read("sweep.yaml")
        else:
            path = Path(store.location) / "sweep.yaml"
            data = path.read_bytes() if path.is_file() else None
        doc = yaml.safe_load(data) if data else None
    except (OSError, yaml.YAMLError):
        return None
    key = doc.get("sweep_key") if isinstance(doc, dict) else None
    return str(key) if key else None


def _check_identity(plan: SweepPlan, store, out: bool) -> None:
    """Never a silent overwrite of another sweep's table: a folder holding a sweep of
    another identity is refused (exit 2), except the spec's own sweep in its own folder
    (the spec was edited: its table is the spec's, as a canonical run is)."""
    there = _existing_key(store)
    if there is None or there == plan.key:
        return
    if not plan.variant and not plan.named and not out:
        return
    option = "--out" if out else "--name"
    raise SpecError(option, f"{store.location} holds the table of another sweep (sweep_key "
                    f"{there}; this one is {plan.key}): give another {option}, or remove that "
                    "folder first")


def _write_definition(plan: SweepPlan, store) -> None:
    doc = {"sweep_key": plan.key, "variant": plan.variant,
           "sweep": plan.definition.describe(), "spec_name": plan.spec_name,
           "keys": plan.keys, "points": len(plan.runs), "distinct_runs": len(plan.unique()),
           "base_spec": plan.base}
    store.write("sweep.yaml", yaml.safe_dump(doc, sort_keys=False, allow_unicode=True).encode())


# --------------------------------------------------------------------------- running


def _backend(plan: SweepPlan, n_todo: int, jobs, scheduler, dask_local, log_dir,
             libraries: frozenset[str] | None = None, shared_results: bool = False,
             in_place: bool = True, recording: bool = False):
    from dde.batch.executors import DaskBackend, PoolBackend

    warm = plan.representatives(bool(recording))
    dask = {"libraries": libraries, "shared_results": shared_results,
            "expected_hashes": plan.representative_hashes()}
    if scheduler:
        return DaskBackend(warm, scheduler=scheduler, **dask)
    if dask_local is not None:
        return DaskBackend(warm, n_local=local_workers(dask_local, n_todo), log_dir=log_dir,
                           **dask)
    jobs = jobs or os.cpu_count() or 1
    return PoolBackend(local_workers(jobs, n_todo), warm, log_dir, libraries,
                       returning=not in_place)


WORKERS_PER_CORE = 4
FILES_PER_WORKER = 64  # pipes, sockets and libraries a worker process keeps open


def local_workers(requested: int, n_todo: int) -> int:
    """Worker processes of this machine for ``--jobs`` and ``--dask-local`` alike: as
    asked, but no more than the runs to do, ``WORKERS_PER_CORE`` per core and what the
    open-file limit allows (``--dask-local 10000`` started thousands of processes and
    ran out of file descriptors)."""
    import resource

    cores = os.cpu_count() or 1
    try:
        nofile = resource.getrlimit(resource.RLIMIT_NOFILE)[0]
    except (OSError, ValueError):  # pragma: no cover - no such limit
        nofile = resource.RLIM_INFINITY
    by_files = (nofile // FILES_PER_WORKER if nofile != resource.RLIM_INFINITY
                else WORKERS_PER_CORE * cores)
    return max(1, min(int(requested), max(n_todo, 1), WORKERS_PER_CORE * cores, by_files))


def _progress_bar(enabled: bool, total: int, name: str, note: str):
    if not enabled:
        return None
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(bar_width=24),
                   MofNCompleteColumn(), TextColumn("runs, {task.fields[failed]} failed"),
                   TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn(),
                   transient=False)
    bar.console.print(note)
    bar.start()
    bar.add_task(name, total=total, failed=0)
    return bar


def check_backend_options(jobs, scheduler, dask_local, shared_results: bool = False) -> None:
    """The backend options, checked before anything is created on disk (exit 2)."""
    if scheduler and dask_local is not None:
        raise SpecError("--scheduler", "give either --scheduler or --dask-local, not both")
    if scheduler is not None and not str(scheduler).strip():
        raise SpecError("--scheduler", "expected tcp://host:port", scheduler)
    if dask_local is not None and dask_local < 1:
        raise SpecError("--dask-local", "needs at least one worker", dask_local)
    if jobs is not None and jobs < 1:
        raise SpecError("--jobs", "needs at least one worker", jobs)
    if shared_results and not (scheduler or dask_local is not None):
        raise SpecError("--shared-results", "applies to Dask only (--scheduler or "
                        "--dask-local); the local pool always shares this machine's disk")
    if scheduler or dask_local is not None:  # the optional extra, before any folder exists
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise SpecError("--scheduler" if scheduler else "--dask-local",
                            "needs Dask, an optional extra: pip install 'dde[dask]' (or "
                            "pip install 'dask[distributed]')") from None


def _settle(oc: dict, h: str, store) -> None:
    """Make the outcome of a point true in the client's results folder: publish the
    outputs a worker returned (:mod:`dde.batch.transfer`), then check that a run
    reported done is complete there; otherwise the run is an error naming the worker
    and the missing files."""
    from dde.batch.transfer import TransferError

    worker = f"{oc.get('host', '?')}:{oc.get('pid', '?')}"
    for bundle in oc.pop("bundles", None) or []:
        try:
            oc["folder"] = store.publish(bundle)
        except (TransferError, OSError, SpecError) as exc:
            oc.update(status="error", folder="", row=None,
                      error=f"the outputs returned by worker {worker} could not be written "
                            f"into {store.location}/runs/{bundle.folder_name}: {exc}")
            return
    if oc["status"] != "ok":
        return
    folder = store.run_location(h)
    missing = store.missing(h)
    if missing:
        oc.update(status="error", row=None,
                  error=f"worker {worker} reported the run done, but the client's results "
                        f"folder {folder} lacks {', '.join(missing)} (does the worker see this "
                        "folder? without a shared file system, leave --shared-results off)")
    else:
        oc["folder"] = folder


def run_sweep(plan: SweepPlan, results_root: str | Path = "results", *, jobs: int | None = None,
              scheduler: str | None = None, dask_local: int | None = None, rerun: bool = False,
              force: bool = False, progress: bool = False,
              worker_logs: bool = True, shared_results: bool = False,
              out: str | Path | None = None, recording: bool | None = None) -> SweepResult:
    """Run every point of ``plan`` not already finished; write the sweep table.

    ``jobs`` local worker processes (default: one per core), or a Dask cluster:
    ``scheduler="tcp://host:port"`` or ``dask_local=N`` (a LocalCluster on
    127.0.0.1). On Dask the workers return each run's outputs and this process writes
    them (workers need no view of ``results_root``), unless ``shared_results``: then the
    workers write into ``results_root`` themselves (a shared file system). Either way a
    run counts as done only once its outputs are complete in ``results_root``.
    ``recording`` (or its older name ``rerun``) also writes recording.rrd per run;
    ``force`` reruns finished points. The sweep's folder is ``<results_root>/<folder
    name>`` (:attr:`SweepPlan.folder_name`), or ``out`` as given. Raises
    :class:`SweepBusy` when another sweep holds the folder, and SpecError (exit 2) when it
    holds the table of another sweep (:func:`_check_identity`).
    """
    rerun = bool(rerun if recording is None else recording)
    check_backend_options(jobs, scheduler, dask_local, shared_results)
    if shared_results and is_url(results_root):
        raise SpecError("--shared-results", "workers cannot write into a URL themselves: "
                        "leave --shared-results off (they return the outputs)")
    # pandas writes the table, also in the ``finally`` below after an interrupt: import it
    # before any run, so that a SIGINT/SIGTERM never lands inside its (0.3 s) import and
    # leaves it half initialized for that last write
    import pandas  # noqa: F401

    t0, cpu0 = time.perf_counter(), time.process_time()
    if out is not None:
        out_text = str(out).rstrip("/")
        root, _, leaf = out_text.rpartition("/")
        store = open_store(root or ".", leaf)
    else:
        store = open_store(results_root, plan.folder_name)
    if hasattr(store, "check"):
        store.check()  # the destination rule, before anything is created
    if scheduler:  # a scheduler that does not answer: exit 2 with nothing created
        from dde.batch.executors import probe_scheduler

        probe_scheduler(scheduler)
    store.prepare()
    unique = plan.unique()
    outcomes: dict[str, dict] = {}
    workers: dict[str, dict] = {}
    ran = returned = 0
    first, last = math.inf, -math.inf
    backend_label = "none (all runs up to date)"
    from dde.simulate import compiled

    # every point on the tiers present now, whatever is built meanwhile (bit-identical
    # points, pool or Dask, resumed or not)
    libraries = compiled.snapshot()
    with store.lock():
        _check_identity(plan, store, out is not None)  # under the lock: one writer decides
        _write_definition(plan, store)
        todo = []
        for h, r in unique.items():
            # done = its outputs are there with their recorded checksums (a sweep with
            # ``outputs: {table: false}`` resumes too; its table then lacks the row)
            if not force and not store.missing(h):
                outcomes[h] = {"status": "ok", "error": "", "row": store.summary(h),
                               "folder": store.run_location(h), "cached": True}
            else:
                todo.append((r.raw, store.run_location(h), h, plan.options(bool(rerun)),
                             bool(force), libraries))
        done_points = sum(1 for r in plan.runs if r.spec_hash in outcomes)
        bar = None
        backend = None
        last_write = time.perf_counter()
        interrupted = True
        try:
            if todo:
                backend = _backend(plan, len(todo), jobs, scheduler, dask_local,
                                   store.logs() if worker_logs else None, libraries,
                                   shared_results, store.in_place, bool(rerun))
                backend_label = backend.label
                bar = _progress_bar(progress, len(plan.runs), plan.name,
                                    f"{plan.name}: {len(plan.runs)} points, {len(todo)} runs to "
                                    f"do on a {backend.label}")
                if bar:
                    bar.update(bar.task_ids[0], completed=done_points)
                per_hash = Counter(r.spec_hash for r in plan.runs)
                every = TABLE_EVERY_S * max(1.0, len(plan.runs) / 2000)
                n_bad = 0
                for task, oc in backend.run(todo):
                    h = task[2]
                    oc["cached"] = False
                    returned += int(oc.get("transfer_bytes", 0))
                    _settle(oc, h, store)
                    outcomes[h] = oc
                    ran += 1
                    if "pid" in oc:
                        w = workers.setdefault(f"{oc['host']}:{oc['pid']}",
                                               {"runs": 0, "compiled_runs": 0, "cpu_s": 0.0,
                                                "busy_s": 0.0})
                        w["runs"] += 1
                        w["cpu_s"] += oc.get("cpu_s", 0.0)
                        w["busy_s"] += oc["t_end"] - oc["t_start"]
                        w["compiled_runs"] += int(oc["compiled"])
                        w.update(loops=oc["loops"], systems=oc["systems"],
                                 libraries=oc.get("libraries", 0), loop_cache=oc["loop_cache"])
                        first, last = min(first, oc["t_start"]), max(last, oc["t_end"])
                    n_bad += oc["status"] != "ok"
                    if bar:
                        bar.update(bar.task_ids[0], advance=per_hash[h], failed=n_bad)
                    if time.perf_counter() - last_write > every:
                        write_table(sweep_table(plan, outcomes, store), store)
                        last_write = time.perf_counter()
            interrupted = False
        finally:
            if bar:
                bar.stop()
            if backend is not None:
                backend.close(kill=interrupted)
            table = sweep_table(plan, outcomes, store)
            write_table(table, store)
    counts = table["status"].value_counts().to_dict()
    return SweepResult(
        plan.name, store.location, table, len(plan.runs), len(unique), ran,
        sum(1 for oc in outcomes.values() if oc.get("cached")),
        int(counts.get("failed", 0)), int(counts.get("error", 0)),
        time.perf_counter() - t0, backend_label, workers,
        first if ran else math.nan, last if ran else math.nan,
        time.process_time() - cpu0, returned,
    )

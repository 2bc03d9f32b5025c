"""Where sweep runs execute: a local process pool or a Dask distributed cluster.

Both backends run :func:`execute_run` in long-lived worker processes. Each worker
first builds one representative spec of every model structure in the sweep
(:func:`warm_up`), which derives and compiles the model once; every run after
that only changes numbers, so :func:`pipeline.build.build` reuses the compiled
closed loop. :func:`execute_run` reports the size of the build caches before and
after each run, so the driver can prove that no run recompiled.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import sys
import threading
import time
import traceback
import uuid
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

_BUILD_LOCK = threading.Lock()  # Dask workers may run several threads
MAX_ATTEMPTS = 3  # a run is resubmitted when its worker process dies, up to this many times


# --------------------------------------------------------------------------- in the worker


def cache_sizes() -> dict[str, int]:
    """Entries of the per-process build caches (one per compiled structure)."""
    from pipeline import build as b

    return {"loops": len(b._LOOPS), "systems": len(b._SYSTEMS),
            "loop_cache": sum(len(loop._cache) for loop in b._LOOPS.values())}


def _die_with_parent(parent_pid: int) -> None:
    """Linux: SIGKILL this worker when the driver dies (even by SIGKILL)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent_pid:  # the driver died before prctl took effect
        os._exit(1)


def _redirect_output(log_dir: str | None) -> None:
    """Send this process' stdout/stderr (SUNDIALS prints there) to a log file."""
    if not log_dir:
        return
    Path(log_dir).mkdir(parents=True, exist_ok=True)
    fd = os.open(Path(log_dir) / f"worker-{socket.gethostname()}-{os.getpid()}.log",
                 os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)


def warm_up(raws: list[dict], log_dir: str | None = None) -> dict:
    """Build (derive + compile) each representative spec once in this process."""
    _redirect_output(log_dir)
    from pipeline.build import build

    with _BUILD_LOCK:
        for raw in raws:
            build(raw)
    return {"pid": os.getpid(), **cache_sizes()}


def _pool_initializer(raws: list[dict], log_dir: str | None, parent_pid: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the driver handles Ctrl-C
    _die_with_parent(parent_pid)
    warm_up(raws, log_dir)


def read_summary(folder: Path) -> dict | None:
    """The one row of ``folder/summary.csv`` (floats round-trip exactly)."""
    import pandas as pd

    path = Path(folder) / "summary.csv"
    if not path.is_file():
        return None
    df = pd.read_csv(path)  # pandas 3 parses floats round-trip exactly
    if df.empty:
        return None
    return {k: (v.item() if hasattr(v, "item") else v) for k, v in df.iloc[0].to_dict().items()}


def execute_run(raw: dict, folder: str, expected_hash: str, rerun: bool, force: bool) -> dict:
    """Build and run one point of a sweep into ``folder``; never raises."""
    from pipeline.build import build
    from pipeline.errors import SimulationFailure
    from pipeline.runner import run_built

    t_start, cpu_start = time.time(), time.process_time()
    before = cache_sizes()
    status, error, written = "ok", "", Path(folder)
    try:
        with _BUILD_LOCK:
            built = build(raw)
        if built.spec_hash != expected_hash:
            raise RuntimeError(
                f"spec_hash {built.spec_hash} on the worker differs from {expected_hash} on "
                "the driver: the worker runs another version of the code")
        run_built(built, out=folder, force=force, rerun=rerun)
    except SimulationFailure as exc:
        # the runner keeps a failed run's partial trajectory beside, in <folder>-failed/
        status, error = "failed", str(exc)
        written = Path(exc.partial) if exc.partial else None
    except Exception as exc:  # noqa: BLE001 - a worker reports, it does not die
        status, written = "error", None
        error = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=4)}"
    after = cache_sizes()
    row = read_summary(written) if written is not None else None
    return {
        "status": status, "error": error, "spec_hash": expected_hash, "row": row,
        "folder": str(written) if written is not None else "",
        "host": socket.gethostname(), "pid": os.getpid(),
        "compiled": after["loops"] > before["loops"] or after["systems"] > before["systems"],
        **after, "t_start": t_start, "t_end": time.time(),
        "cpu_s": time.process_time() - cpu_start,
    }


# --------------------------------------------------------------------------- the driver side


def _infra_error(task, exc: BaseException) -> dict:
    return {"status": "error", "error": f"{type(exc).__name__}: {exc}",
            "spec_hash": task[2], "row": None, "compiled": False}


class PoolBackend:
    """A local pool of spawned processes (one per core by default)."""

    kind = "local"

    def __init__(self, jobs: int, warm: list[dict], log_dir: str | None):
        import multiprocessing

        self.jobs = jobs
        self._args = (warm, log_dir, os.getpid())
        self._ctx = multiprocessing.get_context("spawn")
        self._pool = self._new_pool()
        self.label = f"local pool, {jobs} worker{'s' if jobs != 1 else ''}"

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=self.jobs, mp_context=self._ctx,
                                   initializer=_pool_initializer, initargs=self._args)

    def run(self, tasks: list[tuple]) -> Iterator[tuple[tuple, dict]]:
        attempts = dict.fromkeys(range(len(tasks)), 0)
        pending = list(range(len(tasks)))
        while pending:
            futures = {}
            for i in pending:
                attempts[i] += 1
                futures[self._pool.submit(execute_run, *tasks[i])] = i
            pending = []
            broken = False
            for fut in as_completed(futures):
                i = futures[fut]
                try:
                    yield tasks[i], fut.result()
                except BrokenProcessPool as exc:
                    broken = True
                    if attempts[i] < MAX_ATTEMPTS:
                        pending.append(i)
                    else:
                        yield tasks[i], _infra_error(tasks[i], exc)
                except Exception as exc:  # noqa: BLE001 - e.g. unpicklable result
                    yield tasks[i], _infra_error(tasks[i], exc)
            if broken:
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = self._new_pool()

    def close(self, kill: bool = False) -> None:
        if kill:
            procs = list((getattr(self._pool, "_processes", None) or {}).values())
            for p in procs:
                if p.is_alive():
                    p.terminate()
            self._pool.shutdown(wait=False, cancel_futures=True)
            for p in procs:
                p.join(timeout=5)
        else:
            self._pool.shutdown(wait=True)


class DaskBackend:
    """A Dask distributed cluster: an existing scheduler or a LocalCluster on loopback.

    Workers on other hosts must see the results folder at the same absolute path
    (a shared file system) and run the same code (checked through spec_hash).
    """

    kind = "dask"

    def __init__(self, warm: list[dict], scheduler: str | None = None,
                 n_local: int | None = None, log_dir: str | None = None):
        from distributed import Client, LocalCluster

        self.cluster = None
        if scheduler:
            from pipeline.errors import SpecError

            try:
                self.client = Client(scheduler, timeout="20s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise SpecError("--scheduler", f"cannot connect to the Dask scheduler ({exc})",
                                scheduler) from None
            try:
                self.client.wait_for_workers(1, timeout=60)
            except TimeoutError:
                self.client.close()
                raise SpecError("--scheduler", "the Dask scheduler has no workers (waited 60 s)",
                                scheduler) from None
            self.label = f"Dask scheduler {scheduler}"
            log_dir = None  # never touch the output of someone else's workers
        else:
            self.cluster = LocalCluster(n_workers=n_local, threads_per_worker=1, processes=True,
                                        host="127.0.0.1", dashboard_address=None,
                                        silence_logs=logging.ERROR)
            self.client = Client(self.cluster)
            self.client.wait_for_workers(n_local, timeout=120)
            self.label = f"Dask LocalCluster, {n_local} worker{'s' if n_local != 1 else ''}"
        self.workers = len(self.client.scheduler_info()["workers"])
        self.client.run(warm_up, warm, log_dir)
        self._futures: list = []

    def run(self, tasks: list[tuple]) -> Iterator[tuple[tuple, dict]]:
        from distributed import as_completed as dask_completed

        futures = {}
        for task in tasks:
            fut = self.client.submit(execute_run, *task, pure=False,
                                     key=f"dde-run-{task[2]}-{uuid.uuid4().hex[:8]}")
            futures[fut.key] = (fut, task)
        self._futures = [f for f, _ in futures.values()]
        for fut in dask_completed(self._futures):
            task = futures[fut.key][1]
            try:
                yield task, fut.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker, lost connection, ...
                yield task, _infra_error(task, exc)
            fut.release()

    def close(self, kill: bool = False) -> None:
        try:
            if kill and self._futures:
                self.client.cancel(self._futures)
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()

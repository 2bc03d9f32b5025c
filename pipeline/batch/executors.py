"""Where sweep runs execute: a local process pool or a Dask distributed cluster.

Both backends run :func:`execute_run` in long-lived worker processes. Each worker
first builds one representative spec of every model structure in the sweep and
integrates it over two output steps (:func:`warm_up`), which derives the model,
closes the loop and builds (gcc, cached on disk) and loads the compiled
functions once; every run after that only changes numbers, so
:func:`dde.run.assemble.build` reuses the compiled closed loop. :func:`execute_run`
reports the size of the per-process caches (closed loops, systems, loaded
compiled libraries) before and after each run, so the driver can prove that no
run recompiled.

A run that kills its worker process (a crash in compiled code, the out-of-memory
killer) is retried; on the local pool the runs that were in flight with it are
then run one at a time, so that the crash is pinned on the run that caused it
and only that one is recorded as an error (Dask's scheduler does the same
bookkeeping itself: ``distributed.scheduler.allowed-failures``).
"""

from __future__ import annotations

import logging
import os
import platform
import signal
import socket
import struct
import sys
import threading
import time
import traceback
import uuid
from collections import deque
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures import process as _cf_process
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from dde.threads import BLAS_VARIABLES

_BUILD_LOCK = threading.Lock()  # Dask workers may run several threads
MAX_ATTEMPTS = 3  # a run that kills its worker process is tried this many times
# the local pool's call queue holds a run per worker and this many more (CPython's
# concurrent.futures.process.EXTRA_QUEUED_CALLS); plus the runs the workers hold, that
# bounds the runs a worker may have touched when the pool breaks
EXTRA_QUEUED_CALLS = int(getattr(_cf_process, "EXTRA_QUEUED_CALLS", 1))
SUBMIT_BATCH = 1000  # Dask: runs per graph update
HANDSHAKE_TIMEOUT_S = 10.0  # a Dask scheduler writes its handshake as soon as one connects
CONNECT_TIMEOUT_S = 20.0  # then distributed's own connection (probe + this <= 30 s)


# --------------------------------------------------------------------------- in the worker


def cache_sizes() -> dict[str, int]:
    """Entries of the per-process caches: closed loops and systems (one per compiled
    structure), loaded compiled libraries, and the loops' function caches."""
    from dde.run import assemble as b
    from dde.simulate import compiled as c

    return {"loops": len(b._LOOPS), "systems": len(b._SYSTEMS), "libraries": len(c._LOADED),
            "loop_cache": sum(len(loop._cache) for loop in b._LOOPS.values())}


def _grew(before: dict[str, int], after: dict[str, int]) -> bool:
    """Did a run derive, close a loop or load a compiled library (i.e. compile)?

    ``loop_cache`` may grow without compiling (a CasADi integrator per output grid),
    so it is reported but not counted."""
    return any(after[k] > before[k] for k in ("loops", "systems", "libraries"))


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


def code_identity() -> dict[str, str]:
    """What a worker must share with the client for its results to be the client's: the
    dde version, the code of every run kind (:func:`dde.identity.code_key` of their
    modules: what joins every job's key) and the versions of the numerical libraries."""
    import casadi
    import numpy
    import scipy

    from dde.identity import code_key
    from dde.spec.kinds import kinds
    from dde.version import __version__

    return {"dde": __version__, "code": code_key(type(k).__module__ for k in kinds()),
            "python": platform.python_version(), "numpy": numpy.__version__,
            "scipy": scipy.__version__, "casadi": casadi.__version__}


def job_options(options: dict):
    """The :class:`dde.run.job.JobOptions` of a task's options (plain data: it
    travels to spawned and remote workers)."""
    from dde.run.job import JobOptions

    base = options.get("base_dir")
    return JobOptions(options.get("recording"), Path(base) if base else None,
                      dict(options.get("extra") or {}))


def warm_up(tasks: list[tuple[dict, dict]], log_dir: str | None = None,
            libraries: frozenset[str] | None = None) -> dict:
    """Prepare each representative job (``(raw, options)``, one per compiled structure)
    in this process and let its kind warm it up (derive, formulate, close the loop,
    integrate briefly: the compiled functions): runs then compile nothing.
    ``libraries`` pins the compiled tiers (see :func:`execute_run`); a library missing
    from this host's cache is built here, never shipped. Returns this process' code
    identity and the representatives' keys, for the client to compare."""
    _redirect_output(log_dir)
    from dde.run.job import prepare
    from dde.simulate import compiled

    if libraries is not None:
        compiled.pin(libraries)

    keys = []
    with _BUILD_LOCK:
        for raw, options in tasks:
            job = prepare(raw, job_options(options))
            keys.append(job.key)
            try:
                job.kind.warm(job)
            except Exception:  # noqa: BLE001, S110 - the runs report what this hits
                pass
    return {"pid": os.getpid(), "host": socket.gethostname(), "identity": code_identity(),
            "hashes": keys, **cache_sizes()}


def _pool_initializer(raws: list[dict], log_dir: str | None, parent_pid: int,
                      libraries: frozenset[str] | None = None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the driver handles Ctrl-C
    _die_with_parent(parent_pid)
    try:
        warm_up(raws, log_dir, libraries)
    except Exception:  # noqa: BLE001, S110 - an initializer that raises breaks the whole
        pass  # pool; the runs meet the same error themselves and each records it


def execute_run(raw: dict, folder: str, expected_key: str, options: dict, force: bool,
                libraries: frozenset[str] | None = None) -> dict:
    """Prepare and run one job into ``folder`` (:func:`dde.run.job.run_one`, whatever
    its kind); never raises. ``options``: the job's options as plain data (``recording``,
    ``base_dir``, ``extra``) and ``canonical_only`` (a result there counts only if it is
    the canonical one: ``dde reproduce``).

    ``libraries``: the compiled right-hand sides the runs may use (the cache's content
    when the batch started, :func:`dde.simulate.compiled.pin`), so that every run
    runs on the same tier whatever is built meanwhile; a missing one is built here."""
    from dde.errors import SimulationFailure
    from dde.io.summary import read_summary
    from dde.run.job import prepare, run_one
    from dde.simulate import compiled

    if libraries is not None:
        compiled.pin(libraries)

    t_start, cpu_start = time.time(), time.process_time()
    before = cache_sizes()
    status, error, written = "ok", "", Path(folder)
    recompiles = False
    try:
        with _BUILD_LOCK:
            job = prepare(raw, job_options(options))
        recompiles = job.recompiles
        if job.key != expected_key:
            raise RuntimeError(
                f"the key {job.key} on the worker differs from {expected_key} on the driver: "
                "the worker runs another version of the code")
        run_one(job, out=folder, force=force,
                canonical_only=bool(options.get("canonical_only")))
    except SimulationFailure as exc:
        # the lifecycle keeps a failed run's partial result beside, in <folder>-failed/
        status, error = "failed", str(exc)
        written = Path(exc.partial) if exc.partial else None
    except Exception as exc:  # noqa: BLE001 - a worker reports, it does not die
        status, written = "error", None
        error = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=4)}"
    after = cache_sizes()
    row = read_summary(written) if written is not None else None
    return {
        "status": status, "error": error, "spec_hash": expected_key, "row": row,
        "folder": str(written) if written is not None else "",
        "host": socket.gethostname(), "pid": os.getpid(),
        # a job whose runs compile their own functions by construction (an optimization's
        # replay of its own table) is not a cache miss of the batch's shared structure
        "compiled": _grew(before, after) and not recompiles,
        **after, "t_start": t_start, "t_end": time.time(),
        "cpu_s": time.process_time() - cpu_start,
    }


def execute_run_returning(raw: dict, expected_hash: str, options: dict, force: bool,
                          libraries: frozenset[str] | None = None) -> dict:
    """:func:`execute_run` into a private folder on this host's own disk; the outputs
    come back in the outcome as ``bundles`` (:class:`dde.batch.transfer.RunBundle`:
    the run folder, or the failed run's partial one) for the client to publish in its
    own results folder. Nothing is written where the client's results are."""
    from dde.batch.transfer import pack, private_folder

    with private_folder() as tmp:
        oc = execute_run(raw, str(tmp / expected_hash), expected_hash, options, force,
                         libraries)
        written = Path(oc["folder"]) if oc["folder"] else None
        bundles = [pack(written, written.name)] if written is not None and written.is_dir() \
            else []
    oc["folder"] = ""
    oc["bundles"] = bundles
    oc["transfer_bytes"] = sum(b.nbytes for b in bundles)
    return oc


# --------------------------------------------------------------------------- the driver side


def _infra_error(task, exc: BaseException) -> dict:
    return {"status": "error", "error": f"{type(exc).__name__}: {exc}",
            "spec_hash": task[2], "row": None, "compiled": False}


def _crash_error(task, exc: BaseException, tries: int) -> dict:
    return _infra_error(task, RuntimeError(
        f"the worker process died while running this point, {tries} times running alone "
        f"(killed by a signal, out of memory, or a crash in compiled code): "
        f"{type(exc).__name__}: {exc}"))


WORKER_START_TIMEOUT_S = 120.0  # a fresh worker imports, warms up, then runs a no-op
BLAS_THREAD_VARIABLES = BLAS_VARIABLES  # one BLAS thread per worker (dde.threads)


class PoolBackend:
    """A local pool of spawned processes (one per core by default)."""

    kind = "local"

    def __init__(self, jobs: int, warm: list[dict], log_dir: str | None,
                 libraries: frozenset[str] | None = None, returning: bool = False):
        import multiprocessing

        self.jobs = jobs
        # ``returning``: the workers return the outputs (results under a URL) instead of
        # writing the run folders themselves
        self.returning = returning
        self._args = (warm, log_dir, os.getpid(), libraries)
        # one BLAS thread per worker, as Dask's nanny sets for its workers: the workers
        # are the parallelism, and threaded BLAS reductions could change the last bits
        # of a result between the pool and Dask (spawned workers inherit os.environ)
        for var in BLAS_THREAD_VARIABLES:
            os.environ.setdefault(var, "1")
        self._ctx = multiprocessing.get_context("spawn")
        self._pool = self._new_pool()
        self.label = f"local pool, {jobs} worker{'s' if jobs != 1 else ''}"

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=self.jobs, mp_context=self._ctx,
                                   initializer=_pool_initializer, initargs=self._args)

    def _restart(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = self._new_pool()

    def run(self, tasks: list[tuple]) -> Iterator[tuple[tuple, dict]]:
        """Run ``tasks`` (argument tuples of :func:`execute_run`); yield (task, outcome)
        as each finishes.

        When a worker process dies the pool breaks and every run not finished fails
        with it, whichever caused it. Only the earliest submitted of those can have
        reached a worker (the pool hands runs out in submission order, at most
        ``2 * jobs + 1`` at a time: one held by each worker, the call queue): they
        become suspects, the others are simply submitted again. Suspects run one at a
        time on a fresh pool, so that a crash is pinned on its own run; that run is
        retried alone up to ``MAX_ATTEMPTS`` times, then recorded as an error, and the
        runs that were merely in flight with it finish normally. Before the first
        run ever finishes, a condemned run is only charged once a no-op task has run
        on a fresh worker; if that fails too, or batches keep breaking
        (``2 * MAX_ATTEMPTS`` pools in a row), the workers cannot run at all and the
        runs not done are recorded as errors.
        """
        queue: deque[int] = deque(range(len(tasks)))
        suspects: deque[int] = deque()
        crashes = dict.fromkeys(range(len(tasks)), 0)
        barren = 0  # pools in a row that broke before finishing a run
        finished_any = False  # a worker finished a run: the workers can run at all
        handed_out = 2 * self.jobs + EXTRA_QUEUED_CALLS + 1  # held + queued, and a margin
        while queue or suspects:
            alone = bool(suspects)
            batch = [suspects.popleft()] if alone else list(queue)
            if not alone:
                queue.clear()
            futures: dict = {}
            broken: BaseException | None = None
            unsent: list[int] = []
            for n, i in enumerate(batch):
                try:
                    futures[self._submit(tasks[i])] = n
                except BrokenProcessPool as exc:  # broke while idle (a worker was killed)
                    broken, unsent = exc, batch[n:]
                    break
            lost: list[int] = []  # positions in batch
            for fut in as_completed(futures):
                n = futures[fut]
                exc = fut.exception()
                if isinstance(exc, BrokenProcessPool):
                    broken = exc
                    lost.append(n)
                    continue
                barren, finished_any = 0, True
                task = tasks[batch[n]]
                yield task, (fut.result() if exc is None else _infra_error(task, exc))
            if broken is None:
                continue
            lost = [batch[n] for n in sorted(lost)]
            condemned = []
            if alone:  # the only run in flight: the crash is its own
                for i in lost:
                    crashes[i] += 1
                    if crashes[i] < MAX_ATTEMPTS:
                        suspects.appendleft(i)
                    else:
                        condemned.append(i)
                suspects.extendleft(unsent)  # not submitted: not charged
            else:  # a run pinned alone proves nothing about the pool: only these count
                suspects.extend(lost[:handed_out])
                queue.extendleft(reversed(lost[handed_out:] + unsent))
                barren += 1
            self._restart()
            if condemned and not finished_any:  # the run, or can no worker run at all?
                if self._workers_start():
                    finished_any = True
                else:
                    barren = 2 * MAX_ATTEMPTS
                    suspects.extendleft(condemned)
                    condemned = []
            for i in condemned:
                yield tasks[i], _crash_error(tasks[i], broken, crashes[i])
            if barren >= 2 * MAX_ATTEMPTS and not finished_any:
                for i in [*suspects, *queue]:
                    yield tasks[i], _infra_error(tasks[i], RuntimeError(
                        f"not run: {barren} worker pools in a row died before finishing any "
                        f"run (last: {broken})"))
                return

    def _submit(self, task: tuple):
        if self.returning:  # (raw, folder, hash, ...) -> (raw, hash, ...)
            return self._pool.submit(execute_run_returning, task[0], *task[2:])
        return self._pool.submit(execute_run, *task)

    def _workers_start(self) -> bool:
        """Can a fresh worker run anything at all (a no-op task)? Restarts a broken pool."""
        try:
            self._pool.submit(os.getpid).result(timeout=WORKER_START_TIMEOUT_S)
            return True
        except (BrokenProcessPool, TimeoutError):
            self._restart()
            return False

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


def _split_address(address: str) -> tuple[str, str, int] | None:
    """(scheme, host, port) of ``tcp://host:port`` / ``host:port`` / ``tcp://[v6]:port``;
    None for what this probe does not speak (tls://, ucx://, ...)."""
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme != "tcp":
        return None
    host, _, port = rest.rpartition(":")
    host = host.strip("[]")
    from dde.errors import SpecError

    try:
        number = int(port)
    except ValueError:
        number = -1
    if not host or not 0 < number < 65536:
        raise SpecError("--scheduler", "expected tcp://host:port (e.g. tcp://10.0.0.5:8786)",
                        address)
    return scheme, host, number


def probe_scheduler(address: str, timeout: float = HANDSHAKE_TIMEOUT_S) -> None:
    """Refuse, within ``timeout``, an address where no Dask scheduler answers.

    A Dask server writes its handshake as soon as a peer connects: 8 bytes of message
    length, then the frame count and lengths (``distributed.comm.tcp``). A silent peer,
    an HTTP server (it waits for a request) or one that answers anything else is refused
    here, before distributed would wait for minutes or size a buffer from garbage."""
    from dde.errors import SpecError

    parts = _split_address(address)
    if parts is None:
        return
    _, host, port = parts
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except OSError as exc:
        raise SpecError("--scheduler", f"cannot connect to the Dask scheduler "
                        f"({exc.strerror or exc})", address) from None
    head = b""
    with sock:
        try:
            sock.settimeout(timeout)
            while len(head) < 16:
                chunk = sock.recv(16 - len(head))
                if not chunk:
                    break
                head += chunk
        except TimeoutError:
            raise SpecError("--scheduler", f"accepts connections but sent no Dask handshake "
                            f"within {timeout:.0f} s (is it a Dask scheduler's address?)",
                            address) from None
        except OSError as exc:
            raise SpecError("--scheduler", f"connection failed during the handshake "
                            f"({exc.strerror or exc})", address) from None
    if len(head) < 16:
        raise SpecError("--scheduler", "closed the connection without a Dask handshake",
                        address)
    total, nframes = struct.unpack("<QQ", head)
    if not (0 < nframes <= 64 and 8 * (nframes + 1) <= total <= 1 << 20):
        raise SpecError("--scheduler", "answered with something that is not a Dask handshake "
                        "(is it a Dask scheduler's address?)", address)


def check_workers(warmed: dict[str, dict], expected_hashes: list[str] | None) -> None:
    """Refuse workers whose code differs from the client's (a SpecError naming the
    worker and what differs): their results would not be the client's results."""
    from dde.errors import SpecError

    mine = code_identity()
    for address, out in sorted(warmed.items()):
        theirs = out.get("identity", {})
        diff = [f"{k} {theirs.get(k)!r} (client {v!r})" for k, v in mine.items()
                if theirs.get(k) != v]
        if not diff and expected_hashes is not None and out.get("hashes") != expected_hashes:
            diff = [f"spec_hash {out.get('hashes')} (client {expected_hashes}): the model or "
                    "controller code differs"]
        if diff:
            raise SpecError("--scheduler", f"worker {address} ({out.get('host', '?')}) runs other "
                            f"code than this client: {'; '.join(diff)}. Install the same dde "
                            "(and numerical libraries) on every worker")


class DaskBackend:
    """A Dask distributed cluster: an existing scheduler or a LocalCluster on loopback.

    By default a worker runs each point into a private folder on its own disk and returns
    the outputs (:func:`execute_run_returning`); the client publishes them into its results
    folder (:mod:`dde.batch.transfer`), so workers need no view of it. With
    ``shared_results`` the workers write the run folders themselves, which needs the
    results folder at the same absolute path on every worker (a shared file system);
    the client then checks every reported run is really in its folder. Workers must run
    the same code as the client: compared at start (:func:`check_workers`) and per run
    (spec_hash).
    """

    kind = "dask"

    def __init__(self, warm: list[dict], scheduler: str | None = None,
                 n_local: int | None = None, log_dir: str | None = None,
                 libraries: frozenset[str] | None = None, shared_results: bool = False,
                 expected_hashes: list[str] | None = None):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            from dde.errors import SpecError

            raise SpecError("--scheduler" if scheduler else "--dask-local",
                            "needs Dask, an optional extra: pip install 'dde[dask]' (or "
                            "pip install 'dask[distributed]')") from None

        self.cluster = None
        self.shared_results = shared_results
        if scheduler:
            from dde.errors import SpecError

            probe_scheduler(scheduler)
            try:
                self.client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S:.0f}s",
                                     direct_to_workers=True)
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
            import dask

            # no dashboard, hence no use for the workers' statistical profiler (a thread
            # sampling every 10 ms, beside the run)
            with dask.config.set({"distributed.worker.profile.enabled": False}):
                self.cluster = LocalCluster(n_workers=n_local, threads_per_worker=1,
                                            processes=True, host="127.0.0.1",
                                            dashboard_address=None, silence_logs=logging.ERROR)
            self.client = Client(self.cluster)
            self.client.wait_for_workers(n_local, timeout=120)
            self.label = f"Dask LocalCluster, {n_local} worker{'s' if n_local != 1 else ''}"
        self.workers = len(self.client.scheduler_info()["workers"])
        try:
            check_workers(self.client.run(warm_up, warm, log_dir, libraries), expected_hashes)
        except BaseException:
            self.close()
            raise
        if not shared_results:
            self.label += ", results returned to the client"
        self._futures: list = []

    def run(self, tasks: list[tuple]) -> Iterator[tuple[tuple, dict]]:
        """Submit every task (in batches: one graph update each, not one per run) and
        yield (task, outcome) as they finish."""
        from distributed import as_completed as dask_completed

        by_key: dict[str, tuple] = {}
        futures: list = []
        for start in range(0, len(tasks), SUBMIT_BATCH):
            batch = tasks[start:start + SUBMIT_BATCH]
            keys = [f"dde-run-{t[2]}-{uuid.uuid4().hex[:8]}" for t in batch]
            by_key.update(zip(keys, batch, strict=True))
            if self.shared_results:
                futures += self.client.map(execute_run, *zip(*batch, strict=True), key=keys,
                                           pure=False)
            else:  # (raw, folder, hash, ...): the worker never sees the client's folder
                args = [(t[0], *t[2:]) for t in batch]
                futures += self.client.map(execute_run_returning, *zip(*args, strict=True),
                                           key=keys, pure=False)
        self._futures = futures
        for fut in dask_completed(futures):
            task = by_key[fut.key]
            try:
                out = fut.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker, lost connection, ...
                out = _infra_error(task, exc)
            fut.release()
            yield task, out

    def close(self, kill: bool = False) -> None:
        try:
            if kill and self._futures:
                self.client.cancel(self._futures)
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()

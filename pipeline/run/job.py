"""One run of any kind: the :class:`RunKind` protocol and :func:`run_one`, the lifecycle
every run goes through — ``dde run``, ``dde optimize``, a sweep point of either, a
``dde reproduce`` entry and the Python API (docs/architecture.md, "Run kinds").

A kind (registered in :data:`dde.spec.kinds.KINDS`, entry point group
``dde.kinds``) claims a raw spec, *prepares* it cheaply into a validated, keyed
:class:`Job` (no derivation, no solve: enough to know whether its result is up to date),
and *executes* it into a temporary folder, returning an :class:`Outcome` (complete or
not, its summary row, the fields of its record). The lifecycle around it is the same for
every kind:

1. the destination: ``results/<name>/``, ``results/<name>+<key[:8]>/`` for a spec
   changed by overrides, or ``--out`` (:func:`output_folder`), checked before anything is
   created (:func:`dde.io.store.check_destination`);
2. the up-to-date check on the job's key (run.json's ``spec_hash``, every recorded file
   with its checksum, and the files the request needs, e.g. its recording): an
   up-to-date result is returned at once, nothing designed, nothing locked;
3. the kind's deep checks (:meth:`RunKind.check`: the controller's design, an
   optimization's problem), so that an input error is exit 2 with nothing written;
4. the destination's lock (one writer per destination, debris of killed runs removed)
   and the up-to-date check again (a concurrent run may have finished it meanwhile);
5. the kind executes into a staging folder beside the destination
   (:func:`dde.io.store.staging`), interrupts winning over C extensions that
   swallow them;
6. :func:`dde.io.store.publish`: run.json last, fsync, one atomic swap. An
   incomplete outcome never replaces a result: it is published as ``<name>-failed/``
   and reported as :class:`~dde.errors.SimulationFailure` (exit 3).

A kind never publishes, locks or checks a destination itself, and the launchers
(:mod:`dde.batch`, :mod:`dde.reproduce`) never ask what a job is.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from dde.errors import (
    EnvironmentFailure,
    SimulationFailure,
    SpecError,
    environment_failure,
    is_environment_error,
)
from dde.io.store import (
    check_destination,
    destination_lock,
    environment_errors,
    is_up_to_date,
    publish,
    read_record,
    staging,
)
from dde.spec.kinds import kind_of

RESULTS_ROOT = Path("results")
VARIANT_SEP = "+"
"""``results/<name>+<short key>/`` is the folder of a run with overrides."""
SHORT_HASH = 8


@dataclass(frozen=True)
class JobOptions:
    """What a request adds to a spec: ``recording`` (None: the spec's
    ``outputs.rerun``; False: no recording.rrd), ``base_dir`` (the folder relative
    file names of the spec are read from: the spec file's, else the working directory),
    and options only one kind reads (``extra``: ``{"replay": False}`` of ``dde optimize
    --no-replay``)."""

    recording: bool | None = None
    base_dir: Path | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)
    strict: bool = False  # a result with warnings is exit 3 (dde run --strict)


@dataclass
class Job:
    """A validated, keyed run of one kind (what :meth:`RunKind.prepare` returns).

    ``key`` is the result's identity (16 hex digits; run.json's ``spec_hash``): the
    resolved spec and every module of code that can change the result. ``needs`` are
    the files the request wants beyond the kind's own (``recording.rrd``): a result
    without them is not up to date for it. ``structure`` is what its runs compile (a
    sweep warms each worker up on one job per structure); ``recompiles``: its runs
    compile their own functions by construction (an optimization's replay of its own
    table), so a sweep does not count that as a cache miss. ``progress_total``: the
    simulated seconds its progress callback counts up to (None: it reports none).
    ``resolved``: the spec with every default filled in, as the result records it."""

    kind: Any
    name: str
    key: str
    raw: dict
    payload: Any = None
    options: JobOptions = field(default_factory=JobOptions)
    needs: tuple[str, ...] = ()
    structure: tuple = ()
    recompiles: bool = False
    progress_total: float | None = None
    resolved: dict = field(default_factory=dict)
    expect: Mapping[str, Any] = field(default_factory=dict)  # summary metric → bound


@dataclass
class Outcome:
    """What a kind's execution produced in the staging folder: ``complete`` (else the
    failure's ``message`` and ``diagnostics``), the summary ``row`` and the kind's own
    fields of run.json (``record``); ``trajectory`` for the Python API."""

    complete: bool
    row: dict
    record: dict = field(default_factory=dict)
    message: str = ""
    diagnostics: dict = field(default_factory=dict)
    trajectory: Any = None


@dataclass(frozen=True)
class RunContext:
    """Where and how a job runs: ``canonical`` (its folder is the spec's own
    ``results/<name>/``, what figures read), the request's ``invocation`` (command line,
    overrides: provenance) and a ``progress`` callback (simulated seconds)."""

    folder: Path
    canonical: bool
    invocation: Mapping[str, Any] = field(default_factory=dict)
    progress: Callable[[float], None] | None = None


class RunKind(Protocol):
    """A kind of run (see the module docstring). ``section``: the top-level spec key that
    marks its specs (None: the default kind); ``priority``: runs sharing workers start
    in descending priority (a long optimization first, beside the short runs)."""

    name: str
    section: str | None
    priority: int

    def claims(self, raw: Mapping[str, Any]) -> bool: ...

    def validate_section(self, value: Any, path: str) -> Any: ...

    def quick(self, raw: dict, fraction: float) -> dict: ...

    def prepare(self, raw: dict, options: JobOptions) -> Job: ...

    def check(self, job: Job) -> None: ...

    def warm(self, job: Job) -> None: ...

    def execute(self, job: Job, folder: Path, context: RunContext) -> Outcome: ...

    def describe(self, result: RunResult) -> str: ...


@dataclass
class RunResult:
    """A finished (or up-to-date) run: its folder, key, summary row and record."""

    name: str
    folder: Path
    key: str
    skipped: bool
    kind: str
    summary: dict | None = None
    record: dict | None = None
    trajectory: Any = None

    @property
    def spec_hash(self) -> str:
        return self.key


def prepare(raw: dict, options: JobOptions | None = None) -> Job:
    """The job of a raw spec (after extends and overrides), by the kind that claims it."""
    return kind_of(raw).prepare(raw, options or JobOptions())


def variant_name(name: str, key: str) -> str:
    """The folder name of a run of spec ``name`` with overrides: ``<name>+<first 8 hex
    digits of its key>`` (docs/output-format.md, "Run identity")."""
    return f"{name}{VARIANT_SEP}{key[:SHORT_HASH]}"


def output_folder(name: str, out: str | Path | None, root: Path,
                  variant_key: str | None = None) -> Path:
    """The destination folder: ``out`` as given, else ``<root>/<name>`` (the canonical
    result of the spec), or ``<root>/<name>+<key>`` for a run with overrides
    (``variant_key``), which never writes over the canonical one.

    ``name`` must be a single path component (no separator, not ``.`` or ``..``);
    the results root itself may be a symbolic link (the user's choice), but the
    returned folder is ``<resolved root>/<name>`` with ``name`` never resolved, so
    a symbolic link at ``results/<name>`` is detected (and refused) instead of followed.
    """
    if out is not None:
        return Path(out)
    if (not isinstance(name, str) or name in ("", ".", "..")
            or any(c in name for c in ("/", "\\", "\x00"))):
        raise SpecError("name", "would write outside the results folder", name)
    return Path(root).resolve() / (name if variant_key is None
                                   else variant_name(name, variant_key))


def run_one(job: Job, *, out: str | Path | None = None, force: bool = False,
            results_root: str | Path = RESULTS_ROOT, variant: bool = False,
            canonical_only: bool = False, invocation: Mapping[str, Any] | None = None,
            progress: Callable[[float], None] | None = None) -> RunResult:
    """Run ``job`` into its folder (see the module docstring): skipped when up to date
    unless ``force``; ``variant``: the spec was changed by overrides (its own
    ``<name>+<key>`` folder); ``canonical_only``: a result there counts as up to date only
    if it is the canonical one (``dde reproduce``). Raises SpecError (exit 2) for a
    destination that is not ours, SimulationFailure (exit 3, the partial result in
    ``<name>-failed/``) for an incomplete outcome, KeyboardInterrupt when interrupted
    (nothing published)."""
    folder = output_folder(job.name, out, Path(results_root),
                           job.key if variant and out is None else None)
    canonical = not variant and (folder.parent.resolve() / folder.name
                                 == output_folder(job.name, None, Path(results_root)))
    field_name = "name" if out is None else "out"
    check_destination(folder, field_name, name=job.name if out is None else None)

    def up_to_date() -> bool:
        return not force and is_up_to_date(folder, job.key, need=job.needs,
                                           canonical=canonical_only)

    def skipped() -> RunResult:
        res = RunResult(job.name, folder, job.key, True, job.kind.name,
                        record=read_record(folder))
        _judge(job, res.record or {}, None, folder)
        return res

    if up_to_date():  # read only: an up-to-date result needs no design and no lock
        return skipped()
    job.kind.check(job)  # what needs the model (a design, a problem): before any write
    # a full disk, a quota, a read-only file system: exit 74 naming the destination, the
    # staging folder and the lock removed on the way out, the previous result untouched
    with environment_errors(folder), destination_lock(folder, field_name):
        if up_to_date():  # finished by a concurrent run while this one waited
            return skipped()
        context = RunContext(folder, canonical, dict(invocation or {}), progress)
        with staging(folder) as tmp:
            with interrupts_win():
                outcome = job.kind.execute(job, tmp, context)
            record = {"kind": job.kind.name, "spec_hash": job.key, "name": job.name,
                      "complete": bool(outcome.complete), **outcome.record,
                      "canonical": bool(canonical and outcome.complete)}
            if outcome.complete:
                record = publish(tmp, folder, record)
                _follow(outcome, tmp, folder)
                _judge(job, record, outcome.row, folder)
                return RunResult(job.name, folder, job.key, False, job.kind.name,
                                 outcome.row, record, outcome.trajectory)
            failed: Path | None = folder.parent / f"{folder.name}-failed"
            diagnostics = dict(outcome.diagnostics)
            try:  # a failed run never replaces a result: its partial one goes beside
                check_destination(failed, field_name, name=job.name, failed=True)
                with destination_lock(failed, field_name):
                    publish(tmp, failed, record)
                _follow(outcome, tmp, failed)
            except (SpecError, EnvironmentFailure) as exc:
                diagnostics["partial_not_kept"] = str(exc)
                failed = None
            except (OSError, MemoryError) as exc:
                if not is_environment_error(exc):
                    raise
                diagnostics["partial_not_kept"] = str(environment_failure(exc, failed))
                failed = None
            raise SimulationFailure(outcome.message, diagnostics, partial=failed)


GRACE_S = 3.0
"""Seconds an interrupt waits for the main thread to act on it (see :func:`interrupts_win`)
before the watchdog ends the process itself."""
_WATCHING = [0]  # interrupts_win blocks open in this process (the outermost one watches)


class _Watchdog:
    """A thread that ends the process cleanly when an interrupt cannot reach the main
    thread: C code that never returns to Python for minutes (one MUMPS factorization of
    IPOPT's, a long gcc) keeps Python's signal handlers from running, so SIGTERM was
    ignored for 20 minutes. Python's C-level handler still writes each signal to the
    wakeup descriptor (:func:`signal.set_wakeup_fd`); when the block has not ended
    ``GRACE_S`` seconds after a SIGINT or SIGTERM and Python's handler has still not run
    for it (the main thread never got back to Python: ``hit``, the handlers' record, did
    not grow), this thread removes the process' staging folders and locks
    (:func:`dde.io.store.emergency_cleanup`; the previous result is never touched before
    the swap, which holds signals back) and exits with 130. An interrupt the main thread
    did get is left to it (the KeyboardInterrupt on its way)."""

    def __init__(self, hit: list[int]) -> None:
        import socket
        import threading

        self.hit = hit
        self.bursts = 0  # interrupts received (signals read together count once)
        self.read, self.write = socket.socketpair()
        self.read.setblocking(False)
        self.write.setblocking(False)
        self.stop_r, self.stop_w = os.pipe()
        try:
            self.previous = signal.set_wakeup_fd(self.write.fileno(), warn_on_full_buffer=False)
        except (ValueError, OSError):  # pragma: no cover - not the main thread
            self.previous = None
            self.close_fds()
            return
        self.thread = threading.Thread(target=self._watch, name="dde-interrupt-watchdog",
                                       daemon=True)
        self.thread.start()

    def _watch(self) -> None:
        import select

        with contextlib.suppress(AttributeError, OSError, ValueError):  # the main thread
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        while True:
            ready, _, _ = select.select([self.read, self.stop_r], [], [])
            if self.stop_r in ready:
                return
            try:
                data = self.read.recv(256)
            except OSError:
                continue
            if not any(b in (signal.SIGINT, signal.SIGTERM) for b in data):
                continue
            self.bursts += 1
            ended, _, _ = select.select([self.stop_r], [], [], GRACE_S)
            if ended:
                return
            if len(self.hit) >= self.bursts:
                continue  # the main thread ran its handler: the interrupt is on its way
            from dde.io.store import emergency_cleanup

            with contextlib.suppress(OSError):
                os.write(2, b"interrupted: no results written (the solver did not return: "
                            b"stopped without waiting for it)\n")
            emergency_cleanup()
            os._exit(130)

    def close_fds(self) -> None:
        for closer in (self.read.close, self.write.close, lambda: os.close(self.stop_r),
                       lambda: os.close(self.stop_w)):
            with contextlib.suppress(OSError):
                closer()

    def stop(self) -> None:
        if self.previous is None:
            return
        with contextlib.suppress(OSError):
            os.write(self.stop_w, b"x")
        self.thread.join()
        with contextlib.suppress(ValueError, OSError):
            signal.set_wakeup_fd(self.previous)
        self.close_fds()


class ExpectationMissed(SimulationFailure):
    """A complete, published result that misses the spec's ``outputs.expect`` (or, with
    ``--strict``, has warnings): exit 3, for sweeps and CI (docs/output-format.md,
    "Warnings and expectations"). The result stays where it was published (``partial``
    names its folder: a sweep's table keeps its row, with status failed)."""


def _judge(job: Job, record: Mapping[str, Any], row: Mapping[str, Any] | None,
           folder: Path) -> None:
    """Raise :class:`ExpectationMissed` when the result misses ``job.expect`` (checked
    against its summary row: a fresh run's, or an up-to-date result's summary.csv) or,
    with ``job.options.strict``, when its record has warnings."""
    missed: list[str] = []
    if job.expect:
        from dde.io.summary import read_summary
        from dde.run.sanity import expectation_results

        row = row if row is not None else (read_summary(folder) or {})
        missed = expectation_results(dict(row), dict(job.expect))[1]
    warnings = [w.get("message", str(w)) if isinstance(w, Mapping) else str(w)
                for w in (record.get("warnings") or [])] if job.options.strict else []
    if missed or warnings:
        parts = ([f"expectations missed: {'; '.join(missed)}"] if missed else []) + (
            [f"warnings (--strict): {'; '.join(warnings)}"] if warnings else [])
        # ``partial`` is the published (complete) result's folder: a sweep reads its row
        raise ExpectationMissed(f"{job.name}: {' | '.join(parts)} (the result is in "
                                f"{folder})", {"missed": missed, "warnings": warnings,
                                               "folder": str(folder)}, partial=folder)


def _follow(outcome: Outcome, staged: Path, published: Path) -> None:
    """A trajectory that reads its arrays from its file (streamed: ``moved``) follows the
    file from the staging folder to the published one."""
    moved = getattr(outcome.trajectory, "moved", None)
    if moved is not None:
        moved(staged, published)


@contextlib.contextmanager
def interrupts_win(stop_after: bool = True) -> Iterator[None]:
    """An interrupt (SIGINT, or SIGTERM where a Python handler turns it into
    KeyboardInterrupt) during the block ends in KeyboardInterrupt, even when a C
    extension swallowed it: CasADi's SWIG wrappers turn a KeyboardInterrupt raised
    while they convert numpy arguments into ``NotImplementedError: Wrong number or
    type of arguments``, IPOPT ends its solve with ``User_Requested_Stop``, and Fortran
    callbacks (LSODA) drop it. With ``stop_after`` an interrupt swallowed entirely
    raises KeyboardInterrupt when the block ends. And when C code keeps the interrupt
    from the main thread altogether, the outermost block's :class:`_Watchdog` ends the
    process after ``GRACE_S`` seconds with 130, nothing published."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    hit: list[int] = []
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        prev = signal.getsignal(sig)
        if not callable(prev):
            continue  # SIG_DFL / SIG_IGN: not ours to change

        def handler(signum, frame, prev=prev):
            hit.append(signum)
            prev(signum, frame)

        previous[sig] = prev
        signal.signal(sig, handler)
    watchdog = _Watchdog(hit) if previous and not _WATCHING[0] else None
    _WATCHING[0] += 1
    unraisable = sys.unraisablehook

    def swallowed(args) -> None:
        """The interrupt raised inside a finalizer (a weakref callback, a ``__del__``),
        where Python only prints it ("Exception ignored in ..." with a traceback) and
        goes on: said nothing of, and delivered again, to the code that runs next."""
        if args.exc_type is not None and issubclass(args.exc_type, KeyboardInterrupt):
            # sent from another thread a moment later: the handler then runs in the code
            # after the finalizer (in this hook it would be swallowed once more)
            again = signal.SIGINT if signal.SIGINT in previous else signal.SIGTERM
            threading.Timer(0.005, os.kill, (os.getpid(), again)).start()
            return
        unraisable(args)

    if previous:
        sys.unraisablehook = swallowed
    try:
        yield
    except KeyboardInterrupt:
        raise
    except BaseException as exc:
        if hit:
            raise KeyboardInterrupt(f"interrupted ({type(exc).__name__} on the way)") from exc
        raise
    finally:
        _WATCHING[0] -= 1
        if previous:
            sys.unraisablehook = unraisable
        if watchdog is not None:
            watchdog.stop()
        for sig, prev in previous.items():
            signal.signal(sig, prev)
    if hit and stop_after:  # swallowed entirely and the block went on: stop now
        raise KeyboardInterrupt


def run_spec(spec: str | Path, overrides: list[str] | None = None, *,
             out: str | Path | None = None, force: bool = False,
             recording: bool | None = None, results_root: str | Path = RESULTS_ROOT,
             progress: Callable[[float], None] | None = None) -> RunResult:
    """Load the spec file ``spec`` (``thesis:NAME`` too), apply ``overrides`` and run it
    (:func:`run_one`): what ``dde run`` does, without the command line."""
    from dde.spec import load_spec, thesis

    raw = load_spec(spec, overrides)
    job = prepare(raw, JobOptions(recording, Path(thesis.resolve(spec)).resolve().parent))
    return run_one(job, out=out, force=force, results_root=results_root,
                   variant=bool(overrides), progress=progress,
                   invocation={"api": "dde.run.job.run_spec", "spec": str(spec),
                               "overrides": list(overrides or [])})

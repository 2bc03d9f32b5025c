"""Run one spec end to end: build, simulate, write HDF5 + tables + recording atomically.

Everything is written into a temporary folder beside the destination and
renamed into place at the end, so a failed or interrupted run leaves earlier
results intact and never a half-written folder. Runs are keyed by spec_hash:
an unchanged spec is skipped unless forced.

The destination's safety (paths, one writer per destination, the atomic swap, debris
of killed runs) is :mod:`pipeline.io.store`'s, as documented there and in
``docs/reliability.md``.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import json
import os
import shutil
import signal
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from pipeline.errors import SimulationFailure, SpecError
from pipeline.io.store import (
    _fsync_tree,
    _swap_into_place,
    check_destination,
    destination_lock,
    file_checksums,
    is_up_to_date,
)
from pipeline.io.summary import summary_row, write_summary
from pipeline.run.assemble import Built, build
from pipeline.simulate.run import simulate
from pipeline.simulate.trajectory import Trajectory
from pipeline.spec import load_spec
from pipeline.version import __version__

RESULTS_ROOT = Path("results")


@dataclass
class RunResult:
    name: str
    folder: Path
    spec_hash: str
    skipped: bool
    trajectory: Trajectory | None
    summary: dict | None


def git_commit() -> str:
    """The short commit of the checkout this code runs from ("not a git checkout" when
    installed), asked once per process (:func:`pipeline.io.provenance.git_state`)."""
    from pipeline.io.provenance import git_state

    return str(git_state()["commit"])


VARIANT_SEP = "+"
"""``results/<name>+<short spec_hash>/`` is the folder of a run with overrides."""
SHORT_HASH = 8


def variant_name(name: str, spec_hash: str) -> str:
    """The folder name of a run of spec ``name`` with overrides: ``<name>+<first 8 hex
    digits of its spec_hash>`` (docs/output-format.md, "Run identity")."""
    return f"{name}{VARIANT_SEP}{spec_hash[:SHORT_HASH]}"


def output_folder(name: str, out: str | Path | None, root: Path,
                  variant_hash: str | None = None) -> Path:
    """The destination folder: ``out`` as given, else ``<root>/<name>`` (the canonical
    result of the spec), or ``<root>/<name>+<hash>`` for a run with overrides
    (``variant_hash``: its spec_hash), which never writes over the canonical one.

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
    return root.resolve() / (name if variant_hash is None else variant_name(name, variant_hash))


def run_spec(
    spec_path: str | Path,
    overrides: list[str] | None = None,
    out: str | Path | None = None,
    force: bool = False,
    rerun: bool | None = None,
    progress: Callable[[float], None] | None = None,
    results_root: Path = RESULTS_ROOT,
) -> RunResult:
    raw = load_spec(spec_path, overrides)
    built = build(raw)
    invocation = {"api": "pipeline.run.single.run_spec", "spec": str(spec_path),
                  "overrides": list(overrides or [])}
    return run_built(built, out, force, rerun, progress, results_root, invocation,
                     variant=bool(overrides))


def run_built(
    built: Built,
    out: str | Path | None = None,
    force: bool = False,
    rerun: bool | None = None,
    progress: Callable[[float], None] | None = None,
    results_root: Path = RESULTS_ROOT,
    invocation: dict | None = None,
    variant: bool = False,
) -> RunResult:
    """Run ``built`` into its folder (skipped if up to date unless ``force``);
    ``invocation`` (the command line, the overrides) is recorded as provenance.

    ``variant``: the spec was changed by overrides, so without ``out`` the run goes to
    ``<results>/<name>+<short spec_hash>/`` and the canonical ``<results>/<name>/``
    (what ``dde reproduce`` and the figures read) is never touched."""
    spec = built.spec  # built.experiment is assembled only if the run is not up to date
    folder = output_folder(spec.name, out, results_root,
                           built.spec_hash if variant and out is None else None)
    # the spec's own <results>/<name>/ (dde run without -s, dde reproduce): what figures read
    canonical = not variant and (folder.parent.resolve() / folder.name
                                 == output_folder(spec.name, None, results_root))
    field = "name" if out is None else "out"
    check_destination(folder, field, name=spec.name if out is None else None)
    write_rerun = spec.outputs.rerun if rerun is None else (rerun and spec.outputs.rerun)
    if write_rerun and recording_disabled():
        _warn_recording_disabled()
        write_rerun = False
    with destination_lock(folder, field):
        # a result without its recording is not up to date for a request that wants one
        # (written under RERUN=off, or with --no-rerun): the recording is part of the ask
        if not force and is_up_to_date(folder, built.spec_hash,
                                       need=("recording.rrd",) if write_rerun else ()):
            return RunResult(spec.name, folder, built.spec_hash, True, None, None)
        with _interrupts_win():
            traj = _simulate(built.experiment, progress)
        if not traj.complete:
            # a failed run never replaces earlier results: its partial trajectory
            # (complete = false) goes beside them, in <name>-failed/
            failed = folder.parent / f"{folder.name}-failed"
            diagnostics = dict(traj.failure or {})
            try:
                check_destination(failed, field, name=spec.name, failed=True)
                with destination_lock(failed, field), _interrupts_win(stop_after=False):
                    write_outputs(built, traj, failed, False, invocation, False)
            except SpecError as exc:
                diagnostics["partial_not_kept"] = str(exc)
                failed = None
            raise SimulationFailure(
                f"simulation of {spec.name} failed: {diagnostics.get('message')}",
                diagnostics, partial=failed,
            )
        with _interrupts_win(stop_after=False):
            row = write_outputs(built, traj, folder, write_rerun, invocation, canonical)
    return RunResult(spec.name, folder, built.spec_hash, False, traj, row)


_RERUN_OFF = ("0", "false", "off", "no")  # rerun's own values of RERUN that disable it
_WARNED: list[bool] = []


def recording_disabled() -> bool:
    """``RERUN=off`` (or 0, false, no) in the environment: rerun's switch that disables
    logging in the process. Runs then write no recording.rrd (one warning per process)
    instead of failing; checked without importing rerun."""
    return os.environ.get("RERUN", "").strip().lower() in _RERUN_OFF


def _warn_recording_disabled() -> None:
    if not _WARNED:
        _WARNED.append(True)
        sys.stderr.write(f"warning: RERUN={os.environ.get('RERUN', '')} in the environment "
                         "disables rerun: runs write no recording.rrd (unset RERUN to "
                         "write them)\n")


# errors of numerical linear algebra and floating point inside the simulation are
# numerical failures (exit code 3), not internal errors
_NUMERICAL = (ArithmeticError,)  # FloatingPointError, OverflowError, ZeroDivisionError


def _numerical_errors() -> tuple[type[BaseException], ...]:
    import numpy as np

    return (*_NUMERICAL, np.linalg.LinAlgError)


def _simulate(exp, progress) -> Trajectory:
    """``simulate``, except that an initial state that cannot be made consistent
    gives a one-sample trajectory at t = 0 (complete = false) instead of nothing,
    and that linear-algebra / floating-point errors become :class:`SimulationFailure`."""
    from pipeline.simulate.run import initial_vector

    numerical = _numerical_errors()
    try:
        initial_vector(exp)
    except (SimulationFailure, *numerical) as exc:
        if not isinstance(exc, SimulationFailure):
            exc = SimulationFailure(f"initial state: {type(exc).__name__}: {exc}",
                                    {"stage": "initial state"})
        traj = _initial_failure(exp, exc)
        if traj is None:
            raise exc from None
        return traj
    try:
        return simulate(exp, progress=progress)
    except numerical as exc:
        raise SimulationFailure(
            f"numerical error during the simulation: {type(exc).__name__}: {exc}",
            {"message": f"{type(exc).__name__}: {exc}"}) from None


def _initial_failure(exp, exc: SimulationFailure) -> Trajectory | None:
    import numpy as np

    from pipeline.simulate.initial import initial_state
    from pipeline.simulate.run import evaluate_outputs

    fos = exp.fos
    coords = fos.eom.system.coordinate_names
    try:
        q0 = np.array([exp.q0.get(c, 0.0) for c in coords], float)
        qd0 = np.array([exp.qd0.get(c, 0.0) for c in coords], float)
        p = exp.param_vector()
        x0 = initial_state(fos, q0, qd0, p[: fos.eom.system.p.numel()], exp.lambda0, False)
        x = np.concatenate([x0, np.zeros(2)])[None, :]
        traj = evaluate_outputs(exp, np.array([0.0]), x, p)
    except Exception:  # noqa: BLE001 - the original failure is what gets reported
        return None
    traj.complete = False
    traj.failure = {"message": str(exc), "t": 0.0, "stage": "initial state",
                    **exc.diagnostics,
                    "state": dict(zip(fos.state_names, x0.tolist(), strict=False))}
    traj.stats = {"nsteps": 0, "nfev": 0, "wall_s": 0.0, "solver": exp.solver.method}
    return traj


def write_outputs(built: Built, traj: Trajectory, folder: Path, write_rerun: bool,
                  invocation: dict | None = None, canonical: bool = True) -> dict:
    """Write everything into a temporary folder, then swap it into place.

    ``canonical``: the folder is the spec's own ``results/<name>/`` (recorded in
    run.json and the HDF5 with the overrides, ``[]`` for a canonical run)."""
    import yaml

    from pipeline.io.hdf5 import write_trajectory
    from pipeline.io.provenance import provenance

    spec, exp = built.spec, built.experiment
    overrides = [str(o) for o in (invocation or {}).get("overrides", [])]
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = folder.parent / f".{folder.name}.tmp-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    try:
        params = exp.system_parameters()
        extra = exp.model.metrics(traj, params) if exp.model.metrics and traj.complete else {}
        row = summary_row(spec.name, traj, built.spec_hash, extra)
        traj.metadata.update(extra)
        attrs = {
            "spec": yaml.safe_dump(built.resolved, sort_keys=True, allow_unicode=True),
            "spec_hash": built.spec_hash,
            "dde_version": __version__,
            "git_commit": git_commit(),
            "model": exp.model.name,
            "formulation": exp.fos.formulation,
            "created": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
            "nsteps": int(traj.stats.get("nsteps", 0)),
            "nfev": int(traj.stats.get("nfev", 0)),
            "wall_s": float(traj.stats.get("wall_s", 0.0)),
            "rhs_tier": str(traj.stats.get("rhs_tier", "vm")),
            "parameters": json.dumps(exp.params, sort_keys=True),
            "metrics": json.dumps(extra, sort_keys=True),
            "figure": spec.figure or "",
            "provenance": json.dumps(provenance(invocation), sort_keys=True),
            "canonical": bool(canonical),
            "overrides": overrides,  # a list: stored as JSON, read back as a list
        }
        timings = run_timings(exp, traj)
        clock = time.perf_counter()
        if spec.outputs.hdf5:
            write_trajectory(tmp / "trajectory.h5", traj, {**attrs, "timings": json.dumps(
                timings, sort_keys=True)})
        timings["write_hdf5_s"] = time.perf_counter() - clock
        if write_rerun:  # after the HDF5, timed apart (rerun's import included)
            clock = time.perf_counter()
            from pipeline.io.recording import write_recording

            scene = exp.model.scene(traj, exp.params, exp.terrain) if exp.model.scene else None
            write_recording(tmp / "recording.rrd", traj, scene, recording_name=spec.name)
            timings["write_recording_s"] = time.perf_counter() - clock
        clock = time.perf_counter()
        if spec.outputs.table:
            write_summary(tmp, [{**row, **{f"time_{k}": v for k, v in timings.items()}}],
                          dict(zip(traj.state_names, traj.state_units, strict=True)))
        timings["write_table_s"] = time.perf_counter() - clock
        timings["write_s"] = sum(v for k, v in timings.items() if k.startswith("write_"))
        row.update({f"time_{k}": v for k, v in timings.items()})
        (tmp / "spec.yaml").write_text(attrs["spec"])
        # run.json last: a folder with a complete run.json has every other file
        (tmp / "run.json").write_text(json.dumps(
            {"spec_hash": built.spec_hash, "complete": traj.complete, "name": spec.name,
             "failure": traj.failure, "rhs_tier": attrs["rhs_tier"], "timings": timings,
             "canonical": bool(canonical), "overrides": overrides,
             "recording": "recording.rrd" if write_rerun else (
                 f"skipped: RERUN={os.environ.get('RERUN')} in the environment"
                 if spec.outputs.rerun and recording_disabled() else "not asked for"),
             "command_line": _command_line(invocation),
             "provenance": provenance(invocation), "files": file_checksums(tmp)},
            indent=2, default=str))
        _fsync_tree(tmp)
        _swap_into_place(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return row


def _command_line(invocation: dict | None) -> str:
    """The command as a shell would take it (``dde run spec.yaml -s k=v``), or the API
    call that made the run."""
    import shlex

    invocation = invocation or {"argv": list(sys.argv)}
    if invocation.get("argv"):
        return shlex.join(str(a) for a in invocation["argv"])
    args = [repr(invocation.get("spec", "")), *(f"{o!r}" for o in invocation.get(
        "overrides", []))]
    return f"{invocation.get('api', 'python')}({', '.join(args)})"


def process_age() -> float:
    """Seconds since this process started (Linux /proc; NaN elsewhere)."""
    try:
        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        uptime = float(Path("/proc/uptime").read_text().split()[0])
        return uptime - ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return float("nan")


STARTUP_S: float | None = None  # set by the dde command: process start to its run command


def run_timings(exp, traj: Trajectory) -> dict[str, float]:
    """Where the run's time went [s]: start-up (interpreter and imports, the dde command
    only), resolve (validation, model declaration, hash), derive, formulate, design
    (controller and planners), close_loop, compile (gcc waited for), integrate (inside
    the integrators), simulate (the whole simulate() call, integrate included)."""
    out = {"startup_s": STARTUP_S} if STARTUP_S is not None else {}
    out.update({k: float(v) for k, v in exp.timings.items()})
    out["compile_s"] = out.get("compile_s", 0.0) + float(traj.stats.get("compile_s", 0.0))
    out["integrate_s"] = float(traj.stats.get("integrate_s", 0.0))
    out["simulate_s"] = float(traj.stats.get("wall_s", 0.0))
    return out


@contextlib.contextmanager
def _interrupts_win(stop_after: bool = True) -> Iterator[None]:
    """An interrupt (SIGINT, or SIGTERM where a Python handler turns it into
    KeyboardInterrupt) during the block ends in KeyboardInterrupt, even when a C
    extension swallowed it: CasADi's SWIG wrappers turn a KeyboardInterrupt raised
    while they convert numpy arguments into ``NotImplementedError: Wrong number or
    type of arguments``, and Fortran callbacks (LSODA) drop it. With ``stop_after``
    an interrupt swallowed entirely raises KeyboardInterrupt when the block ends."""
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
    try:
        yield
    except KeyboardInterrupt:
        raise
    except BaseException as exc:
        if hit:
            raise KeyboardInterrupt(f"interrupted ({type(exc).__name__} on the way)") from exc
        raise
    finally:
        for sig, prev in previous.items():
            signal.signal(sig, prev)
    if hit and stop_after:  # swallowed entirely and the block went on: stop now
        raise KeyboardInterrupt

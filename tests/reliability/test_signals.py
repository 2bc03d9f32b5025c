"""Interruption: SIGINT, SIGTERM and SIGKILL at random moments of real ``dde run``s.

Guarantees (docs/reliability.md):

- after SIGINT or SIGTERM, ``results/`` holds either nothing or a complete result:
  no ``.tmp-*`` folder, no ``*.partial`` file, no ``.old-*`` folder, no lock file;
- after SIGKILL, debris may remain, but only under hidden names, never as
  ``results/<name>``; the next run works, ignores it and removes it;
- every ``trajectory.h5`` found under ``results/<name>`` opens and is complete, and
  its ``run.json`` says so.

The kill schedule is seeded (``DDE_KILL_SEED``, default fixed) and mixes moments
chosen uniformly over a run with moments inside the write phase (after the
temporary folder appears). Two lanes run side by side; each lane reuses one
results folder, so debris of one kill meets the next run.
"""

from __future__ import annotations

import contextlib
import json
import os
import random
import re
import resource
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import pytest
import yaml

from dde.errors import SpecError
from dde.io.hdf5 import read_trajectory
from dde.io.store import clean_debris, destination_lock
from dde.run.assemble import build
from dde.run.job import run_spec
from dde.spec import load_spec
from tests.helpers import MANY_RUNS, cpu_seconds, wheel_pd_controller

NAME = "kill-wheel"
SPEC = {
    "name": NAME,
    "model": {"name": "flexible_wheel_2d"},
    "terrain": {"type": "flat"},
    "controller": wheel_pd_controller(),
    # ~0.2 s of simulation and ~0.4 s of writing (HDF5 + a 3 MB rerun recording); ~1.1 s
    # per process with the start-up
    "horizon": {"t_end": 20.0, "dt": 0.002},
    "solver": {"method": "cvodes_bdf", "rtol": 1.0e-9, "atol": 1.0e-11},
}
N_SAMPLES = 10_001
KILLS = int(os.environ.get("DDE_KILLS", "20"))  # the guarantee is for at least 20
SEED = int(os.environ.get("DDE_KILL_SEED", "20241213"))
LANES = 2
SOLVE_CPU_LIMIT_S = 60  # RLIMIT_CPU of a run meant to be stopped by a signal (minutes of CPU)
DEBRIS = re.compile(rf"\.{re.escape(NAME)}(?:\.(?:tmp|old)-[0-9a-f]{{8}}|\.lock)")
CMD = [sys.executable, "-c", "from dde.cli.main import main; main()"]


def dde_proc(cwd: Path, *args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    env.pop("DDE_DEBUG", None)
    return subprocess.Popen([*CMD, *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def finish(proc: subprocess.Popen, timeout: float = 60) -> tuple[int, str, str]:
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(
            f"dde run did not exit within {timeout} s: {err[-2000:]}") from None
    return proc.returncode, out, err


def assert_complete_result(folder: Path, spec_hash: str) -> None:
    """A result folder is whole: run.json, spec, tables, recording and a complete HDF5."""
    meta = json.loads((folder / "run.json").read_text())
    assert {k: meta[k] for k in ("spec_hash", "complete", "name", "failure")} == {
        "spec_hash": spec_hash, "complete": True, "name": NAME, "failure": None}
    assert meta["rhs_tier"] in ("vm", "compiled")
    traj, attrs = read_trajectory(folder / "trajectory.h5")
    assert traj.complete is True and attrs["spec_hash"] == spec_hash
    assert len(traj.t) == N_SAMPLES and traj.t[-1] == pytest.approx(20.0)
    assert (folder / "summary.csv").read_text().count("\n") == 2
    assert (folder / "spec.yaml").is_file()
    rrd = (folder / "recording.rrd").read_bytes()
    assert rrd[:4] == b"RRF2" and len(rrd) > 100_000
    assert sorted(p.name for p in folder.iterdir()) == [
        "recording.rrd", "run.json", "spec.yaml", "summary.csv", "summary.md", "trajectory.h5"]


def listing(work: Path) -> set[str]:
    results = work / "results"
    return {p.name for p in results.iterdir()} if results.exists() else set()


def check_after(work: Path, sig: int, spec_hash: str, before: set[str]) -> None:
    """``before``: what results/ held before this run (debris of an earlier SIGKILL
    stays until a run gets as far as the lock, which a very early kill does not)."""
    results = work / "results"
    now = listing(work)
    others = sorted(now - {NAME})
    if sig in (signal.SIGINT, signal.SIGTERM):
        new = sorted(set(others) - before)
        assert new == [], f"debris after {signal.Signals(sig).name}: {new}"
        partial = [p for p in work.rglob("*.partial")
                   if p.parent.name not in before]
        assert not partial, partial
    else:  # SIGKILL: only hidden debris, never a visible folder
        assert all(DEBRIS.fullmatch(e) for e in others), others
    if NAME in now:
        assert_complete_result(results / NAME, spec_hash)
    # nothing anywhere else in the work folder
    assert {p.name for p in work.iterdir()} <= {"results", "spec.yaml"}


def wait_for(pattern: str, folder: Path, proc: subprocess.Popen, limit: float,
             old: set[str] = frozenset()) -> bool:
    """Until an entry matching ``pattern`` and not in ``old`` appears in ``folder``."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit and proc.poll() is None:
        with contextlib.suppress(FileNotFoundError):
            if any(re.fullmatch(pattern, n) and n not in old for n in os.listdir(folder)):
                return True
        time.sleep(0.002)
    return False


def lane(work: Path, plan: list[tuple[int, str, float, bool]], spec_hash: str,
         log: list, errors: list) -> None:
    try:
        results = work / "results"
        for sig, moment, delay, force in plan:
            before = listing(work)
            proc = dde_proc(work, "run", "spec.yaml", "-q", *(["--force"] if force else []))
            if moment == "write":  # inside the write phase: our temporary folder exists
                wait_for(rf"\.{NAME}\.tmp-[0-9a-f]{{8}}", results, proc, 30, before)
            elif moment == "locked":  # the lock is taken: simulating (unless a stale
                wait_for(rf"\.{NAME}\.lock", results, proc, 30, before)  # lock remains)
            time.sleep(delay)
            writing = any(".tmp-" in n for n in listing(work) - before)
            if proc.poll() is None:
                proc.send_signal(sig)
            rc, _, err = finish(proc)
            allowed = {signal.SIGINT: {0, 1, 130, -signal.SIGINT},
                       signal.SIGTERM: {0, 130, -signal.SIGTERM},
                       signal.SIGKILL: {0, -signal.SIGKILL}}[sig]
            assert rc in allowed, (signal.Signals(sig).name, rc, err[-2000:])
            assert "internal error" not in err, err
            check_after(work, sig, spec_hash, before)
            log.append((signal.Signals(sig).name, moment, rc, writing))
        # afterwards a normal run works, ignores and removes any debris
        rc, _, err = finish(dde_proc(work, "run", "spec.yaml", "-q", "--force"))
        assert rc == 0, err
        assert sorted(p.name for p in results.iterdir()) == [NAME]
        assert_complete_result(results / NAME, spec_hash)
    except BaseException as exc:  # noqa: BLE001 - reported by the test thread
        errors.append(exc)


@MANY_RUNS
def test_random_kills_never_leave_a_partial_or_corrupt_result(tmp_path):
    """At least 20 real ``dde run`` processes killed at seeded random moments."""
    assert KILLS >= 20 or "DDE_KILLS" in os.environ
    rng = random.Random(SEED)
    sigs = [signal.SIGINT, signal.SIGTERM, signal.SIGKILL]
    plan = []
    for i in range(KILLS):
        sig = sigs[i % 3] if i < 6 else rng.choice(sigs)
        moment = rng.choice(["anytime", "write", "write", "locked"])
        # the write phase lasts ~0.5 s (HDF5, tables, a 3 MB recording, the swap)
        delay = {"anytime": rng.uniform(0.0, 2.5), "write": rng.uniform(0.0, 0.4),
                 "locked": rng.uniform(0.0, 0.3)}[moment]
        plan.append((sig, moment, delay, rng.random() < 0.9))  # else maybe up to date
    works = [tmp_path / f"lane{k}" for k in range(LANES)]
    for w in works:
        w.mkdir()
        (w / "spec.yaml").write_text(yaml.safe_dump(SPEC))
    spec_hash = build(load_spec(works[0] / "spec.yaml")).spec_hash
    logs: list[list] = [[] for _ in works]
    errors: list[BaseException] = []
    threads = [threading.Thread(target=lane, args=(w, plan[k::LANES], spec_hash, logs[k],
                                                   errors)) for k, w in enumerate(works)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    assert not any(t.is_alive() for t in threads), "a lane hung"
    if errors:
        raise errors[0]
    log = [entry for lg in logs for entry in lg]
    assert len(log) == KILLS
    print("kills (signal, moment, exit code, while writing):", Counter(log))
    # the schedule really hit the interesting moments
    assert sum(1 for _, _, _, writing in log if writing) >= 3, Counter(log)
    assert {rc for *_, rc, _ in log} & {130, -signal.SIGKILL}


# --------------------------------------------------------------------------- precise cases


def _prepare(work: Path) -> Path:
    work.mkdir(exist_ok=True)
    path = work / "spec.yaml"
    spec = dict(SPEC, horizon={"t_end": 0.5, "dt": 0.01}, outputs={"rerun": False})
    path.write_text(yaml.safe_dump(spec))
    return path


def test_stale_debris_is_cleaned_by_the_next_run_and_nothing_else(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = _prepare(tmp_path)
    results = tmp_path / "results"
    results.mkdir()
    stale = [results / f".{NAME}.tmp-deadbeef", results / f".{NAME}.old-0123abcd"]
    for s in stale:
        s.mkdir()
        (s / "trajectory.h5.partial").write_bytes(b"\x89HDF half")
        (s / "run.json").write_text('{"complete": true}')  # debris never counts
    (results / f".{NAME}.lock").write_text("")
    keep = [results / ".other.tmp-deadbeef", results / f".{NAME}.tmp-notours",
            results / f".{NAME}x.tmp-deadbeef", results / "unrelated"]
    for k in keep:
        k.mkdir()
    res = run_spec(path, recording=False)
    assert not res.skipped
    assert sorted(p.name for p in results.iterdir()) == sorted([NAME, *(k.name for k in keep)])
    traj, _ = read_trajectory(results / NAME / "trajectory.h5")
    assert traj.complete


def test_debris_never_counts_as_up_to_date(tmp_path, monkeypatch):
    """A killed run's temporary folder with a complete-looking run.json is ignored."""
    monkeypatch.chdir(tmp_path)
    path = _prepare(tmp_path)
    b = build(load_spec(path))
    tmp = tmp_path / "results" / f".{NAME}.tmp-0badf00d"
    tmp.mkdir(parents=True)
    (tmp / "run.json").write_text(json.dumps({"spec_hash": b.spec_hash, "complete": True}))
    res = run_spec(path, recording=False)
    assert not res.skipped and not tmp.exists()


def test_clean_debris_handles_symlinks_without_following(tmp_path):
    target = tmp_path / "precious"
    target.mkdir()
    (target / "keep.txt").write_text("keep")
    results = tmp_path / "results"
    results.mkdir()
    (results / f".{NAME}.tmp-abcdef01").symlink_to(target, target_is_directory=True)
    removed = clean_debris(results / NAME)
    assert [p.name for p in removed] == [f".{NAME}.tmp-abcdef01"]
    assert (target / "keep.txt").read_text() == "keep"


@pytest.mark.parametrize("stage", ["hdf5", "summary", "spec", "swap"])
def test_keyboard_interrupt_at_each_write_stage(stage, tmp_path, monkeypatch):
    """In-process: an interrupt at any stage leaves the earlier result and no debris."""
    import dde.io.store as store
    import dde.run.single as runner

    monkeypatch.chdir(tmp_path)
    path = _prepare(tmp_path)
    run_spec(path, recording=False)
    results = tmp_path / "results"
    before = {p.name: p.read_bytes() for p in (results / NAME).iterdir()}

    def boom(*args, **kwargs):
        raise KeyboardInterrupt

    if stage == "hdf5":
        monkeypatch.setattr("dde.io.hdf5._write_root_attrs", boom)
    elif stage == "summary":
        monkeypatch.setattr(runner, "write_summary", boom)
    elif stage == "spec":
        monkeypatch.setattr(store, "_fsync_tree", boom)
    else:
        monkeypatch.setattr(store, "_renameat2", boom)
    with pytest.raises(KeyboardInterrupt):
        run_spec(path, recording=False, force=True)
    assert sorted(p.name for p in results.iterdir()) == [NAME]
    assert {p.name: p.read_bytes() for p in (results / NAME).iterdir()} == before


def test_swap_without_renameat2_rolls_back_on_failure(tmp_path, monkeypatch):
    """The portable two-rename swap restores the old result if the second rename fails."""
    import dde.io.store as store

    monkeypatch.chdir(tmp_path)
    path = _prepare(tmp_path)
    run_spec(path, recording=False)
    results = tmp_path / "results"
    before = (results / NAME / "trajectory.h5").read_bytes()
    monkeypatch.setattr(store, "_renameat2", lambda *a: False)
    real = os.replace
    calls = []

    def flaky(src, dst):
        calls.append((Path(src).name, Path(dst).name))
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(src, dst)

    monkeypatch.setattr(store.os, "replace", flaky)
    with pytest.raises(KeyboardInterrupt):
        run_spec(path, recording=False, force=True)
    assert (results / NAME / "trajectory.h5").read_bytes() == before
    assert sorted(p.name for p in results.iterdir()) == [NAME]
    monkeypatch.setattr(store.os, "replace", real)
    res = run_spec(path, recording=False, force=True)  # and the portable swap works
    assert not res.skipped and sorted(p.name for p in results.iterdir()) == [NAME]


def test_sigterm_while_waiting_for_the_lock_exits_130(tmp_path):
    """A run blocked behind another run of the same destination can still be stopped."""
    path = _prepare(tmp_path)
    with destination_lock((tmp_path / "results" / NAME).resolve()):
        proc = dde_proc(tmp_path, "run", str(path), "-q")
        assert wait_for(r"never", tmp_path, proc, 4) is False  # it waits (for up to 4 s)
        assert proc.poll() is None
        proc.send_signal(signal.SIGTERM)
        rc, _, err = finish(proc, 30)
    assert rc == 130 and "interrupted" in err
    assert not (tmp_path / "results" / NAME).exists()


@pytest.mark.parametrize("method", ["rk45", "lsoda"])
def test_sigterm_during_a_scipy_solve_exits_130(method, tmp_path):
    """Each right-hand side of scipy's integrators is a Python callback into CasADi,
    whose argument conversion swallows a KeyboardInterrupt raised there (about one
    SIGTERM in two was lost, and the run went on). The next callback re-raises it."""
    name = f"term-{method}"
    spec = {"name": name, "model": {"name": "pendulum"},
            "initial": {"q": {"x": 1.0, "y": 0.0}},
            "horizon": {"t_end": 1000.0, "dt": 0.1},  # minutes of RK45 / LSODA
            "solver": {"method": method, "rtol": 1.0e-10, "atol": 1.0e-12},
            "outputs": {"rerun": False}}
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec))

    def limits():  # a run that goes on is killed (SIGXCPU): counts, never wall clock
        resource.setrlimit(resource.RLIMIT_CPU, (SOLVE_CPU_LIMIT_S, SOLVE_CPU_LIMIT_S))

    log = tmp_path / "log.txt"
    with open(log, "wb") as sink:
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        env.pop("DDE_DEBUG", None)
        proc = subprocess.Popen([*CMD, "run", str(path), "-q"], cwd=tmp_path, stdout=sink,
                                stderr=sink, env=env, preexec_fn=limits)
        assert wait_for(rf"\.{name}\.lock", tmp_path / "results", proc, 600), log.read_text()
        # the solve starts right after the lock is taken: let it run 2 s of CPU time
        locked = cpu_seconds(proc.pid)
        while proc.poll() is None and cpu_seconds(proc.pid) < locked + 2.0:
            time.sleep(0.01)  # polling only; what decides is the child's CPU time
        assert proc.poll() is None, log.read_text()
        at_signal = cpu_seconds(proc.pid)
        proc.send_signal(signal.SIGTERM)
        _, status, usage = os.wait4(proc.pid, 0)
    rc, err = os.waitstatus_to_exitcode(status), log.read_text()
    assert rc == 130 and "interrupted" in err, (rc, err[-2000:])
    # stopped at once, not solving on: CPU seconds after the signal (was < 5 s wall)
    assert usage.ru_utime + usage.ru_stime - at_signal < 5.0
    assert listing(tmp_path) == set()


def test_lock_file_that_is_a_symlink_is_refused(tmp_path):
    results = tmp_path / "results"
    results.mkdir()
    (tmp_path / "elsewhere").write_text("not a lock")
    (results / f".{NAME}.lock").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(SpecError) as info, destination_lock(results / NAME):
        pass
    assert "cannot write beside the destination" in str(info.value)
    assert (tmp_path / "elsewhere").read_text() == "not a lock"


@pytest.mark.parametrize("how", ["converted", "swallowed"])
def test_an_interrupt_swallowed_by_a_c_extension_still_interrupts(how, tmp_path, monkeypatch):
    """CasADi's SWIG layer turns a KeyboardInterrupt raised while it converts
    arguments into NotImplementedError; a Fortran callback may drop it. Either way
    the run ends in KeyboardInterrupt (exit 130) and writes nothing."""
    from dde.simulate.run import simulate as real

    monkeypatch.chdir(tmp_path)
    path = _prepare(tmp_path)

    def swallowing(exp, progress=None, **kwargs):  # kwargs: the runner's HDF5 stream
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.5)  # the handler runs here and raises KeyboardInterrupt
        except KeyboardInterrupt:
            if how == "converted":
                raise NotImplementedError("Wrong number or type of arguments") from None
        return real(exp, progress, **kwargs)

    monkeypatch.setattr("dde.simulate.run.simulate", swallowing)
    with pytest.raises(KeyboardInterrupt):
        run_spec(path, recording=False)
    assert listing(tmp_path) == set()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


def test_an_early_interrupt_exits_130(monkeypatch):
    import dde.cli.main as cli

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "app", interrupted)
    monkeypatch.setattr(cli, "_CONSOLE", [False])  # main() marks the process as the command
    try:
        cli.main()
    except SystemExit as exc:
        assert exc.code == 130
    except KeyboardInterrupt:
        pytest.fail("KeyboardInterrupt escaped main()")
    else:
        pytest.fail("main() returned")

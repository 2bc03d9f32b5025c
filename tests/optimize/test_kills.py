"""``dde optimize`` under signals and concurrency: the lifecycle every run has
(dde.run.job.run_one) proved on real processes (docs/reliability.md).

- SIGINT, SIGTERM or SIGKILL at random moments of ``dde optimize --force`` over a good
  optimum: the previous optimum stays complete (run.json, every file with its recorded
  checksum, optimize.json and the replay readable) every time; SIGINT/SIGTERM leave no
  debris, SIGKILL only hidden debris that the next run removes.
- ``dde optimize`` of one spec in several processes at once: they take turns on the
  destination's lock; without ``--force`` one solves and the others find its result up
  to date; nothing is corrupted.
"""

from __future__ import annotations

import json
import os
import random
import re
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path

import yaml

from dde.io.hdf5 import read_trajectory
from dde.io.store import is_up_to_date
from dde.run.job import prepare
from tests.helpers import MANY_RUNS

NAME = "kill-pendulum-transfer"
SPEC = {
    "name": NAME, "model": {"name": "pendulum"},
    "formulation": {"method": "lambda_dot", "alpha": 5.0, "beta": 5.0},
    "horizon": {"t_end": 2.0, "dt": 0.002},
    "solver": {"method": "cvodes_bdf", "rtol": 1e-10, "atol": 1e-12},
    "optimize": {"scheme": "radau", "degree": 3, "intervals": 40,
                 "inputs": {"tau_x": {"shape": "polynomial", "degree": 1, "continuous": True}},
                 "objective": {"effort": {"tau_x": 1.0}},
                 "terminal": {"x": 0.05, "x_dot": 0.0}, "guess": "initial"},
}
KILLS = int(os.environ.get("DDE_KILLS", "20"))  # the guarantee is for at least 20
SEED = int(os.environ.get("DDE_KILL_SEED", "20261225"))
LANES = 2
CMD = [sys.executable, "-c", "from dde.cli.main import main; main()"]
HIDDEN = re.compile(rf"\.{re.escape(NAME)}(?:\.(?:tmp|old)-[0-9a-f]{{8}}|\.lock)")


def _proc(cwd: Path, *args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    env.pop("DDE_DEBUG", None)
    # its own session: a SIGINT reaches it as a terminal's Ctrl-C would (a background
    # job of a shell starts with SIGINT ignored)
    return subprocess.Popen([*CMD, *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env,
                            start_new_session=True)


def _finish(proc: subprocess.Popen, timeout: float = 120) -> tuple[int, str, str]:
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(
            f"dde optimize did not exit within {timeout} s: {err[-2000:]}") from None
    return proc.returncode, out, err


def _assert_good_optimum(folder: Path, key: str) -> None:
    """Complete and readable: every recorded file with its checksum, optimize.json and
    the replay's trajectory."""
    assert is_up_to_date(folder, key, need=("replay/trajectory.h5", "replay/recording.rrd"))
    info = json.loads((folder / "optimize.json").read_text())
    assert info["success"] and info["complete"] and info["hash"] == key
    assert info["replay_terminal_error_max"] < 1e-3
    traj, attrs = read_trajectory(folder / "replay" / "trajectory.h5")
    assert traj.complete and traj.t[-1] == 2.0


def _wait_for(pattern: str, folder: Path, proc: subprocess.Popen, limit: float,
              old: set[str]) -> None:
    """Until an entry matching ``pattern`` and not in ``old`` (debris of an earlier
    SIGKILL) appears in ``folder``."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit and proc.poll() is None:
        try:
            if any(re.fullmatch(pattern, n) and n not in old for n in os.listdir(folder)):
                return
        except FileNotFoundError:
            pass
        time.sleep(0.002)


def _lane(work: Path, plan: list, key: str, log: list, errors: list) -> None:
    try:
        results = work / "results"
        folder = results / NAME
        for sig, moment, delay in plan:
            old = set(os.listdir(results))
            proc = _proc(work, "optimize", "spec.yaml", "-q", "--force")
            if moment == "staging":  # solving, replaying or writing: its staging exists
                _wait_for(rf"\.{NAME}\.tmp-[0-9a-f]{{8}}", results, proc, 60, old)
            elif moment == "replay":  # the optimum written, the replay running
                t0 = time.monotonic()
                while time.monotonic() - t0 < 60 and proc.poll() is None:
                    if any(".tmp-" in n and n not in old and (results / n / "replay.yaml")
                           .exists() for n in os.listdir(results)):
                        break
                    time.sleep(0.002)
            time.sleep(delay)
            staged = any(".tmp-" in n for n in set(os.listdir(results)) - old)
            if proc.poll() is None:
                proc.send_signal(sig)
            rc, _, err = _finish(proc)
            allowed = {signal.SIGINT: {0, 130}, signal.SIGTERM: {0, 130},
                       signal.SIGKILL: {0, -signal.SIGKILL}}[sig]
            assert rc in allowed, (signal.Signals(sig).name, moment, rc, err[-2000:])
            assert "internal error" not in err and "Traceback" not in err, err
            others = sorted(set(os.listdir(results)) - {NAME})
            if sig == signal.SIGKILL:
                assert all(HIDDEN.fullmatch(n) for n in others), others
            else:
                assert others == [], (signal.Signals(sig).name, others)
            _assert_good_optimum(folder, key)  # the previous one, or the new one (rc 0)
            log.append((signal.Signals(sig).name, moment, rc, staged))
        rc, _, err = _finish(_proc(work, "optimize", "spec.yaml", "-q", "--force"))
        assert rc == 0, err
        assert os.listdir(results) == [NAME]  # the next run removed every debris
        _assert_good_optimum(folder, key)
    except BaseException as exc:  # noqa: BLE001 - reported by the test thread
        errors.append(exc)


def _work(path: Path) -> Path:
    path.mkdir()
    (path / "spec.yaml").write_text(yaml.safe_dump(SPEC))
    return path


@MANY_RUNS
def test_random_kills_of_dde_optimize_keep_the_previous_optimum(tmp_path):
    assert KILLS >= 20 or "DDE_KILLS" in os.environ
    rng = random.Random(SEED)
    sigs = [signal.SIGINT, signal.SIGTERM, signal.SIGKILL]
    plan = []
    for i in range(KILLS):
        sig = sigs[i % 3] if i < 6 else rng.choice(sigs)
        moment = rng.choice(["anytime", "staging", "staging", "replay"])
        delay = {"anytime": rng.uniform(0.3, 2.5), "staging": rng.uniform(0.0, 0.6),
                 "replay": rng.uniform(0.0, 0.2)}[moment]
        plan.append((sig, moment, delay))
    works = [_work(tmp_path / f"lane{k}") for k in range(LANES)]
    key = prepare(yaml.safe_load((works[0] / "spec.yaml").read_text())).key
    for w in works:  # the good optimum every kill is made over
        rc, _, err = _finish(_proc(w, "optimize", "spec.yaml", "-q"))
        assert rc == 0, err
        _assert_good_optimum(w / "results" / NAME, key)
    logs: list[list] = [[] for _ in works]
    errors: list[BaseException] = []
    threads = [threading.Thread(target=_lane, args=(w, plan[k::LANES], key, logs[k], errors))
               for k, w in enumerate(works)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=600)
    assert not any(t.is_alive() for t in threads), "a lane hung"
    if errors:
        raise errors[0]
    log = [entry for lg in logs for entry in lg]
    assert len(log) == KILLS
    print("kills (signal, moment, exit code, while staged):", Counter(log))
    assert sum(1 for *_, staged in log if staged) >= 5, Counter(log)  # hit mid-solve
    assert {rc for _, _, rc, _ in log} & {130, -signal.SIGKILL}


@MANY_RUNS
def test_concurrent_dde_optimize_of_one_spec_take_turns(tmp_path):
    """Two without --force on an empty folder: one solves, the other waits for the lock
    and finds that result up to date. Then four with --force at once (issue 31: several
    exited 1 sharing a temporary name): each solves in turn, every one exits 0, and the
    result is one complete optimum."""
    work = _work(tmp_path / "w")
    key = prepare(SPEC).key
    procs = [_proc(work, "optimize", "spec.yaml") for _ in range(2)]
    outs = [_finish(p) for p in procs]
    assert [rc for rc, *_ in outs] == [0, 0], [err for *_, err in outs]
    assert sorted("up to date" in out for _, out, _ in outs) == [False, True], outs
    _assert_good_optimum(work / "results" / NAME, key)
    procs = [_proc(work, "optimize", "spec.yaml", "-q", "--force") for _ in range(4)]
    outs = [_finish(p) for p in procs]
    assert [rc for rc, *_ in outs] == [0, 0, 0, 0], [err for *_, err in outs]
    assert os.listdir(work / "results") == [NAME]
    _assert_good_optimum(work / "results" / NAME, key)

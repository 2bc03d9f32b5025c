"""Concurrency: runs of the same destination never corrupt each other.

``run_built`` holds ``fcntl.flock`` on ``results/.<name>.lock`` for the whole run
(up-to-date check, simulation, swap), and publishes with an atomic
``renameat2(RENAME_EXCHANGE)``. So

- two ``dde run`` of one unchanged spec at once: one simulates, the other waits,
  then finds the result up to date;
- with ``--force``: both simulate, one after the other, and the folder always
  holds one complete result (never a mixture, never missing once written);
- the final swap is safe against a concurrent swap, and readers never see the
  destination missing while it is being replaced.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from dde.io.hdf5 import read_trajectory
from dde.io.store import _swap_into_place, destination_lock
from dde.run.assemble import build
from dde.spec import load_spec
from tests.helpers import MANY_RUNS, wheel_pd_controller

pytestmark = MANY_RUNS  # several dde runs or publishers at once

NAME = "conc-wheel"
SPEC = {
    "name": NAME,
    "model": {"name": "flexible_wheel_2d"},
    "terrain": {"type": "flat"},
    "controller": wheel_pd_controller(),
    "horizon": {"t_end": 5.0, "dt": 0.002},
    "outputs": {"rerun": False},
}
CMD = [sys.executable, "-c", "from dde.cli.main import main; main()"]


def start(cwd: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen([*CMD, *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def finish_all(procs: list[subprocess.Popen], timeout: float = 120) -> list[tuple[int, str]]:
    out = []
    for p in procs:
        o, e = p.communicate(timeout=timeout)
        out.append((p.returncode, o + e))
    return out


def check_result(folder: Path, spec_hash: str) -> None:
    meta = json.loads((folder / "run.json").read_text())
    assert {k: meta[k] for k in ("spec_hash", "complete", "name", "failure")} == {
        "spec_hash": spec_hash, "complete": True, "name": NAME, "failure": None}
    assert meta["rhs_tier"] in ("vm", "compiled")
    traj, attrs = read_trajectory(folder / "trajectory.h5")
    assert traj.complete and attrs["spec_hash"] == spec_hash and len(traj.t) == 2501
    assert sorted(p.name for p in folder.iterdir()) == [
        "run.json", "spec.yaml", "summary.csv", "summary.md", "trajectory.h5"]


@pytest.fixture
def spec_dir(tmp_path: Path) -> tuple[Path, str]:
    (tmp_path / "spec.yaml").write_text(yaml.safe_dump(SPEC))
    return tmp_path, build(load_spec(tmp_path / "spec.yaml")).spec_hash


def test_two_runs_at_once_one_simulates_the_other_finds_it_up_to_date(spec_dir):
    work, h = spec_dir
    results = finish_all([start(work, "run", "spec.yaml"), start(work, "run", "spec.yaml")])
    assert [rc for rc, _ in results] == [0, 0], results
    outputs = sorted(out for _, out in results)
    assert sum("wrote" in o for o in outputs) == 1, outputs
    assert sum("up to date" in o for o in outputs) == 1, outputs
    assert sorted(p.name for p in (work / "results").iterdir()) == [NAME]
    check_result(work / "results" / NAME, h)


def test_three_forced_runs_at_once_leave_one_complete_result(spec_dir):
    work, h = spec_dir
    procs = [start(work, "run", "spec.yaml", "--force", "-q") for _ in range(3)]
    results = finish_all(procs)
    assert [rc for rc, _ in results] == [0, 0, 0], results
    assert sorted(p.name for p in (work / "results").iterdir()) == [NAME]  # no debris
    check_result(work / "results" / NAME, h)


def test_forced_run_beside_a_reader_never_shows_a_missing_or_partial_result(spec_dir):
    """While forced runs replace the result, a reader always finds a whole one."""
    work, h = spec_dir
    assert finish_all([start(work, "run", "spec.yaml", "-q")])[0][0] == 0
    folder = work / "results" / NAME
    procs = [start(work, "run", "spec.yaml", "--force", "-q") for _ in range(2)]
    reads = 0
    while any(p.poll() is None for p in procs):
        check_result(folder, h)  # raises if missing, partial or mixed
        reads += 1
    assert [rc for rc, _ in finish_all(procs)] == [0, 0]
    assert reads > 0
    check_result(folder, h)


# --------------------------------------------------------------------------- the swap itself


def _publisher(root: str, ident: int, rounds: int, errors) -> None:
    """Publish ``rounds`` folders (a.txt and b.txt carrying ``ident``) as root/x."""
    try:
        dest = Path(root) / "x"
        for r in range(rounds):
            with destination_lock(dest):
                tmp = Path(root) / f".x.tmp-{ident:04x}{r:04x}"
                tmp.mkdir()
                for f in ("a.txt", "b.txt", "run.json"):
                    (tmp / f).write_text(f"{ident}:{r}")
                _swap_into_place(tmp, dest)
    except BaseException as exc:  # noqa: BLE001 - reported to the parent
        errors.put(repr(exc))


def _reader(root: str, stop, errors, counts) -> None:
    """The destination is never missing, and the folder at it is never partial.

    (A reader that opened the previous generation just before the swap may watch
    it being deleted: only a partial listing of the folder that is *still* at the
    destination is an error. The listing is made through an open descriptor, which
    pins the inode: comparing bare inode numbers of two stat calls was fooled by
    a deleted generation's number being reused by a newer one.)"""
    dest = Path(root) / "x"
    seen = 0
    while not stop.is_set():
        try:
            fd = os.open(dest, os.O_RDONLY | os.O_DIRECTORY)
        except FileNotFoundError:
            errors.put("destination missing")
            continue
        try:  # the open fd pins the inode: its number cannot be reused meanwhile
            names = sorted(os.listdir(fd))
            listed = os.fstat(fd).st_ino
            try:
                now = os.stat(dest).st_ino
            except FileNotFoundError:
                errors.put("destination missing")
                continue
        finally:
            os.close(fd)
        if listed == now and names != ["a.txt", "b.txt", "run.json"]:
            errors.put(f"partial folder at the destination: {names}")
        seen += 1
    counts.put(seen)


def test_concurrent_swaps_are_serialized_and_never_leave_the_destination_missing(tmp_path):
    ctx = mp.get_context("fork")
    root = tmp_path / "results"
    root.mkdir()
    first = root / ".x.tmp-ffffffff"
    first.mkdir()
    for f in ("a.txt", "b.txt", "run.json"):
        (first / f).write_text("seed")
    _swap_into_place(first, root / "x")
    errors, counts, stop = ctx.Queue(), ctx.Queue(), ctx.Event()
    reader = ctx.Process(target=_reader, args=(str(root), stop, errors, counts))
    reader.start()
    writers = [ctx.Process(target=_publisher, args=(str(root), i, 40, errors))
               for i in range(4)]
    t0 = time.monotonic()
    for w in writers:
        w.start()
    for w in writers:
        w.join(timeout=60)
    stop.set()
    reader.join(timeout=30)
    assert all(w.exitcode == 0 for w in writers) and reader.exitcode == 0
    problems = []
    while not errors.empty():
        problems.append(errors.get())
    assert problems == [], problems[:5]
    assert counts.get(timeout=5) > 0
    assert sorted(p.name for p in root.iterdir()) == ["x"]  # no tmp, old or lock left
    assert (root / "x" / "a.txt").read_text() == (root / "x" / "b.txt").read_text()
    assert time.monotonic() - t0 < 60


def test_the_lock_excludes_a_second_holder(tmp_path):
    """flock conflicts across processes: a second holder waits until the first leaves."""
    ctx = mp.get_context("fork")
    dest = tmp_path / "results" / "x"
    entered = ctx.Event()
    release = ctx.Event()
    times = ctx.Queue()

    def hold():
        with destination_lock(dest):
            entered.set()
            release.wait(10)
            times.put(("first-left", time.monotonic()))

    def second():
        entered.wait(10)
        with destination_lock(dest):
            times.put(("second-entered", time.monotonic()))

    p1, p2 = ctx.Process(target=hold), ctx.Process(target=second)
    p1.start()
    p2.start()
    assert entered.wait(10)
    time.sleep(0.5)
    assert times.empty()  # the second is still waiting
    release.set()
    p1.join(10)
    p2.join(10)
    events = dict(times.get(timeout=5) for _ in range(2))
    assert events["second-entered"] >= events["first-left"]
    assert not (tmp_path / "results" / ".x.lock").exists()

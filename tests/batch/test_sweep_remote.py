"""Sweeps on a Dask cluster whose workers cannot see the client's results folder.

A scheduler and two workers run as separate processes (``dask scheduler``, ``dask
worker``) with their own working and temporary folders; each worker runs in a private
mount namespace where an empty tmpfs covers the client's folder, so the client's
results path does not exist on the workers' side (the cloud cluster of issue 21, on
one machine). Needs mount namespaces (``unshare -m``, root); skipped elsewhere.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest
import yaml

from dde.batch.sweep import plan_from_raw, read_table, run_sweep
from dde.batch.transfer import missing_outputs
from tests.batch.test_sweep import BASE
from tests.helpers import MANY_RUNS

pytest.importorskip("distributed")


def _namespaces_work() -> bool:
    if not shutil.which("unshare") or not sys.platform.startswith("linux"):
        return False
    probe = subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs tmpfs /mnt"],
                           capture_output=True)
    return probe.returncode == 0


pytestmark = [pytest.mark.skipif(not _namespaces_work(),
                                 reason="needs mount namespaces (unshare -m as root)"),
              MANY_RUNS]  # a scheduler, two workers and the client


class Cluster:
    """A scheduler and ``n`` workers, each worker blind to ``hidden`` (a tmpfs over it)."""

    def __init__(self, root: Path, hidden: Path, n: int = 2):
        self.root = root
        self.procs: list[subprocess.Popen] = []
        root.mkdir(parents=True, exist_ok=True)
        env = {k: v for k, v in os.environ.items() if not k.startswith("DASK_")}
        env["DASK_DISTRIBUTED__WORKER__DAEMON"] = "False"
        self.file = root / "scheduler.json"
        sched_dir = root / "scheduler"
        sched_dir.mkdir()
        self.procs.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
             "--port", "0", "--no-dashboard", "--dashboard-address", "127.0.0.1:0",
             "--scheduler-file", str(self.file)],  # its HTTP server: not on 8787
            cwd=sched_dir, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True))
        for _ in range(6000):  # a hang guard (5 min), generous for a loaded machine
            if self.file.is_file() and self.file.stat().st_size:
                break
            if self.procs[0].poll() is not None:
                break
            time.sleep(0.05)
        if not (self.file.is_file() and self.file.stat().st_size):
            self.close()
            raise AssertionError("the Dask scheduler never wrote its scheduler file")
        self.address = json.loads(self.file.read_text())["address"]
        for i in range(n):
            wdir, wtmp = root / f"worker{i}", root / f"worker{i}-tmp"
            wdir.mkdir()
            wtmp.mkdir()
            script = (f'mount -t tmpfs tmpfs "{hidden}" && cd "{wdir}" && exec env '
                      f'TMPDIR="{wtmp}" "{sys.executable}" -m distributed.cli.dask_worker '
                      f'"{self.address}" --nworkers 1 --nthreads 1 --no-dashboard '
                      f'--dashboard-address 127.0.0.1:0 '
                      f'--local-directory "{wtmp}" --name w{i}')
            self.procs.append(subprocess.Popen(
                ["unshare", "-m", "sh", "-c", script], env=env, stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL, start_new_session=True))

    def kill_worker(self, i: int) -> None:
        os.killpg(self.procs[1 + i].pid, signal.SIGKILL)
        self.procs[1 + i].wait()

    def close(self) -> None:
        for p in reversed(self.procs):
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait()


def _blind_cluster(root: Path):
    client = root / "client"
    client.mkdir()
    cluster = Cluster(root / "cluster", hidden=client)
    try:
        yield cluster, client
    finally:
        cluster.close()


@pytest.fixture(scope="module")
def shared_cluster(tmp_path_factory):
    """One cluster for the tests that leave it as they found it (each sweep has a name
    of its own): a scheduler and two workers started once instead of per test."""
    yield from _blind_cluster(tmp_path_factory.mktemp("shared-cluster"))


@pytest.fixture
def blind_cluster(tmp_path):
    """A cluster of the test's own (it kills a worker)."""
    yield from _blind_cluster(tmp_path)


def _state(path: Path) -> bytes:
    with h5py.File(path, "r") as f:
        return np.asarray(f["state"]).tobytes()


def _plan(n: int, name: str, t_end: float = 0.5):
    ks = [float(k) for k in np.linspace(100.0, 1000.0, n)]
    raw = {**BASE, "horizon": {**BASE["horizon"], "t_end": t_end},
           "sweep": {"name": name, "parameters": {"model.params.k": ks}}}
    return plan_from_raw(raw)


def test_workers_that_cannot_see_the_results_folder_return_the_outputs(shared_cluster,
                                                                       tmp_path):
    cluster, client = shared_cluster
    plan = _plan(6, "blind")
    local = run_sweep(plan, tmp_path / "local", jobs=2)
    remote = run_sweep(plan, client / "results", scheduler=cluster.address)
    assert local.ok and remote.ok, read_table(remote.folder)["error"].tolist()
    assert remote.ran == 6 and "returned to the client" in remote.backend
    # the workers ran on their own disks: two worker processes, none in this process
    assert len(remote.workers) == 2 and all(not k.endswith(f":{os.getpid()}")
                                            for k in remote.workers)
    for r in plan.runs:
        folder = remote.folder / "runs" / r.spec_hash
        assert missing_outputs(folder, r.spec_hash) == []
        assert _state(folder / "trajectory.h5") == \
            _state(local.folder / "runs" / r.spec_hash / "trajectory.h5")
    ta, tb = read_table(local.folder), read_table(remote.folder)
    cols = [c for c in ta.columns if c not in {"wall_s", "cached"} and not c.startswith("time_")]
    pd.testing.assert_frame_equal(ta[cols], tb[cols])
    # nothing but finished run folders in the client's runs/ (no debris of the transfer)
    assert sorted(p.name for p in (remote.folder / "runs").iterdir()) == \
        sorted(r.spec_hash for r in plan.runs)

    # the workers' code is checked against the client's before any run
    again = run_sweep(plan, client / "results", scheduler=cluster.address, force=True)
    assert again.ok and again.ran == 6


def test_a_run_reported_done_without_its_files_is_an_error_naming_the_worker(shared_cluster):
    """--shared-results on workers without the shared folder: the old silent loss."""
    cluster, client = shared_cluster
    plan = _plan(3, "lost")
    res = run_sweep(plan, client / "results", scheduler=cluster.address, shared_results=True)
    table = read_table(res.folder)
    assert res.errors == 3 and not res.ok and res.ran == 3
    for err in table["error"]:
        assert "reported the run done" in err and "lacks the run folder itself" in err
        assert "worker " in err and ":" in err.split("worker ", 1)[1].split()[0]
    assert set(table["status"]) == {"error"}


def test_killing_a_worker_mid_sweep_loses_no_finished_run_and_a_restart_resumes(
        blind_cluster, tmp_path):
    cluster, client = blind_cluster
    spec = tmp_path / "spec.yaml"
    ks = [float(k) for k in np.linspace(100.0, 1000.0, 12)]
    spec.write_text(yaml.safe_dump({**BASE, "horizon": {"t_end": 1.5, "dt": 0.01},
                                    "sweep": {"name": "killed",
                                              "parameters": {"model.params.k": ks}}}))
    results = client / "results"
    exe = [str(Path(sys.executable).with_name("dde"))]
    cmd = [*exe, "sweep", str(spec), "--scheduler", cluster.address, "--results",
           str(results), "-q"]
    sweep = subprocess.Popen(cmd, cwd=client, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    runs = results / "killed" / "runs"
    for _ in range(6000):  # until 2 runs are published (bounded by count, not time)
        done = [p for p in runs.glob("*/run.json")] if runs.is_dir() else []
        if len(done) >= 2 or sweep.poll() is not None:
            break
        time.sleep(0.02)
    assert sweep.poll() is None, "the sweep ended before a worker could be killed"
    published_before_kill = len(list(runs.glob("*/run.json")))
    cluster.kill_worker(1)
    out, err = sweep.communicate()
    assert sweep.returncode == 0, out + err
    assert published_before_kill < 12
    assert "12 ran" in out and "0 failed, 0 errors" in out, out
    table = read_table(results / "killed")
    assert (table["status"] == "ok").all() and len(table) == 12
    for h in table["spec_hash"]:
        assert missing_outputs(runs / h, h) == []

    # a restarted sweep resumes: nothing to do, then only what was lost
    again = subprocess.run(cmd, cwd=client, capture_output=True, text=True)
    assert again.returncode == 0 and "0 ran, 12 up to date" in again.stdout, again.stdout
    for h in table["spec_hash"][:2]:
        shutil.rmtree(runs / h)
    third = subprocess.run(cmd, cwd=client, capture_output=True, text=True)
    assert third.returncode == 0 and "2 ran, 10 up to date" in third.stdout, third.stdout

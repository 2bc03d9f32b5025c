"""Sweeps: expansion (grid, range, LHS), validation (exit 2 naming the field),
local pool vs Dask LocalCluster (bit-identical HDF5), failure recording, kill and resume."""

from __future__ import annotations

import math
import re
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

from dde.batch.sweep import plan_from_raw, plan_sweep, read_table, run_sweep
from dde.errors import SpecError
from dde.spec.sweep import (
    define,
    frange,
    linspace,
    parse_dist,
    set_key,
    split_overrides,
)
from tests.helpers import MANY_PROCESSES

BASE = {
    "name": "sweep-test",
    "model": {"name": "flexible_wheel_2d",
              "params": {"m": 1.0, "r0": 1.0, "k": 100.0, "g": 9.81, "mu": 10.0}},
    "formulation": {"method": "lambda_dot", "gamma": 1.0},
    "terrain": {"type": "gaussian", "center": [0.3, 0.0], "amplitude": 0.2,
                "sigma": [0.5, 1.0]},
    "controller": {"type": "pd", "laws": {"tau_theta": {
        "coordinate": "theta", "kp": 100.0, "kd": 10.0, "feedforward": 1.0,
        "desired": {"type": "ramp", "slope": 0.5}}}},
    "disturbances": [{"t": 0.2, "state": "theta_dot", "impulse": 0.1, "consistent": True}],
    "horizon": {"t_end": 0.5, "dt": 0.01},
    "solver": {"method": "cvodes_bdf", "rtol": 1e-8, "atol": 1e-10},
    "outputs": {"rerun": False},
}


def write_spec(folder: Path, sweep: dict | None = None, **changes) -> Path:
    raw = {**BASE, **changes}
    if sweep is not None:
        raw["sweep"] = sweep
    path = folder / "spec.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def dde() -> list[str]:
    exe = Path(sys.executable).with_name("dde")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "dde.cli.main"]


# --------------------------------------------------------------------------- expansion


def test_range_is_half_open_and_robust_to_float_error():
    assert frange(0.2, 1.0, 0.2) == [0.2, 0.4, 0.6, 0.8]  # (1.0-0.2)/0.2 = 4.000000000000001
    assert frange(1, 1.3, 0.1) == [1.0, 1.1, 1.2]  # numpy.arange gives 4 values here
    assert len(np.arange(1, 1.3, 0.1)) == 4
    assert frange(0, 1, 0.1)[3] == 0.3  # not 0.30000000000000004
    assert frange(0.1, 0.3, 0.1) == [0.1, 0.2]
    assert frange(1.0, 0.0, -0.25) == [1.0, 0.75, 0.5, 0.25]
    assert frange(0, 10, 3) == [0, 3, 6, 9] and all(isinstance(v, int) for v in frange(0, 10, 3))
    for bad in [(0, 1, 0), (1, 0, 0.1), (0, 0, 1), (0, float("inf"), 1)]:
        with pytest.raises(SpecError):
            frange(*bad)
    assert linspace(0, 1, 5) == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert linspace(0.1, 0.3, 3) == [0.1, 0.2, 0.3]


def test_command_line_items_split_into_overrides_axes_and_distributions():
    plain, axes, dists = split_overrides([
        "model.params.k=100,350,1000", "terrain.amplitude=range(0.2,1.0,0.2)",
        "horizon.t_end=2", "terrain.center=[10,0]", "initial.q.x=linspace(0,1,3)",
        "disturbances[0].t=uniform(0.1,0.3)", "terrain.sigma=[1,1],[2,2]",
        "description='a, b'",
    ])
    assert plain == ["horizon.t_end=2", "terrain.center=[10,0]", "description='a, b'"]
    assert axes == {"model.params.k": [100, 350, 1000], "terrain.amplitude": [0.2, 0.4, 0.6, 0.8],
                    "initial.q.x": [0.0, 0.5, 1.0], "terrain.sigma": [[1, 1], [2, 2]]}
    assert dists == {"disturbances[0].t": "uniform(0.1,0.3)"}


def test_grid_is_the_cartesian_product_first_key_slowest():
    d = define({"parameters": {"model.params.k": [100, 350, 1000],
                               "terrain.amplitude": "range(0.2, 1.0, 0.2)"}})
    pts = d.points()
    assert len(pts) == d.size() == 12
    assert pts[0] == {"model.params.k": 100, "terrain.amplitude": 0.2}
    assert pts[1] == {"model.params.k": 100, "terrain.amplitude": 0.4}
    assert pts[4] == {"model.params.k": 350, "terrain.amplitude": 0.2}
    assert {tuple(p.values()) for p in pts} == {(k, a) for k in (100, 350, 1000)
                                               for a in (0.2, 0.4, 0.6, 0.8)}
    assert define({"parameters": {"terrain.amplitude": {"range": [0, 1, 0.5]}}}).size() == 2


@pytest.mark.parametrize("n", [1, 7, 20])
def test_lhs_hits_every_stratum_of_every_parameter_exactly_once(n):
    params = {"model.params.k": [100, 1000],
              "terrain.amplitude": {"loguniform": [0.1, 1.0]},
              "disturbances[0].impulse": {"normal": [0.5, 0.1]},
              "disturbances[0].t": "uniform(0.1, 0.4)"}
    d = define({"method": "lhs", "count": n, "seed": 1, "parameters": params})
    pts = d.points()
    assert len(pts) == n
    for key in params:
        dist = d.dists[key]
        u = dist.cdf([p[key] for p in pts])
        assert np.all((u >= 0) & (u < 1))
        strata = np.floor(u * n).astype(int)
        assert sorted(strata.tolist()) == list(range(n)), key
    # the same seed gives the same design, another seed another one
    again = {"method": "lhs", "count": n, "seed": 1, "parameters": params}
    assert define(again).points() == pts
    if n > 1:
        assert define({**again, "seed": 2}).points() != pts


def test_random_draws_are_seeded_and_not_stratified():
    sec = {"method": "random", "count": 20, "seed": 3, "parameters": {"model.params.k": [0, 1]}}
    a = [p["model.params.k"] for p in define(sec).points()]
    assert a == [p["model.params.k"] for p in define(sec).points()]
    assert all(0 <= v < 1 for v in a)
    assert len(set(np.floor(np.array(a) * 20).astype(int))) < 20  # iid draws collide
    mc = define({**sec, "method": "monte_carlo"}).points()
    assert [p["model.params.k"] for p in mc] == a


def test_samples_are_crossed_with_a_grid_and_distributions_parse():
    d = define({"method": "lhs", "count": 4, "seed": 0,
                "parameters": {"disturbances[0].impulse": {"normal": [0, 1], "clip": [-1, 1]}},
                "grid": {"model.params.k": [100, 200]}})
    pts = d.points()
    assert len(pts) == 8 and [p["model.params.k"] for p in pts] == [100] * 4 + [200] * 4
    first = [p["disturbances[0].impulse"] for p in pts[:4]]
    assert first == [p["disturbances[0].impulse"] for p in pts[4:]]  # same draws per grid point
    assert all(-1 <= v <= 1 for v in first)
    choice = parse_dist({"choice": ["a", "b"]}, "x")
    assert choice.ppf(np.array([0.1, 0.6, 0.999])) == ["a", "b", "b"]
    assert parse_dist("loguniform(1, 100)", "x").ppf(np.array([0.5]))[0] == pytest.approx(10)


def test_set_key_walks_sections_and_list_elements():
    raw = {"disturbances": [{"t": 1.0}], "model": {"name": "x"}}
    set_key(raw, "disturbances[0].t", 2.0, "p")
    set_key(raw, "model.params.k", 5.0, "p")
    assert raw["disturbances"][0]["t"] == 2.0 and raw["model"]["params"] == {"k": 5.0}
    with pytest.raises(SpecError, match=r"p: disturbances has no element \[2\]"):
        set_key(raw, "disturbances[2].t", 1.0, "p")
    with pytest.raises(SpecError, match="not a sweepable spec section"):
        set_key(raw, "name", "y", "p")


def test_plan_sets_values_keeps_plain_overrides_and_drops_the_sweep_section(tmp_path):
    path = write_spec(tmp_path, {"name": "planned",
                                 "parameters": {"model.params.k": [100, 200, 200]}})
    plan = plan_sweep(path, ["horizon.t_end=0.3", "terrain.amplitude=0.1,0.3"])
    assert plan.name == "planned" and len(plan.runs) == 6
    assert all(r.raw["horizon"]["t_end"] == 0.3 for r in plan.runs)
    assert all("sweep" not in r.raw for r in plan.runs)
    assert [(r.values["model.params.k"], r.values["terrain.amplitude"]) for r in plan.runs] == [
        (100, 0.1), (100, 0.3), (200, 0.1), (200, 0.3), (200, 0.1), (200, 0.3)]
    assert len(plan.unique()) == 4  # duplicated points share one run
    assert len(plan.representatives()) == 1  # one compiled structure
    # the hash of a point is the hash of the equivalent plain run
    from dde.run.assemble import build

    one = dict(BASE, horizon={"t_end": 0.3, "dt": 0.01})
    one["model"] = {**BASE["model"], "params": {**BASE["model"]["params"], "k": 200}}
    one["terrain"] = {**BASE["terrain"], "amplitude": 0.3}
    assert build(one).spec_hash == plan.runs[3].spec_hash


def test_monte_carlo_over_disturbances_sets_each_run(tmp_path):
    raw = {**BASE, "sweep": {"method": "monte_carlo", "count": 6, "seed": 7, "parameters": {
        "disturbances[0].impulse": {"normal": [0.1, 0.02]},
        "disturbances[0].t": "uniform(0.1, 0.4)"}}}
    plan = plan_from_raw(raw)
    assert plan.name == "sweep-test-sweep" and len(plan.unique()) == 6
    for r in plan.runs:
        d = r.raw["disturbances"][0]
        assert d["impulse"] == r.values["disturbances[0].impulse"]
        assert 0.1 <= d["t"] < 0.4 and d["state"] == "theta_dot" and d["consistent"] is True
    assert BASE["disturbances"][0]["t"] == 0.2  # the base spec is not modified


def test_a_sweep_never_writes_into_an_ordinary_run_folder(tmp_path):
    plan = plan_from_raw({**BASE, "sweep": {"parameters": {"model.params.k": [100, 200]}}},
                         name="sweep-test")
    (tmp_path / "sweep-test").mkdir()
    (tmp_path / "sweep-test" / "run.json").write_text("{}")
    with pytest.raises(SpecError, match="sweep.name: .* holds an ordinary run"):
        run_sweep(plan, tmp_path)
    assert sorted(p.name for p in (tmp_path / "sweep-test").iterdir()) == ["run.json"]


# --------------------------------------------------------------------------- bad sweeps: exit 2

BAD = [
    ({"method": "sobol", "parameters": {"model.params.k": [1, 2]}}, [], "sweep.method"),
    ({"method": "lhs", "parameters": {"model.params.k": [1, 2]}}, [], "sweep.count"),
    ({"parameters": {"model.params.k": [1, 2]}, "counts": 3}, [], "sweep.counts"),
    ({"parameters": {"model.params.k": [1, 2]}, "count": 3}, [], "sweep.count"),
    ({"parameters": {"modle.params.k": [1, 2]}}, [], "sweep.parameters.modle.params.k"),
    ({"parameters": {"terrain.amplitude": "range(0, 1, 0)"}}, [],
     "sweep.parameters.terrain.amplitude"),
    ({"parameters": {"model.params.k": 5}}, [], "sweep.parameters.model.params.k"),
    ({"parameters": {"disturbances[3].t": [0.1, 0.2]}}, [], "sweep.parameters.disturbances[3].t"),
    ({"method": "lhs", "count": 4, "parameters": {"model.params.k": {"gamma": [1, 2]}}}, [],
     "sweep.parameters.model.params.k"),
    ({"parameters": {"model.params.k": [100, -5]}}, [], "model.params.k: must be > 0"),
    ({"parameters": {"horizon.t_end": [0.5, "long"]}}, [], "horizon.t_end"),
    (None, ["-s", "model.params.kk=1,2"], "model.params.kk"),
    (None, ["-s", "model.params.k=uniform(1,2)"], "-s model.params.k"),
    (None, ["-s", "horizon.t_end=0.5"], "sweep.parameters: nothing to sweep"),
    (None, ["-s", "model.params.k=1,2", "--scheduler", "tcp://x:1", "--dask-local", "2"],
     "--scheduler"),
    ({"name": "../escape", "parameters": {"model.params.k": [1, 2]}}, [], "sweep.name"),
    (None, ["-s", "model.params.k=1,2", "--jobs", "0"], "--jobs"),
]


@pytest.mark.parametrize(("sweep", "args", "field"), BAD)
def test_bad_sweeps_exit_2_naming_the_field(tmp_path, sweep, args, field):
    from typer.testing import CliRunner

    from dde.cli.main import app

    path = write_spec(tmp_path, sweep)
    res = CliRunner().invoke(app, ["sweep", str(path), "--results", str(tmp_path / "r"), "-q",
                                   *args])
    assert res.exit_code == 2, res.output
    assert field in res.output
    assert not (tmp_path / "r").exists() or not any((tmp_path / "r").rglob("run.json"))


# --------------------------------------------------------------------------- execution


def h5_datasets(path: Path) -> dict[str, tuple]:
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                a = np.asarray(obj[()])  # strings (column labels) by value
                out[name] = (obj.dtype.str, obj.shape,
                             repr(a.tolist()) if a.dtype.kind == "O" else a.tobytes())
        f.visititems(visit)
    return out


METRIC_SKIP = {"wall_s", "cached"}


@MANY_PROCESSES
def test_dask_local_cluster_gives_bit_identical_results_to_the_local_pool(tmp_path):
    raw = {**BASE, "sweep": {"name": "same", "parameters": {
        "model.params.k": [100, 350, 1000], "terrain.amplitude": [0.1, 0.3]}}}
    plan = plan_from_raw(raw)
    assert len(plan.unique()) == 6
    local = run_sweep(plan, tmp_path / "local", jobs=2)
    dask = run_sweep(plan, tmp_path / "dask", dask_local=2)
    for res in (local, dask):
        assert res.ok and res.ran == 6 and res.cached == 0
        assert 1 <= len(res.workers) <= 2 and sum(w["runs"] for w in res.workers.values()) == 6
        # every worker compiled once (warm-up) and no run recompiled
        assert not res.recompiled
        assert all(w["compiled_runs"] == 0 and w["loops"] == 1 for w in res.workers.values())
    assert dask.backend.startswith("Dask LocalCluster")
    for r in plan.runs:
        a = h5_datasets(local.folder / "runs" / r.spec_hash / "trajectory.h5")
        b = h5_datasets(dask.folder / "runs" / r.spec_hash / "trajectory.h5")
        assert a.keys() == b.keys() and len(a) >= 5
        for name in a:
            assert a[name] == b[name], (r.index, name)
    ta, tb = read_table(local.folder), read_table(dask.folder)
    cols = [c for c in ta.columns if c not in METRIC_SKIP and not c.startswith("time_")]
    pd.testing.assert_frame_equal(ta[cols], tb[cols])
    assert (ta["status"] == "ok").all() and len(ta) == 6
    assert ta["r_max"].nunique() == 6  # the swept values reached the runs


def test_a_failed_run_is_recorded_and_the_others_finish(tmp_path):
    from typer.testing import CliRunner

    from dde.cli.main import app

    path = write_spec(tmp_path, {"name": "fails", "parameters": {
        "solver.max_residual": [1e-2, 1e-15, 1e-3]}})
    res = CliRunner().invoke(app, ["sweep", str(path), "--results", str(tmp_path), "-q",
                                   "-j", "1"])
    assert res.exit_code == 3, res.output
    df = read_table(tmp_path / "fails")
    assert df["status"].tolist() == ["ok", "failed", "ok"]
    assert "residual exceeded" in df["error"][1] and df["error"][0] == ""
    assert df["complete"].tolist() == [True, False, True]
    info = (tmp_path / "fails" / df["folder"][1] / "run.json").read_text()
    assert '"complete": false' in info
    # a restart skips the finished runs and retries only the failed one
    res2 = CliRunner().invoke(app, ["sweep", str(path), "--results", str(tmp_path), "-q",
                                    "-j", "1"])
    assert res2.exit_code == 3 and "1 ran, 2 up to date, 1 failed" in res2.output


def _complete_runs(runs: Path) -> dict[str, tuple[int, int]]:
    out = {}
    for meta in runs.glob("*/run.json"):
        if meta.parent.name.startswith("."):  # a run being written (or killed mid-way)
            continue
        try:
            info = yaml.safe_load(meta.read_text())
        except (OSError, yaml.YAMLError):
            continue
        if info.get("complete") is True:
            h5 = meta.parent / "trajectory.h5"
            out[meta.parent.name] = (meta.stat().st_mtime_ns, h5.stat().st_mtime_ns)
    return out


def _dead(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return True
    return bool(re.search(r"^State:\s+Z", state, re.M))


@MANY_PROCESSES
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_a_killed_sweep_resumes_without_rerunning_or_corrupting(tmp_path, sig):
    from dde.io.hdf5 import read_trajectory

    n = 10
    path = write_spec(tmp_path, {"name": "killed", "parameters": {
        "model.params.k": linspace(100, 1000, n)}},
        horizon={"t_end": 20.0, "dt": 0.005})
    cmd = [*dde(), "sweep", str(path), "--results", str(tmp_path), "-q", "-j", "2"]
    runs = tmp_path / "killed" / "runs"
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    try:
        while len(_complete_runs(runs)) < 2:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "sweep made no progress"
            time.sleep(0.02)
        proc.send_signal(sig)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    if sig == signal.SIGTERM:
        assert proc.returncode == 130, proc.communicate()
    workers = [int(p.stem.rsplit("-", 1)[1]) for p in (tmp_path / "killed" / "logs").glob("*.log")]
    assert workers
    t_end = time.monotonic() + 60  # a guard for a loaded machine: they go at once
    while not all(_dead(p) for p in workers) and time.monotonic() < t_end:
        time.sleep(0.05)
    assert all(_dead(p) for p in workers), "worker processes outlived the killed driver"
    before = _complete_runs(runs)
    assert 0 < len(before) < n, "the kill came too late to test resuming"
    # right after the kill, before anything cleans up: every run folder with a complete
    # run.json is whole, and the sweep table, if written yet, is readable
    for h in before:
        traj, attrs = read_trajectory(runs / h / "trajectory.h5")
        assert traj.complete and attrs["spec_hash"] == h
        assert len(pd.read_csv(runs / h / "summary.csv")) == 1
    if (tmp_path / "killed" / "sweep.parquet").exists():
        partial = read_table(tmp_path / "killed")
        assert len(partial) == n and set(partial["status"]) <= {"ok", "pending"}

    # the resume on one worker (one process start less; which worker runs what is not
    # what is tested here)
    out = subprocess.run([*cmd[:-1], "1"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert f"{n - len(before)} ran, {len(before)} up to date, 0 failed" in out.stdout
    after = _complete_runs(runs)
    assert len(after) == n
    for h, stamps in before.items():
        assert after[h] == stamps, f"finished run {h} was rewritten"
    assert not [p for p in runs.iterdir() if p.name.startswith(".")]
    df = read_table(tmp_path / "killed")
    assert (df["status"] == "ok").all() and len(df) == n
    assert df["cached"].sum() == len(before)
    for folder in df["folder"]:
        traj, attrs = read_trajectory(tmp_path / "killed" / folder / "trajectory.h5")
        assert traj.complete and math.isclose(traj.t[-1], 20.0)
        assert attrs["spec_hash"] == Path(folder).name


def test_an_up_to_date_sweep_runs_nothing(tmp_path):
    raw = {**BASE, "sweep": {"name": "again", "parameters": {"model.params.k": [100, 200]}}}
    plan = plan_from_raw(raw)
    first = run_sweep(plan, tmp_path, jobs=1)
    stamps = _complete_runs(first.folder / "runs")
    again = run_sweep(plan, tmp_path, jobs=1)
    assert (again.ran, again.cached, again.backend) == (0, 2, "none (all runs up to date)")
    assert _complete_runs(first.folder / "runs") == stamps
    assert again.table.drop(columns=["cached"]).equals(first.table.drop(columns=["cached"]))


class _KillsItsWorker:
    """Unpickling this (in the worker, as the run's arguments arrive) ends the process
    at once, as a segfault in compiled code or the out-of-memory killer would."""

    def __reduce__(self):
        import os

        return (os._exit, (7,))


@MANY_PROCESSES
def test_a_run_that_kills_its_worker_is_pinned_and_the_others_finish(tmp_path, monkeypatch):
    from dde.batch import executors as sweep_exec

    monkeypatch.setattr(sweep_exec, "MAX_ATTEMPTS", 2)  # driver side: fewer pool restarts
    raw = {**BASE, "sweep": {"name": "crash", "parameters": {
        "model.params.k": [100, 150, 200, 250, 300, 350]}}}
    plan = plan_from_raw(raw)
    bad = plan.runs[1]  # not the warm-up representative (run 0); crashes at once
    bad.raw = {**bad.raw, "description": _KillsItsWorker()}
    res = run_sweep(plan, tmp_path, jobs=2)
    df = res.table
    assert df["status"].tolist() == ["ok", "error", "ok", "ok", "ok", "ok"], df["error"].tolist()
    assert "worker process died while running this point, 2 times" in df["error"][1]
    assert (res.ran, res.errors, res.failed) == (6, 1, 0)
    for r in plan.runs:  # the runs in flight with the crashing one were rerun, not charged
        assert (r is bad) != (tmp_path / "crash" / "runs" / r.spec_hash / "run.json").is_file()
    assert not res.recompiled  # the fresh pools warmed up before their runs


def test_a_run_that_raises_is_reported_not_raised(tmp_path):
    from dde.batch.executors import execute_run
    from dde.run.assemble import build

    out = execute_run({"name": "x"}, str(tmp_path / "a"), "0" * 16, {}, False)
    assert out["status"] == "error" and "SpecError" in out["error"]
    assert "model: Field required" in out["error"]  # with every other error of the spec
    assert out["row"] is None and out["folder"] == ""
    h = build(BASE).spec_hash
    out = execute_run(BASE, str(tmp_path / "b"), "f" * 16, {}, False)  # other code version
    assert out["status"] == "error" and f"key {h} on the worker differs" in out["error"]
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_warm_up_leaves_nothing_to_compile_for_a_run(tmp_path):
    """What ``compiled_runs`` counts: a run after warm-up grows no cache that means
    compiling (closed loops, systems, loaded gcc libraries); without warm-up it does."""
    code = f"""
import copy, json, sys
sys.path.insert(0, {str(Path(__file__).parents[2])!r})
from tests.batch.test_sweep import BASE
from dde.run.assemble import build
from dde.batch.executors import cache_sizes, execute_run, warm_up
raw = copy.deepcopy(BASE); raw["model"]["params"]["k"] = 321.0
h = build(raw).spec_hash  # the driver's planning: builds, but integrates nothing
cold = execute_run(raw, {str(tmp_path / "cold")!r}, h, {{}}, False)
warm_up([(BASE, {{}})])
raw["model"]["params"]["k"] = 123.0
h = build(raw).spec_hash
warm = execute_run(raw, {str(tmp_path / "warm")!r}, h, {{}}, False)
print(json.dumps([cold["compiled"], warm["compiled"], warm["libraries"]]))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    cold, warm, libraries = yaml.safe_load(out.stdout.strip().splitlines()[-1])
    assert warm is False
    # without warm-up the first run loaded the compiled functions itself (gcc libraries;
    # none where there is no compiler or DDE_NO_COMPILE is set)
    assert cold is (libraries > 0)


def test_git_is_asked_once_per_process(monkeypatch):
    from dde.io import provenance
    from dde.run import single as runner

    calls = []
    real = subprocess.run

    def counting(*args, **kwargs):
        calls.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(provenance.subprocess, "run", counting)
    provenance.git_state.cache_clear()
    first = runner.git_commit()
    asked = len(calls)
    assert [runner.git_commit() for _ in range(5)] == [first] * 5
    assert 1 <= asked <= 3 and len(calls) == asked  # once: top level, commit, dirty flag
    assert first == "not a git checkout" or re.fullmatch(r"[0-9a-f]{4,40}", first)


# --------------------------------------------------------------------------- the figure


def test_sweep_figure_draws_from_the_table_only(tmp_path):
    from dde.figures import REGISTRY

    rows = []
    for k in (100.0, 350.0, 1000.0):
        for a in (0.2, 0.6, 1.0):
            r_static = 1 - 9.81 / k
            rows.append({"run": len(rows), "status": "ok", "model.params.k": k,
                         "terrain.amplitude": a, "r_static": r_static,
                         "r_max": r_static + 0.3 * a / k, "r_min": r_static - a / k})
    rows.append({"run": len(rows), "status": "failed", "model.params.k": 50.0,
                 "terrain.amplitude": 0.2, "r_static": 0.8, "r_max": np.nan, "r_min": np.nan})
    folder = tmp_path / "disk3d-stiffness-amplitude"
    folder.mkdir()
    pd.DataFrame(rows).to_parquet(folder / "sweep.parquet")
    entry = REGISTRY["fig-sweep-disk3d"]
    oc = entry.draw(tmp_path, tmp_path / "figures")
    png = tmp_path / "figures" / "fig-sweep-disk3d.png"
    assert oc.files == [png] and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = " ".join(c.reproduced for c in oc.comparisons)
    assert "9 ok of 10" in text and "yes" in text
    with pytest.raises(FileNotFoundError):
        entry.draw(tmp_path / "empty", tmp_path / "figures")


def test_shipped_sweep_specs_are_valid():
    shipped = sorted((Path(__file__).parents[2] / "experiments" / "sweeps").glob("*.yaml"))
    assert shipped
    for path in shipped:
        # resolve every point; no design (the Monte-Carlo sweeps' LQR design along a 115 s
        # random Dubins path takes ~30 s; sweeps design their representatives when they run)
        plan = plan_sweep(path, design=False)
        assert len(plan.runs) >= 4 and plan.name != plan.spec_name, path
        assert len(plan.representatives()) == 1


def test_local_pool_workers_use_one_blas_thread(monkeypatch):
    """As Dask's nanny does: one BLAS thread per worker (the workers are the parallelism)."""
    import os

    from dde.batch.executors import BLAS_THREAD_VARIABLES, PoolBackend

    for var in BLAS_THREAD_VARIABLES:
        monkeypatch.delenv(var, raising=False)
    backend = PoolBackend(1, [], None)
    try:
        seen = backend._pool.submit(os.getenv, "OPENBLAS_NUM_THREADS").result(timeout=120)
    finally:
        backend.close()
    assert seen == "1"


@MANY_PROCESSES
def test_two_crashing_runs_before_any_finish_do_not_condemn_the_others(tmp_path, monkeypatch):
    """Runs 0 and 1 kill their workers before any run has finished: only they are
    errors (pools broken while pinning a crash on its run do not mean that no worker
    can run; a no-op probe decides that)."""
    from dde.batch import executors as sweep_exec

    # 2 attempts, as test_a_run_that_kills_its_worker_*: each attempt is a fresh pool
    monkeypatch.setattr(sweep_exec, "MAX_ATTEMPTS", 2)
    raw = {**BASE, "sweep": {"name": "crash2", "parameters": {
        "model.params.k": [100, 150, 200, 250, 300, 350]}}}
    plan = plan_from_raw(raw)
    clean = plan.runs[2].raw
    # the workers warm up and start fine
    plan.representatives = lambda recording=False: [(clean, {})]
    for r in plan.runs[0:2]:
        r.raw = {**r.raw, "description": _KillsItsWorker()}
    res = run_sweep(plan, tmp_path, jobs=2)
    assert res.table["status"].tolist() == ["error", "error"] + ["ok"] * 4, \
        res.table["error"].tolist()


def test_a_missing_dask_extra_is_exit_2_with_the_install_command(tmp_path, monkeypatch):
    """``pip install .`` without the ``dask`` extra: ``--dask-local`` is exit 2 naming the
    option and the install command, never "internal error", and no run is written."""
    from typer.testing import CliRunner

    from dde.cli.main import app

    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    path = write_spec(tmp_path)
    res = CliRunner().invoke(app, ["sweep", str(path), "--results", str(tmp_path / "r"), "-q",
                                   "-s", "model.params.k=1,2", "--dask-local", "2"])
    assert res.exit_code == 2, res.output
    assert "--dask-local" in res.output and "pip install 'dde[dask]'" in res.output
    assert "internal error" not in res.output and "Traceback" not in res.output
    assert not (tmp_path / "r").exists()  # checked before anything is created on disk


@MANY_PROCESSES
def test_monte_carlo_over_random_fields_is_one_structure_and_identical_on_dask(tmp_path):
    """Random rough fields (terrain.seed on a grid) crossed with seeded draws: one compiled
    structure for every seed (the bumps are parameter values), no worker recompiles, the
    fields reach the runs, and the local pool and Dask give bit-identical trajectories."""
    field = {"type": "random_bumps", "seed": 0, "count": 4, "x": [0.0, 1.5], "y": [-0.5, 0.5],
             "amplitude": [0.05, 0.2], "sigma": [0.3, 0.6]}
    raw = {**BASE, "terrain": field, "horizon": {"t_end": 0.4, "dt": 0.01},
           "sweep": {"name": "fields", "method": "monte_carlo", "count": 1, "seed": 5,
                     "parameters": {"model.params.k": [100.0, 200.0]},
                     "grid": {"terrain.seed": [1, 2, 3]}}}
    plan = plan_from_raw(raw)
    assert len(plan.unique()) == 3 and len(plan.representatives()) == 1
    assert len({r.values["model.params.k"] for r in plan.runs}) == 1  # same draw per field
    local = run_sweep(plan, tmp_path / "local", jobs=2)
    dask = run_sweep(plan, tmp_path / "dask", dask_local=1)
    for res in (local, dask):
        assert res.ok and res.ran == 3 and not res.recompiled
    for r in plan.runs:
        a = h5_datasets(local.folder / "runs" / r.spec_hash / "trajectory.h5")
        b = h5_datasets(dask.folder / "runs" / r.spec_hash / "trajectory.h5")
        assert a.keys() == b.keys() and all(a[n] == b[n] for n in a), r.index
    ta = read_table(local.folder)
    r_max = ta["r_max"].tolist()
    assert len(set(r_max)) == 3  # three different grounds under the same wheel


def test_a_missed_expectation_fails_its_point_and_keeps_its_row(tmp_path):
    """Issue 30: outputs.expect turns a point that misses it into status failed (the
    sweep exits 3), with its result published and its summary row in the table."""
    from typer.testing import CliRunner

    from dde.cli.main import app

    path = write_spec(tmp_path, {"name": "expects", "parameters": {
        "model.params.k": [100.0, 400.0]}},
        outputs={"rerun": False, "expect": {"r_min": {"min": 0.93}}})
    res = CliRunner().invoke(app, ["sweep", str(path), "--results", str(tmp_path), "-q",
                                   "-j", "1"])
    assert res.exit_code == 3, res.output
    df = read_table(tmp_path / "expects")
    assert df["status"].tolist() == ["failed", "ok"]
    assert "expectations missed: r_min" in df["error"][0]
    assert df["complete"].tolist() == [True, True] and df["r_min"][0] < 0.93

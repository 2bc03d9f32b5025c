"""The trajectory streamed into its HDF5 file while it is integrated (issue 34,
pipeline/io/stream.py): the same file as an in-memory run, to the last bit; the same
summary and recording; nothing left behind."""

from __future__ import annotations

import json
import os

import h5py
import numpy as np
import pytest

import dde.io.hdf5 as hdf5
import dde.simulate.run as run_mod
from dde.errors import SimulationFailure
from dde.io.hdf5 import read_trajectory, write_trajectory
from dde.io.recording import write_recording
from dde.io.stream import (
    StoredTrajectory,
    TrajectoryStream,
    publish_stream,
)
from dde.io.summary import summary_row
from dde.run.assemble import build
from dde.simulate import simulate
from tests.reliability.test_determinism import describe

ATTRS = {"spec": "name: x", "spec_hash": "abc", "created": "2026-01-01T00:00:00+00:00",
         "nsteps": 3, "parameters": {"m": 1.0}, "overrides": []}

CASES = {
    # holonomic residuals, multipliers, a consistent disturbance on a cut, RK45
    "pendulum-disturbed": {
        "name": "st-pendulum", "model": {"name": "pendulum", "params": {"c": 0.1}},
        "formulation": {"method": "baumgarte"}, "initial": {"q": {"x": 0.6, "y": -0.8}},
        "disturbances": [{"t": 0.35, "state": "x_dot", "impulse": 0.5, "consistent": True}],
        "horizon": {"t_end": 1.0, "dt": 0.01},
        "solver": {"method": "rk45", "rtol": 1.0e-8, "atol": 1.0e-10}},
    # nonholonomic residuals, a terrain, a PD law with a reference (the tracking plot)
    "wheel-bump": {
        "name": "st-wheel", "model": {"name": "flexible_wheel_2d"},
        "terrain": {"type": "gaussian", "center": [1.0, 0.0], "amplitude": 0.2,
                    "sigma": [0.5, 0.5]},
        "controller": {"type": "pd", "laws": {"tau_theta": {
            "coordinate": "theta", "kp": 100.0, "kd": 10.0,
            "desired": {"type": "ramp", "slope": 0.5}}}},
        "horizon": {"t_end": 2.0, "dt": 0.005}},
    # the implicit DAE under IDAS
    "disk-idas": {
        "name": "st-disk", "model": {"name": "rolling_disk"}, "formulation": {"method": "gear"},
        "initial": {"qdot": {"x": 2.0, "theta": 0.4, "phi": 2.0}},
        "horizon": {"t_end": 1.0, "dt": 0.01}, "solver": {"method": "idas"}},
}


@pytest.fixture
def small_chunks(monkeypatch):
    """Many integration chunks (and many HDF5 chunks, some filled across two appends):
    the streamed file must not depend on where the appends fall."""
    monkeypatch.setattr(run_mod, "CHUNK_SAMPLES", 37)
    monkeypatch.setattr(hdf5, "_CHUNK_BYTES", 1000)


def _both(raw: dict, tmp_path):
    """(in-memory trajectory, its file; streamed trajectory, its file)"""
    exp = build(raw).experiment
    mem = simulate(exp)
    a = write_trajectory(tmp_path / "memory.h5", mem, ATTRS)
    stored = simulate(exp, sink=TrajectoryStream(tmp_path / "stream.h5"))
    assert isinstance(stored, StoredTrajectory)
    b = publish_stream(tmp_path / "stream.h5", stored, ATTRS)
    assert stored.path == b and not (tmp_path / "stream.h5.partial").exists()
    return mem, a, stored, b


def _same_file(a, b) -> None:
    da, db = describe(a), describe(b)
    assert da.keys() == db.keys()
    for key in da:
        assert da[key] == db[key], key
    with h5py.File(a) as fa, h5py.File(b) as fb:  # and the storage itself
        for name in ("time", "state", "input"):
            assert fa[name].maxshape == fb[name].maxshape
            assert fa[name].chunks == fb[name].chunks


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_streamed_file_is_the_in_memory_file_to_the_last_bit(case, tmp_path, small_chunks):
    mem, a, stored, b = _both(CASES[case], tmp_path)
    assert mem.complete and stored.complete
    _same_file(a, b)
    back, _ = read_trajectory(b)
    np.testing.assert_array_equal(back.state, mem.state)


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_stored_trajectory_reads_back_what_was_integrated(case, tmp_path, small_chunks):
    mem, _, stored, _ = _both(CASES[case], tmp_path)
    assert len(stored) == len(mem.t)
    np.testing.assert_array_equal(stored.t, mem.t)
    for name in mem.state_names:
        np.testing.assert_array_equal(stored.column(name), mem.column(name))
    for field in ("state", "inputs", "multipliers", "residuals_holonomic",
                  "residuals_nonholonomic", "energy", "work_input", "work_dissipated"):
        want = getattr(mem, field)
        got = getattr(stored, field)
        assert (got is None) == (want is None), field
        if want is not None:
            np.testing.assert_array_equal(got, want)
            np.testing.assert_array_equal(stored.block(3, 17).__getattribute__(field),
                                          want[3:17])
    assert dict(stored.reference).keys() == mem.reference.keys()
    for k, v in mem.reference.items():
        np.testing.assert_array_equal(stored.reference[k], v)
    assert stored.final_state() == mem.final_state()
    assert stored.stats.keys() == mem.stats.keys()
    assert stored.metadata == mem.metadata


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_summary_of_a_streamed_run_is_the_in_memory_summary(case, tmp_path,
                                                                small_chunks):
    mem, _, stored, _ = _both(CASES[case], tmp_path)
    a, b = summary_row("x", mem, "h"), summary_row("x", stored, "h")
    for row in (a, b):
        row.pop("wall_s")
    assert a.keys() == b.keys()
    for k in a:  # equal to the bit (NaN as NaN)
        same = a[k] == b[k] or (isinstance(a[k], float) and np.isnan(a[k]) and np.isnan(b[k]))
        assert same, (k, a[k], b[k])


def _recording_content(path) -> list:
    from rerun.chunk import RrdReader

    out = []
    for chunk in RrdReader(os.fspath(path)).stream():
        if chunk.entity_path.startswith("/__"):
            continue
        batch = chunk.to_record_batch()
        cols = {n: batch.column(n).to_pylist() for n in batch.schema.names
                if "RowId" not in n}
        out.append((chunk.entity_path, chunk.is_static, sorted(cols), repr(cols)))
    return sorted(out)


@pytest.mark.parametrize("case", ["wheel-bump", "pendulum-disturbed"])
def test_the_recording_of_a_streamed_run_is_the_in_memory_recording(case, tmp_path,
                                                                    small_chunks):
    mem, _, stored, _ = _both(CASES[case], tmp_path)
    exp = build(CASES[case]).experiment
    for traj, name in ((mem, "a.rrd"), (stored, "b.rrd")):
        scene = exp.model.scene(traj, exp.params, exp.terrain)
        # 21 rows: every bucket of the envelope is a block read from the file
        write_recording(tmp_path / name, traj, scene, max_samples=21, max_frames=7)
    assert _recording_content(tmp_path / "a.rrd") == _recording_content(tmp_path / "b.rrd")


def test_a_failed_streamed_run_keeps_the_same_samples(tmp_path, small_chunks):
    """A residual past the limit ends the run: the streamed file holds the samples the
    in-memory run keeps (its datasets' planned maxshape aside)."""
    raw = {**CASES["pendulum-disturbed"], "solver": {"method": "rk45", "rtol": 1e-3,
                                                     "max_residual": 1e-9}}
    mem, a, stored, b = _both(raw, tmp_path)
    assert not mem.complete and not stored.complete
    assert stored.failure == mem.failure
    back_a, _ = read_trajectory(a)
    back_b, _ = read_trajectory(b)
    for field in ("t", "state", "inputs", "residuals_holonomic", "energy"):
        np.testing.assert_array_equal(getattr(back_b, field), getattr(back_a, field))
    with h5py.File(b) as f:
        assert f.attrs["complete"] == np.False_ and json.loads(f.attrs["failure"])


def test_an_interrupted_simulation_leaves_no_file(tmp_path):
    exp = build(CASES["wheel-bump"]).experiment
    sink = TrajectoryStream(tmp_path / "x.h5")
    calls = []

    def progress(t):
        calls.append(t)
        if len(calls) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        simulate(exp, progress, sink=sink)
    assert list(tmp_path.iterdir()) == []


def test_a_run_streams_and_publishes_atomically(tmp_path):
    """Through the runner (dde run): the published trajectory.h5 is the streamed file,
    RunResult.trajectory reads it, and no temporary folder or .partial file is left,
    for a complete run and for a failed one (its partial trajectory in -failed/)."""
    from dde.run.job import JobOptions, prepare, run_one

    res = run_one(prepare(CASES["wheel-bump"], JobOptions(False)), out=tmp_path / "ok")
    assert isinstance(res.trajectory, StoredTrajectory)
    assert res.trajectory.path == tmp_path / "ok" / "trajectory.h5"
    back, attrs = read_trajectory(tmp_path / "ok" / "trajectory.h5")
    np.testing.assert_array_equal(res.trajectory.state, back.state)
    assert attrs["spec_hash"] == res.spec_hash and back.complete
    bad = {**CASES["pendulum-disturbed"],
           "solver": {"method": "rk45", "rtol": 1e-3, "max_residual": 1e-9}}
    with pytest.raises(SimulationFailure) as err:
        run_one(prepare(bad, JobOptions(False)), out=tmp_path / "bad")
    assert err.value.partial == tmp_path / "bad-failed"
    back, _ = read_trajectory(tmp_path / "bad-failed" / "trajectory.h5")
    assert not back.complete and len(back.t) > 1
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == ["bad-failed", "ok"], left
    assert not list(tmp_path.rglob("*.partial"))

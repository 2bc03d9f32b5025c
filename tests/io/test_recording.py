"""The rerun recording: it loads back with rerun's own reader and the pinned
CLI, has the documented entity tree, one sim_time timeline and a blueprint."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from dde.io.recording import (
    TIMELINE,
    _Frames,
    _frames,
    _ring_geometry,
    envelope,
    read_recording_entities,
    read_recording_timelines,
    write_recording,
)
from dde.models.scene import Body, Points, Ring, Scene, Segments

STATE_AND_INPUT_PLOTS = {  # one entity per group: positions [m], angles [rad], ...
    "plots/positions",
    "plots/angles",
    "plots/velocities",
    "plots/inputs",
}
PLOT_ENTITIES = STATE_AND_INPUT_PLOTS | {
    "plots/multipliers",
    "plots/residuals",
    "plots/energy",
    "plots/references",
}
WORLD_ENTITIES = {
    "world",
    "world/ground",
    "world/robot/body",
    "world/robot/body/caster",
    "world/robot/wheel_left",
    "world/robot/wheel_right",
    "world/robot/axle",
    "world/robot/contacts",
    "world/path/actual",
    "world/path/reference",
}


def _rot_z(psi: np.ndarray) -> np.ndarray:
    c, s = np.cos(psi), np.sin(psi)
    r = np.zeros((len(psi), 3, 3))
    r[:, 0, 0], r[:, 0, 1], r[:, 1, 0], r[:, 1, 1], r[:, 2, 2] = c, -s, s, c, 1.0
    return r


def make_scene(t: np.ndarray) -> Scene:
    """A two-wheeled robot driving a circle over a bumpy patch."""
    n = len(t)
    psi = 0.5 * t
    heading = np.c_[np.cos(psi), np.sin(psi), np.zeros(n)]
    left = np.c_[-np.sin(psi), np.cos(psi), np.zeros(n)]
    radius = 0.3 + 0.05 * np.sin(t)  # variable diameter
    centre = np.c_[2 * np.sin(psi), 2 - 2 * np.cos(psi), radius]
    half_track = 0.25
    xs, ys = np.meshgrid(np.linspace(-3, 3, 13), np.linspace(-1, 5, 13))
    vertices = np.c_[xs.ravel(), ys.ravel(), 0.05 * np.sin(xs.ravel()) * np.cos(ys.ravel())]
    triangles = []
    for i in range(12):
        for j in range(12):
            a = i * 13 + j
            triangles += [[a, a + 1, a + 13], [a + 1, a + 14, a + 13]]
    wheel_l, wheel_r = centre + half_track * left, centre - half_track * left
    return Scene(
        t=t,
        bodies=[Body("robot/body", centre, _rot_z(psi))],
        rings=[
            Ring("robot/wheel_left", wheel_l, left, radius, spoke_angle=2.0 * t),
            Ring("robot/wheel_right", wheel_r, left, radius, spoke_angle=None),
            Ring("robot/body/caster", centre - 0.3 * heading, left, 0.05 * np.ones(n), 3 * t),
        ],
        segments=[Segments("robot/axle", np.stack([wheel_l, wheel_r], axis=1)[:, None])],
        points=[
            Points(
                "robot/contacts",
                np.stack([wheel_l, wheel_r], axis=1) - radius[:, None, None] * [0, 0, 1],
                radii=0.02,
            )
        ],
        actual_path=centre * [1, 1, 0],
        reference_path=np.c_[
            2 * np.sin(np.linspace(0, 6.3, 80)),
            2 - 2 * np.cos(np.linspace(0, 6.3, 80)),
            np.zeros(80),
        ],
        terrain_mesh=(vertices, np.array(triangles)),
    )


@pytest.fixture
def recording(tmp_path, make_trajectory):
    traj = make_trajectory(n=301)
    path = write_recording(
        tmp_path / "demo" / "recording.rrd", traj, make_scene(traj.t), max_frames=120
    )
    return path, traj


def _rows(path, entity: str) -> int:
    return sum(
        c.num_rows
        for c in RrdReader(path).stream()
        if c.entity_path == "/" + entity and not c.is_static
    )


def _scalars(path, entity: str, column: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Times and one series (``column``: its position in the group) of a plots entity."""
    times, values = [], []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path == "/" + entity and not chunk.is_static:
            batch = chunk.to_record_batch()
            times.append(batch.column(TIMELINE).cast("int64").to_numpy())
            values.append(np.array([row[column] for row in
                                    batch.column("Scalars:scalars").to_pylist()]))
    t, v = np.concatenate(times), np.concatenate(values)
    order = np.argsort(t, kind="stable")
    return t[order] * 1e-9, v[order]


def _series_names(path, entity: str) -> list[str]:
    for chunk in RrdReader(path).stream():
        if chunk.entity_path == "/" + entity and chunk.is_static:
            batch = chunk.to_record_batch()
            if "SeriesLines:names" in batch.schema.names:
                return [str(n) for n in batch.column("SeriesLines:names").to_pylist()[0]]
    return []


def test_recording_has_the_entity_tree(recording):
    path, _ = recording
    assert path.name == "recording.rrd" and path.exists()
    assert not list(path.parent.glob("*.partial"))
    assert read_recording_entities(path) == PLOT_ENTITIES | WORLD_ENTITIES


def test_recording_has_only_the_sim_time_timeline(recording):
    path, _ = recording
    assert read_recording_timelines(path) == {"sim_time"}


def test_recording_carries_a_blueprint_and_one_recording(recording):
    path, _ = recording
    reader = RrdReader(path)
    assert len(reader.recordings()) == 1
    assert reader.recordings()[0].application_id == "dde"
    assert len(reader.blueprints()) == 1


def test_scalars_are_decimated_on_a_duration_timeline(recording):
    path, traj = recording
    t, theta = _scalars(path, "plots/angles")
    t_env, v_env = envelope(traj.t, traj.state[:, [1]], 200)  # the default max_samples
    assert len(t) == len(t_env) <= 200
    np.testing.assert_allclose(t, t_env, atol=1e-9)  # nanosecond ticks
    np.testing.assert_array_equal(theta, v_env[:, 0])
    assert theta[0] == traj.state[0, 1] and theta[-1] == traj.state[-1, 1]
    assert theta.max() == traj.state[:, 1].max() and theta.min() == traj.state[:, 1].min()
    chunk = next(
        c
        for c in RrdReader(path).stream()
        if c.entity_path == "/plots/angles" and not c.is_static
    )
    assert str(chunk.to_record_batch().schema.field(TIMELINE).type) == "duration[ns]"


def test_series_are_grouped_by_unit_and_named_with_it(recording):
    path, _ = recording
    assert _series_names(path, "plots/positions") == ["x [m]"]
    assert _series_names(path, "plots/velocities") == ["x_dot [m/s]", "theta_dot [rad/s]"]
    assert _series_names(path, "plots/residuals") == [
        "log10 |contact_z|", "log10 |roll_x|", "log10 |roll_y|"]
    assert _series_names(path, "plots/energy")[0] == "energy E [J]"


def test_geometry_is_subsampled_and_static_parts_are_static(recording):
    path, _ = recording
    for entity in (
        "world/robot/body",
        "world/robot/wheel_left",
        "world/robot/axle",
        "world/robot/contacts",
    ):
        assert _rows(path, entity) == 120, entity
    assert _rows(path, "world/path/actual") == 20  # the growing path, on key frames only
    assert _rows(path, "plots/positions") == 200
    static_only = {c.entity_path for c in RrdReader(path).stream() if c.is_static} - {
        c.entity_path for c in RrdReader(path).stream() if not c.is_static
    }
    assert {"/world/ground", "/world/path/reference", "/world"} <= static_only


def test_terrain_is_one_static_mesh(recording):
    path, _ = recording
    chunks = [c for c in RrdReader(path).stream() if c.entity_path == "/world/ground"]
    assert len(chunks) == 1 and chunks[0].is_static and chunks[0].num_rows == 1
    names = chunks[0].to_record_batch().schema.names
    assert "Mesh3D:vertex_positions" in names and "Mesh3D:triangle_indices" in names


def test_file_passes_the_pinned_cli_verifier(recording, rerun_cli):
    path, _ = recording
    done = subprocess.run(
        [rerun_cli, "rrd", "verify", str(path)], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stdout + done.stderr


def test_scalars_can_be_capped(tmp_path, make_trajectory):
    traj = make_trajectory(n=301)
    path = write_recording(tmp_path / "r.rrd", traj, None, max_samples=50)
    t, x_dot = _scalars(path, "plots/velocities")
    assert len(t) == 50 and t[0] == traj.t[0] and abs(t[-1] - traj.t[-1]) < 1e-9
    np.testing.assert_array_equal(x_dot[[0, -1]], traj.state[[0, -1], 2])


def test_plots_only_recording_without_a_scene(tmp_path, make_trajectory):
    path = write_recording(
        tmp_path / "p.rrd", make_trajectory(full=False), None, recording_name="plots only"
    )
    assert read_recording_entities(path) == STATE_AND_INPUT_PLOTS
    assert len(RrdReader(path).blueprints()) == 1


def test_the_global_recording_is_left_alone(tmp_path, make_trajectory):
    before = rr.get_global_data_recording()
    write_recording(tmp_path / "r.rrd", make_trajectory(n=5), None)
    assert rr.get_global_data_recording() is before


def test_disabled_rerun_is_an_error_not_a_missing_file(tmp_path, make_trajectory, monkeypatch):
    monkeypatch.setenv("RERUN", "off")
    with pytest.raises(RuntimeError, match="RERUN"):
        write_recording(tmp_path / "r.rrd", make_trajectory(n=5), None)
    assert not list(tmp_path.iterdir())


def test_two_recordings_in_one_process_are_distinct(tmp_path, make_trajectory):
    a = write_recording(tmp_path / "a.rrd", make_trajectory(n=5), None)
    b = write_recording(tmp_path / "b.rrd", make_trajectory(n=5), None)
    ids = {RrdReader(p).recordings()[0].recording_id for p in (a, b)}
    assert len(ids) == 2


def test_envelope_keeps_an_oscillation_that_subsampling_aliases():
    """An oscillation over 100 s (10,001 steps) whose period equals the spacing of an
    even subsampling to 200 points (100/199 s): subsampling draws an almost flat line;
    the envelope keeps every bucket's true minimum and maximum."""
    t = np.linspace(0.0, 100.0, 10_001)
    w = 2 * np.pi * 199 / 100
    v = np.column_stack([np.sin(w * t), 0.5 * np.cos(w * t + 0.3)])
    te, ve = envelope(t, v, 200)
    assert len(te) <= 200 and te[0] == t[0] and te[-1] == t[-1]
    assert np.all(np.diff(te) >= 0) and np.array_equal(ve[[0, -1]], v[[0, -1]])
    edges = np.linspace(1, len(t) - 1, (200 - 2) // 2 + 1).round().astype(int)
    for k, (a, b) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        pair = ve[1 + 2 * k: 3 + 2 * k]
        np.testing.assert_array_equal(pair.min(axis=0), v[a:b].min(axis=0))
        np.testing.assert_array_equal(pair.max(axis=0), v[a:b].max(axis=0))
    assert ve[:, 0].max() == v[:, 0].max() and ve[:, 0].min() == v[:, 0].min()
    sub = v[_frames(len(t), 200), 0]
    assert np.abs(sub).max() < 0.1  # what the even subsampling showed: aliased flat
    te_all, ve_all = envelope(t[:150], v[:150], 200)  # fewer steps than rows: every step
    assert np.array_equal(te_all, t[:150]) and np.array_equal(ve_all, v[:150])


# --------------------------------------------------------------------------- geometry


def test_frames_subsampling_keeps_ends_and_bound():
    idx = _frames(10_001, 2000)
    assert idx[0] == 0 and idx[-1] == 10_000 and len(idx) <= 2000
    assert np.all(np.diff(idx) > 0)
    assert np.array_equal(_frames(7, 2000), np.arange(7))


def test_ring_geometry_rim_and_spoke():
    n = 4
    centre = np.array([[1.0, 2.0, 0.5]] * n)
    axis = np.array([[0.0, 2.0, 0.0]] * n)  # not unit: normalised by the writer
    radius = np.array([0.5, 0.5, 0.25, 0.25])
    angle = np.array([0.0, np.pi / 2, np.pi, 0.1])
    rim, spoke = _ring_geometry(centre, axis, radius, angle)
    d = rim - centre[:, None, :]
    np.testing.assert_allclose(np.linalg.norm(d, axis=2), np.repeat(radius[:, None], 49, axis=1))
    np.testing.assert_allclose(d[..., 1], 0.0, atol=1e-15)  # in the plane normal to y
    np.testing.assert_array_equal(rim[:, 0], rim[:, -1])  # closed
    tip = spoke[:, 1] - centre
    np.testing.assert_allclose(tip[0], [0, 0, 0.5], atol=1e-15)  # angle 0: up
    np.testing.assert_allclose(tip[1], [0.5, 0, 0], atol=1e-15)  # right-handed about +y
    np.testing.assert_allclose(tip[2], [0, 0, -0.25], atol=1e-15)
    assert tip[3, 0] > 0  # rolling towards +x increases the angle


def test_ring_with_vertical_axis_uses_x_as_reference():
    rim, spoke = _ring_geometry(np.zeros((1, 3)), np.array([[0.0, 0, 1]]), np.ones(1), np.zeros(1))
    np.testing.assert_allclose(spoke[0, 1], [1, 0, 0])
    assert np.all(np.isfinite(rim))


def test_children_of_a_body_are_drawn_in_its_frame():
    """world = R_body · local + t_body, for geometry and for nested bodies."""
    rng = np.random.default_rng(1)
    n = 6
    psi = rng.uniform(-3, 3, n)
    t_body = rng.standard_normal((n, 3))
    body = Body("robot/body", t_body, _rot_z(psi))
    arm = Body("robot/body/arm", t_body + 1.0, _rot_z(psi + 0.3))
    frames = _Frames([body, arm], np.arange(n))

    world = rng.standard_normal((n, 5, 3))
    local = frames.to_local("robot/body/marker", world)
    back = np.einsum("fij,fkj->fki", body.rotation, local) + t_body[:, None, :]
    np.testing.assert_allclose(back, world, atol=1e-12)
    assert frames.to_local("robot/other", world) is world  # not under a body

    deep = frames.to_local("robot/body/arm/tip", world)
    back = np.einsum("fij,fkj->fki", arm.rotation, deep) + arm.translation[:, None, :]
    np.testing.assert_allclose(back, world, atol=1e-12)

    t_rel, r_rel = frames.relative_pose(arm)
    np.testing.assert_allclose(
        np.einsum("fij,fjk->fik", body.rotation, r_rel), arm.rotation, atol=1e-12
    )
    np.testing.assert_allclose(
        np.einsum("fij,fj->fi", body.rotation, t_rel) + t_body, arm.translation, atol=1e-12
    )


# --------------------------------------------------------------------------- scene checks


def test_scene_rejects_mismatched_lengths():
    t = np.linspace(0, 1, 5)
    with pytest.raises(ValueError, match="wheel"):
        Scene(t=t, rings=[Ring("wheel", np.zeros((4, 3)), np.zeros((4, 3)), np.ones(4))])
    with pytest.raises(ValueError, match="axis"):
        Ring("wheel", np.zeros((5, 3)), np.zeros((4, 3)), np.ones(5))
    with pytest.raises(ValueError, match="rotation"):
        Body("b", np.zeros((5, 3)), np.zeros((5, 3)))
    with pytest.raises(ValueError, match="points"):
        Segments("s", np.zeros((5, 2, 3)))
    with pytest.raises(ValueError, match="triangles"):
        Scene(t=t, terrain_mesh=(np.zeros((3, 3)), np.array([[0, 1, 3]])))
    with pytest.raises(ValueError, match="twice"):
        Scene(t=t, bodies=[Body("b", np.zeros((5, 3))), Body("b", np.zeros((5, 3)))])


def test_scene_normalises_paths_and_scalar_radius():
    ring = Ring("/robot/wheel/", np.zeros((3, 3)), np.ones((3, 3)), 0.3)
    assert ring.path == "robot/wheel"
    np.testing.assert_array_equal(ring.radius, [0.3, 0.3, 0.3])


def test_the_plots_read_a_chunk_of_whole_buckets_at_a_time_and_match_the_whole_arrays():
    """_envelope_blocks gives envelope() of the whole arrays to the last bit whatever the
    chunk (here 1 bucket, a few, all), and reads a short trajectory in one block (it
    read one block per bucket: a hundred opens of the file for a thesis run)."""
    from dde.io.recording import _envelope_blocks

    t = np.linspace(0.0, 50.0, 5_003)
    w = 2 * np.pi * 199 / 50
    v = np.column_stack([np.sin(w * t), np.log10(1e-3 + t ** 2), 0.5 * np.cos(3 * t)])
    reads: list[tuple[int, int]] = []

    def block(a, b):
        reads.append((a, b))
        return v[a:b]

    groups = {"two": [lambda b: b[:, 0], lambda b: b[:, 1]], "one": [lambda b: b[:, 2]]}
    want = {"two": envelope(t, v[:, :2], 200), "one": envelope(t, v[:, 2:], 200)}
    for rows, most_reads in ((1, 2 + 99), (300, 2 + 5_001 // 250 + 1), (1 << 16, 3)):
        reads.clear()
        got = _envelope_blocks(t, block, groups, 200, rows=rows)
        for g, (te, ve) in want.items():
            assert np.array_equal(got[g][0], te) and np.array_equal(got[g][1], ve), (g, rows)
        assert len(reads) <= most_reads, (rows, len(reads))
        inner = sorted(r for r in reads if r[1] - r[0] > 1)  # the chunks, past the ends
        assert inner[0][0] == 1 and inner[-1][1] == len(t) - 1
        assert all(a2 == b1 for (_, b1), (a2, _) in zip(inner[:-1], inner[1:], strict=True))
    assert len(reads) == 3  # the first sample, the last, and everything between at once

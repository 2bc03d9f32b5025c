"""The recording's own Arrow writer (dde.io.recording_arrow): every component it
writes is the one rerun's archetypes write (descriptor, Arrow type, values), its
blueprint is the one rerun's blueprint API writes, and writing a recording imports
neither the rerun package nor pandas."""

from __future__ import annotations

import subprocess
import sys
import uuid

import numpy as np
import pytest
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from dde.io import recording_arrow as ra
from dde.io.recording import GROUPS, _blueprint, write_recording

RNG = np.random.default_rng(7)
POINTS = RNG.standard_normal((5, 3))
MATRIX = RNG.standard_normal((3, 3))
RGB = RNG.integers(0, 256, (5, 3)).astype(np.uint8)


def _rerun(archetype) -> dict[str, tuple[tuple[str, str], object, list]]:
    """component -> ((archetype, component type), Arrow type, values) as rerun logs them."""
    out = {}
    for batch in archetype.as_component_batches():
        d, a = batch.component_descriptor(), batch.as_arrow_array()
        out[d.component] = ((d.archetype, d.component_type), a.type, a.to_pylist())
    return out


REFERENCE = [  # (rerun's archetype, the same batches built by recording_arrow)
    (rr.Scalars([1.5, -2.0]), {"Scalars:scalars": ra.values([1.5, -2.0], np.float64)}),
    (rr.SeriesLines(names=["x [m]", "θ [rad]"]),
     {"SeriesLines:names": ra.strings(["x [m]", "θ [rad]"])}),
    (rr.Transform3D(translation=POINTS[0], mat3x3=MATRIX),
     {"Transform3D:translation": ra.fixed(POINTS[0], np.float32, 3),
      "Transform3D:mat3x3": ra.fixed(MATRIX.T, np.float32, 9)}),  # column-major
    (rr.TransformAxes3D(axis_length=0.3),
     {"TransformAxes3D:axis_length": ra.values([0.3], np.float32)}),
    (rr.LineStrips3D([POINTS[:2], POINTS[2:]], colors=RGB[:2],
                     radii=[rr.components.Radius.ui_points(1.5)] * 2),
     {"LineStrips3D:strips": ra.line_strips([POINTS[:2], POINTS[2:]]),
      "LineStrips3D:colors": ra.values(ra.color(RGB[:2]), np.uint32),
      "LineStrips3D:radii": ra.values([-1.5, -1.5], np.float32)}),
    (rr.Points3D(POINTS, labels=list("abcde"), colors=[tuple(RGB[0])], radii=[0.02],
                 show_labels=True),
     {"Points3D:positions": ra.fixed(POINTS, np.float32, 3),
      "Points3D:labels": ra.strings(list("abcde")),
      "Points3D:colors": ra.values(ra.color(RGB[0]), np.uint32),
      "Points3D:radii": ra.values([0.02], np.float32),
      "Points3D:show_labels": ra.booleans([True])}),
    (rr.Arrows3D(origins=POINTS, vectors=POINTS[::-1], colors=[tuple(RGB[1])]),
     {"Arrows3D:origins": ra.fixed(POINTS, np.float32, 3),
      "Arrows3D:vectors": ra.fixed(POINTS[::-1], np.float32, 3),
      "Arrows3D:colors": ra.values(ra.color(RGB[1]), np.uint32)}),
    (rr.Mesh3D(vertex_positions=POINTS[:4], triangle_indices=np.array([[0, 1, 2], [0, 2, 3]]),
               vertex_normals=POINTS[1:], vertex_colors=RGB[:4]),
     {"Mesh3D:vertex_positions": ra.fixed(POINTS[:4], np.float32, 3),
      "Mesh3D:triangle_indices": ra.fixed([[0, 1, 2], [0, 2, 3]], np.uint32, 3),
      "Mesh3D:vertex_normals": ra.fixed(POINTS[1:], np.float32, 3),
      "Mesh3D:vertex_colors": ra.values(ra.color(RGB[:4]), np.uint32)}),
    (rr.ViewCoordinates.RIGHT_HAND_Z_UP,
     {"ViewCoordinates:xyz": ra.fixed(ra.RIGHT_HAND_Z_UP, np.uint8, 3)}),
    (rrb.archetypes.ViewBlueprint(class_identifier="TimeSeries", display_name="angles [rad]",
                                  space_origin="plots/angles"),
     {"ViewBlueprint:class_identifier": ra.strings(["TimeSeries"]),
      "ViewBlueprint:display_name": ra.strings(["angles [rad]"]),
      "ViewBlueprint:space_origin": ra.strings(["plots/angles"])}),
    (rrb.archetypes.ViewContents(query="$origin/**"),
     {"ViewContents:query": ra.strings(["$origin/**"])}),
    (rrb.archetypes.ContainerBlueprint(
        container_kind=rrb.components.ContainerKind.Horizontal, contents=["view/a", "view/b"],
        col_shares=[3, 2], active_tab="view/a"),
     {"ContainerBlueprint:container_kind": ra.values([ra.CONTAINER_KIND["horizontal"]],
                                                     np.uint8),
      "ContainerBlueprint:contents": ra.strings(["view/a", "view/b"]),
      "ContainerBlueprint:col_shares": ra.values([3.0, 2.0], np.float32),
      "ContainerBlueprint:active_tab": ra.strings(["view/a"])}),
    (rrb.archetypes.ViewportBlueprint(root_container=uuid.UUID(int=12345).bytes),
     {"ViewportBlueprint:root_container": ra.fixed(
         np.frombuffer(uuid.UUID(int=12345).bytes, np.uint8), np.uint8, 16)}),
    (rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=POINTS[0], look_target=POINTS[1],
                       tracking_entity="world/robot/body"),  # the camera following the robot
     {"EyeControls3D:kind": ra.values([2], np.uint8),
      "EyeControls3D:position": ra.fixed(POINTS[0], np.float32, 3),
      "EyeControls3D:look_target": ra.fixed(POINTS[1], np.float32, 3),
      "EyeControls3D:tracking_entity": ra.strings(["world/robot/body"])}),
    (rrb.archetypes.TimePanelBlueprint(timeline="sim_time"),
     {"TimePanelBlueprint:timeline": ra.strings(["sim_time"])}),
    (rr.archetypes.RecordingInfo(name="fig-4.2", start_time=1_700_000_000_000_000_000),
     {"RecordingInfo:name": ra.strings(["fig-4.2"]),
      "RecordingInfo:start_time": ra.values([1_700_000_000_000_000_000], np.int64)}),
]


@pytest.mark.parametrize("archetype, ours", REFERENCE,
                         ids=[type(a).__name__ for a, _ in REFERENCE])
def test_components_are_the_ones_rerun_writes(archetype, ours):
    theirs = _rerun(archetype)
    for component, array in ours.items():
        assert component in theirs, component
        described, kind, data = theirs[component]
        assert ra.COMPONENTS[component] == described, component
        assert array.type == kind, (component, array.type, kind)
        assert array.to_pylist() == data, component


def test_every_component_written_is_checked_against_rerun():
    checked = {c for _, ours in REFERENCE for c in ours}
    assert checked == set(ra.COMPONENTS)


def test_container_kinds_are_reruns():
    for name, code in ra.CONTAINER_KIND.items():
        kind = getattr(rrb.components.ContainerKind, name.capitalize())
        assert rrb.components.ContainerKindBatch(kind).as_arrow_array().to_pylist() == [code]


def test_row_lengths_must_add_up():
    with pytest.raises(ValueError, match="add up"):
        ra.rows(ra.values([1.0, 2.0, 3.0], np.float64), [2, 2])
    with pytest.raises(ValueError, match="rows of 3"):
        ra.fixed([1.0, 2.0], np.float32, 3)


def _layout(path) -> tuple:
    """The blueprint of an .rrd as a tree: (kind, shares, active tab index, children) for
    containers, (class, name, origin, query) for views; ids replaced by structure."""
    reader = RrdReader(str(path))
    (store,) = reader.blueprints()
    rows: dict[str, dict] = {}
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        row = rows.setdefault(chunk.entity_path.lstrip("/"), {})
        for name in batch.schema.names:
            if ":" in name:
                (value,) = batch.column(name).to_pylist()
                row[name.split(":")[1]] = value
    assert "time_panel" not in rows or rows["time_panel"] == {"timeline": ["sim_time"]}

    def node(path: str):
        row = rows[path]
        if path.startswith("view/"):
            eye = rows.get(path + "/EyeControls3D")  # the 3D view's camera (issue 33)
            return (row["class_identifier"], row["display_name"], row["space_origin"],
                    rows[path + "/ViewContents"]["query"], row.get("visible"),
                    None if eye is None else tuple(sorted(
                        (k, repr(v if k == "tracking_entity" else
                                 np.round(np.asarray(v, dtype=float), 5).tolist()))
                        for k, v in eye.items())))
        children = row["contents"]
        active = row.get("active_tab")
        return (row["container_kind"], row.get("col_shares"),
                children.index(active[0]) if active else None,
                tuple(node(c) for c in children))

    root = str(uuid.UUID(bytes=bytes(rows["viewport"]["root_container"][0])))
    return node(f"container/{root}")


CAMERA = ("world/robot/body", np.array([-6.0, -5.5, 4.25]), np.array([0.0, 0.5, 0.25]))


def _rerun_blueprint(plotted: set[str], with_world: bool) -> rrb.Blueprint:
    """The layout _blueprint writes, through rerun's own blueprint API."""
    views = [rrb.TimeSeriesView(origin=f"plots/{g}", name=title)
             for g, title in GROUPS if g in plotted]
    eye = rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=CAMERA[1],
                            look_target=CAMERA[2], tracking_entity=CAMERA[0])
    parts = [rrb.Spatial3DView(origin="world", name="world", eye_controls=eye)
             ] if with_world else []
    if views:
        first, rest = views[:2], views[2:]
        parts.append(rrb.Vertical(*first, rrb.Tabs(*rest, active_tab=0)) if rest
                     else rrb.Vertical(*first))
    if not parts:
        parts.append(rrb.TimeSeriesView(origin="plots", name="plots"))
    layout = rrb.Horizontal(*parts, column_shares=[3, 2]) if len(parts) == 2 else parts[0]
    return rrb.Blueprint(layout, collapse_panels=False)


@pytest.mark.parametrize("plotted, with_world", [
    ({g for g, _ in GROUPS}, True),
    ({"positions", "angles", "velocities", "inputs", "energy"}, True),
    ({"positions", "angles", "velocities"}, False),
    ({"positions", "angles"}, False),
    ({"positions"}, True),
    (set(), True),
    (set(), False),
])
def test_blueprint_is_the_one_reruns_api_writes(tmp_path, plotted, with_world):
    ours = tmp_path / "ours.rrd"
    stream = ra.RrdStream(ours, "dde", str(uuid.uuid4()), "ours", "sim_time")
    stream.blueprint(_blueprint(plotted, with_world=with_world, camera=CAMERA))
    stream.close()
    theirs = tmp_path / "theirs.rrd"
    rec = rr.RecordingStream("dde", recording_id=uuid.uuid4())
    rec.save(theirs)
    rec.send_blueprint(_rerun_blueprint(plotted, with_world))
    rec.disconnect()
    assert _layout(ours) == _layout(theirs)


def test_writing_a_recording_imports_neither_rerun_nor_pandas(tmp_path):
    """The writer's point: `import rerun` (0.5-1 s) and pandas (pulled by
    pyarrow.array, 0.35 s) stay out of a run's process."""
    script = f"""
import sys
import numpy as np
from dde.io.recording import write_recording
from dde.models.scene import Ring, Scene
from dde.simulate.trajectory import Trajectory
t = np.linspace(0.0, 1.0, 11)
traj = Trajectory(t=t, state=np.c_[t, np.sin(t)], state_names=["x", "theta"],
                  state_units=["m", "rad"], inputs=np.c_[np.cos(t)], input_names=["tau_x"])
n = len(t)
scene = Scene(t=t, rings=[Ring("robot/wheel", np.c_[t, 0 * t, 0.3 + 0 * t],
                               np.tile([0.0, 1.0, 0.0], (n, 1)), 0.3 + 0 * t, -t / 0.3)],
              actual_path=np.c_[t, 0 * t, 0 * t])
write_recording({str(tmp_path / "r.rrd")!r}, traj, scene)
print(sorted(m for m in ("rerun", "pandas") if m in sys.modules))
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "[]"
    assert (tmp_path / "r.rrd").stat().st_size > 0


def test_properties_are_one_row_with_the_name(tmp_path, make_trajectory):
    path = write_recording(tmp_path / "fig-x" / "recording.rrd", make_trajectory(n=5), None)
    rows = [c for c in RrdReader(str(path)).stream() if c.entity_path == "/__properties"]
    assert len(rows) == 1 and rows[0].is_static
    batch = rows[0].to_record_batch()
    assert batch.column("RecordingInfo:name").to_pylist() == [["fig-x"]]
    assert batch.column("RecordingInfo:start_time").to_pylist()[0][0] > 1.6e18  # after 2020

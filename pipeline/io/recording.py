"""The rerun recording (``.rrd``) of one trajectory.

Entity tree (``<name>`` escaped with :func:`rerun.escape_entity_path_part`)::

    world                       ViewCoordinates RIGHT_HAND_Z_UP (static)
    world/terrain               Mesh3D (static, one mesh)
    world/<body.path>           Transform3D per frame (relative to the enclosing body),
                                TransformAxes3D (static)
    world/<ring.path>           LineStrips3D per frame: the rim at its current radius
                                and, when ``spoke_angle`` is given, a spoke
    world/<segments.path>       LineStrips3D per frame, one strip per segment
    world/<points.path>         Points3D per frame
    world/path/actual           LineStrips3D per frame: the path travelled so far
    world/path/reference        LineStrips3D (static)
    plots/state/<name>          Scalars, every output step
    plots/input/<name>          Scalars
    plots/multipliers/<name>    Scalars
    plots/residuals/<name>      Scalars (holonomic, then nonholonomic constraints)
    plots/energy                Scalars (plots/energy/<j> if energy has j columns)
    plots/reference/<name>      Scalars (reference series on the trajectory grid;
                                plots/reference/<name>/<j> for column j of a 2-D one)

One timeline, ``sim_time`` (a duration in seconds). Scalars are sent in bulk
with :meth:`rerun.RecordingStream.send_columns` at full resolution; the scene
geometry is sent the same way on at most ``max_frames`` frames. A blueprint
(3D view of ``world`` beside the time-series panels) is sent with the data.
No viewer is ever spawned; open the file with ``rerun <file>.rrd``.
"""

from __future__ import annotations

import os
import uuid
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pipeline.models.scene import Body, Scene
from pipeline.simulate.trajectory import Trajectory

__all__ = ["read_recording_entities", "read_recording_timelines", "write_recording"]

TIMELINE = "sim_time"

_RIM_SEGMENTS = 48
_LINE_WIDTH = rr.components.Radius.ui_points(1.5)  # negative radius: UI points, scale-free
_COLORS = {
    "terrain_low": (84, 110, 70),
    "terrain_high": (196, 178, 140),
    "body": (230, 230, 230),
    "ring": (40, 120, 220),
    "spoke": (240, 170, 30),
    "segments": (200, 200, 200),
    "points": (220, 60, 60),
    "actual": (230, 80, 50),
    "reference": (90, 200, 120),
}


# --------------------------------------------------------------------------- write


def write_recording(
    path: str | os.PathLike[str],
    traj: Trajectory,
    scene: Scene | None,
    app_id: str = "dde",
    recording_name: str | None = None,
    *,
    max_frames: int = 2000,
    trail_points: int = 300,
    max_samples: int | None = None,
) -> Path:
    """Write a rerun recording of ``traj`` (and of ``scene`` if given) to ``path``.

    Parameters
    ----------
    path:
        Destination ``.rrd`` file; parent folders are created. Written to a
        temporary sibling and renamed into place when complete.
    traj:
        The trajectory; every state, input, multiplier, residual, the energy and
        the reference series go under ``plots/``.
    scene:
        What to draw in 3D, or None for plots only.
    app_id:
        The rerun application id (recordings of one app share blueprints in the viewer).
    recording_name:
        Shown in the viewer; default: the results folder name for
        ``results/<name>/recording.rrd``, else the file stem.
    max_frames:
        At most this many frames of scene geometry (evenly subsampled, first and
        last kept). Scalars are not affected (see ``max_samples``).
    trail_points:
        At most this many points (plus the current one) in each frame of the
        ``world/path/actual`` trail.
    max_samples:
        If given, the scalar series are evenly subsampled to at most this many
        steps (first and last kept). Default: every step. A scalar sample costs
        about 20-40 bytes in the file.

    Returns
    -------
    The path written.
    """
    if max_frames < 2:
        raise ValueError(f"max_frames must be at least 2, got {max_frames}")
    if max_samples is not None and max_samples < 2:
        raise ValueError(f"max_samples must be at least 2 or None, got {max_samples}")
    path = Path(path)
    if recording_name is None:
        recording_name = (
            path.parent.name if path.stem == "recording" and path.parent.name else path.stem
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".partial")

    # An explicit stream (never the global one) with a fresh id: two recordings
    # written by one process are distinct recordings.
    rec = rr.RecordingStream(app_id, recording_id=uuid.uuid4())
    if not rec.is_enabled():
        raise RuntimeError(
            f"cannot write {path}: rerun logging is disabled in this process "
            f"(RERUN={os.environ.get('RERUN', '')!r}); unset RERUN to write recordings"
        )
    try:
        rec.save(tmp)
        rec.send_recording_name(recording_name)
        plotted = _log_plots(rec, traj, max_samples)
        if scene is not None:
            _log_scene(rec, scene, max_frames=max_frames, trail_points=trail_points)
        rec.send_blueprint(_blueprint(plotted, with_world=scene is not None))
        rec.flush()
        rec.disconnect()
        os.replace(tmp, path)
    except BaseException:
        rec.disconnect()
        tmp.unlink(missing_ok=True)
        raise
    return path


def _log_plots(rec: rr.RecordingStream, traj: Trajectory, max_samples: int | None) -> set[str]:
    """Scalar series under ``plots/``; returns the groups that got data."""
    t = np.asarray(traj.t, dtype=np.float64)
    n = len(t)
    plotted: set[str] = set()
    if n == 0:
        return plotted
    keep = _frames(n, max_samples) if max_samples is not None else slice(None)
    index = [rr.TimeColumn(TIMELINE, duration=t[keep])]
    used: set[str] = set()

    def series(group: str, name: str, values: np.ndarray, label: str, sub: int | None = None):
        entity = f"plots/{group}"
        if name:
            entity += "/" + rr.escape_entity_path_part(name)
        if sub is not None:
            entity += f"/{sub}"
        base, k = entity, 2
        while entity in used:  # e.g. a holonomic and a nonholonomic residual of one name
            entity, k = f"{base}_{k}", k + 1
        used.add(entity)
        rec.send_columns(
            entity,
            indexes=index,
            columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)[keep]),
            strict=True,
        )
        rec.log(entity, rr.SeriesLines(names=label), static=True, strict=True)
        plotted.add(group)

    def table(group: str, data: np.ndarray | None, names: list[str], units=None) -> None:
        if data is None:
            return
        data = np.asarray(data, dtype=np.float64)
        for j, name in enumerate(names):
            unit = units[j] if units else ""
            series(group, name, data[:, j], f"{name} [{unit}]" if unit else name)

    table("state", traj.state, traj.state_names, traj.state_units)
    table("input", traj.inputs, traj.input_names)
    table("multipliers", traj.multipliers, traj.multiplier_names)
    table("residuals", traj.residuals_holonomic, traj.holonomic_names)
    table("residuals", traj.residuals_nonholonomic, traj.nonholonomic_names)
    if traj.energy is not None:
        energy = np.asarray(traj.energy, dtype=np.float64).reshape(n, -1)
        if energy.shape[1] == 1:
            series("energy", "", energy[:, 0], "energy [J]")
        else:
            for j in range(energy.shape[1]):
                series("energy", "", energy[:, j], f"energy[{j}] [J]", sub=j)
    for name, value in traj.reference.items():
        value = np.asarray(value)
        if value.ndim == 0 or value.shape[0] != n or value.dtype.kind not in "biuf":
            continue  # not a time series on the trajectory grid
        flat = value.reshape(n, -1)
        if flat.shape[1] == 1:
            series("reference", name, flat[:, 0], name)
        else:
            for j in range(flat.shape[1]):
                series("reference", name, flat[:, j], f"{name}[{j}]", sub=j)
    return plotted


# --------------------------------------------------------------------------- scene


def _frames(n: int, at_most: int) -> np.ndarray:
    """At most ``at_most`` evenly spread indices into range(n), first and last kept."""
    if n <= at_most:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, at_most).round().astype(np.int64))


def _log_scene(rec: rr.RecordingStream, scene: Scene, *, max_frames: int, trail_points: int):
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, strict=True)

    if scene.terrain_mesh is not None:
        vertices, triangles = scene.terrain_mesh
        rec.log("world/terrain", _terrain(vertices, triangles), static=True, strict=True)

    if scene.reference_path is not None and len(scene.reference_path) >= 2:
        rec.log(
            "world/path/reference",
            rr.LineStrips3D(
                [scene.reference_path], colors=[_COLORS["reference"]], radii=[_LINE_WIDTH]
            ),
            static=True,
            strict=True,
        )

    n = len(scene.t)
    if n == 0:
        return
    idx = _frames(n, max_frames)
    nf = len(idx)
    index = [rr.TimeColumn(TIMELINE, duration=scene.t[idx])]
    frames = _Frames(scene.bodies, idx)
    scale = _scene_scale(scene)

    for body in scene.bodies:
        translation, rotation = frames.relative_pose(body)
        rec.send_columns(
            _entity(body.path),
            indexes=index,
            columns=rr.Transform3D.columns(translation=translation, mat3x3=rotation),
            strict=True,
        )
        rec.log(_entity(body.path), rr.TransformAxes3D(axis_length=scale), static=True, strict=True)

    for ring in scene.rings:
        rim, spoke = _ring_geometry(
            ring.center[idx],
            ring.axis[idx],
            ring.radius[idx],
            None if ring.spoke_angle is None else ring.spoke_angle[idx],
        )
        rim = frames.to_local(ring.path, rim)
        strips: list[np.ndarray] = list(rim)
        colors = [_COLORS["ring"]]
        if spoke is not None:
            spoke = frames.to_local(ring.path, spoke)
            strips = [s for pair in zip(rim, spoke, strict=True) for s in pair]
            colors.append(_COLORS["spoke"])
        rec.send_columns(
            _entity(ring.path),
            indexes=index,
            columns=rr.LineStrips3D.columns(strips=strips).partition([len(colors)] * nf),
            strict=True,
        )
        rec.log(
            _entity(ring.path),
            rr.LineStrips3D.from_fields(colors=colors, radii=[_LINE_WIDTH] * len(colors)),
            static=True,
            strict=True,
        )

    for seg in scene.segments:
        points = frames.to_local(seg.path, seg.points[idx])  # (nf, k, 2, 3)
        k = points.shape[1]
        rec.send_columns(
            _entity(seg.path),
            indexes=index,
            columns=rr.LineStrips3D.columns(strips=list(points.reshape(nf * k, 2, 3))).partition(
                [k] * nf
            ),
            strict=True,
        )
        rec.log(
            _entity(seg.path),
            rr.LineStrips3D.from_fields(colors=[_COLORS["segments"]], radii=[_LINE_WIDTH]),
            static=True,
            strict=True,
        )

    for pts in scene.points:
        positions = frames.to_local(pts.path, pts.positions[idx])  # (nf, k, 3)
        k = positions.shape[1]
        rec.send_columns(
            _entity(pts.path),
            indexes=index,
            columns=rr.Points3D.columns(positions=positions.reshape(nf * k, 3)).partition([k] * nf),
            strict=True,
        )
        rec.log(
            _entity(pts.path),
            rr.Points3D.from_fields(colors=[_COLORS["points"]], radii=[pts.radii]),
            static=True,
            strict=True,
        )

    if scene.actual_path is not None:
        rec.send_columns(
            "world/path/actual",
            indexes=index,
            columns=rr.LineStrips3D.columns(strips=_trail(scene.actual_path, idx, trail_points)),
            strict=True,
        )
        rec.log(
            "world/path/actual",
            rr.LineStrips3D.from_fields(colors=[_COLORS["actual"]], radii=[_LINE_WIDTH]),
            static=True,
            strict=True,
        )


def _entity(path: str) -> str:
    path = path.strip("/")
    return path if path == "world" or path.startswith("world/") else f"world/{path}"


class _Frames:
    """World poses of the bodies on the frame grid, and conversions of world
    coordinates into the frame of the body enclosing an entity path."""

    def __init__(self, bodies: list[Body], idx: np.ndarray):
        self._pose: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        eye = np.broadcast_to(np.eye(3), (len(idx), 3, 3))
        for body in bodies:
            rotation = eye if body.rotation is None else body.rotation[idx]
            self._pose[_entity(body.path)] = (body.translation[idx], rotation)

    def parent(self, path: str) -> str | None:
        """The innermost body strictly enclosing the entity ``path``."""
        entity = _entity(path)
        best = None
        for body in self._pose:
            if entity.startswith(body + "/") and (best is None or len(body) > len(best)):
                best = body
        return best

    def to_local(self, path: str, points: np.ndarray) -> np.ndarray:
        """World points (nf, ..., 3) in the frame of the enclosing body of ``path``."""
        parent = self.parent(path)
        if parent is None:
            return points
        t, r = self._pose[parent]
        shape = (len(t),) + (1,) * (points.ndim - 2) + (3,)
        d = points - t.reshape(shape)
        # p_local = Rᵀ (p − t), batched over frames
        return np.einsum("fji,f...j->f...i", r, d)

    def relative_pose(self, body: Body) -> tuple[np.ndarray, np.ndarray]:
        t, r = self._pose[_entity(body.path)]
        parent = self.parent(body.path)
        if parent is None:
            return t, np.ascontiguousarray(r)
        tp, rp = self._pose[parent]
        return (
            np.einsum("fji,fj->fi", rp, t - tp),
            np.einsum("fji,fjk->fik", rp, r),
        )


def _ring_geometry(center, axis, radius, spoke_angle):
    """World rim polylines (nf, S+1, 3) and spokes (nf, 2, 3) or None."""
    a = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    up = np.array([0.0, 0.0, 1.0])
    u = up - (a @ up)[:, None] * a
    norm = np.linalg.norm(u, axis=1)
    vertical = norm < 1e-9
    if vertical.any():  # axis along z: reference direction is world +x instead
        ex = np.array([1.0, 0.0, 0.0])
        u[vertical] = ex - (a[vertical] @ ex)[:, None] * a[vertical]
        norm[vertical] = np.linalg.norm(u[vertical], axis=1)
    u /= norm[:, None]
    v = np.cross(a, u)
    theta = np.linspace(0.0, 2.0 * np.pi, _RIM_SEGMENTS + 1)
    rim = center[:, None, :] + radius[:, None, None] * (
        np.cos(theta)[None, :, None] * u[:, None, :] + np.sin(theta)[None, :, None] * v[:, None, :]
    )
    rim[:, -1] = rim[:, 0]  # exactly closed
    if spoke_angle is None:
        return rim, None
    tip = center + radius[:, None] * (
        np.cos(spoke_angle)[:, None] * u + np.sin(spoke_angle)[:, None] * v
    )
    return rim, np.stack([center, tip], axis=1)


def _trail(path: np.ndarray, idx: np.ndarray, at_most: int) -> list[np.ndarray]:
    """Per frame: the travelled path so far on a coarse grid, plus the current point."""
    coarse = idx[_frames(len(idx), max(at_most, 2))]
    strips = []
    for i in idx:
        sofar = coarse[coarse < i]
        strips.append(np.concatenate([path[sofar], path[i : i + 1]], axis=0))
    return strips


def _terrain(vertices: np.ndarray, triangles: np.ndarray) -> rr.Mesh3D:
    normals = np.zeros_like(vertices)
    if len(triangles):
        p0, p1, p2 = (vertices[triangles[:, i]] for i in range(3))
        face = np.cross(p1 - p0, p2 - p0)  # area-weighted
        for i in range(3):
            np.add.at(normals, triangles[:, i], face)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.where(length > 0, normals / np.where(length > 0, length, 1.0), [0.0, 0.0, 1.0])
    normals *= np.where(normals[:, 2:3] < 0, -1.0, 1.0)  # a height field faces up
    z = vertices[:, 2]
    span = float(np.ptp(z)) if len(z) else 0.0
    s = (z - z.min()) / span if span > 0 else np.zeros_like(z)
    low, high = np.array(_COLORS["terrain_low"]), np.array(_COLORS["terrain_high"])
    colors = (low + s[:, None] * (high - low)).round().astype(np.uint8)
    return rr.Mesh3D(
        vertex_positions=vertices,
        triangle_indices=triangles,
        vertex_normals=normals,
        vertex_colors=colors,
    )


def _scene_scale(scene: Scene) -> float:
    """A length for body axes: about a wheel radius."""
    radii = [np.nanmedian(r.radius) for r in scene.rings if len(r.radius)]
    if radii and np.isfinite(np.median(radii)) and np.median(radii) > 0:
        return float(np.median(radii))
    if scene.actual_path is not None and len(scene.actual_path):
        extent = float(np.nanmax(np.ptp(scene.actual_path, axis=0)))
        if np.isfinite(extent) and extent > 0:
            return 0.05 * extent
    return 0.2


# --------------------------------------------------------------------------- blueprint


def _blueprint(plotted: set[str], *, with_world: bool) -> rrb.Blueprint:
    """3D view of ``world`` on the left, time series on the right: states and
    inputs stacked, then a tab strip with residuals, multipliers, energy and
    references (each only when the recording has it)."""
    stacked = [
        rrb.TimeSeriesView(origin=f"plots/{group}", name=title)
        for group, title in (("state", "states"), ("input", "inputs"))
        if group in plotted
    ]
    tabbed = [
        rrb.TimeSeriesView(origin=f"plots/{group}", name=title)
        for group, title in (
            ("residuals", "constraint residuals"),
            ("multipliers", "multipliers"),
            ("energy", "energy"),
            ("reference", "references"),
        )
        if group in plotted
    ]
    if tabbed:
        stacked.append(rrb.Tabs(*tabbed, active_tab=0))
    parts: list[rrb.Container | rrb.View] = []
    if with_world:
        parts.append(rrb.Spatial3DView(origin="world", name="world"))
    if stacked:
        parts.append(rrb.Vertical(*stacked))
    if not parts:
        parts.append(rrb.TimeSeriesView(origin="plots", name="plots"))
    layout = rrb.Horizontal(*parts, column_shares=[3, 2]) if len(parts) == 2 else parts[0]
    return rrb.Blueprint(layout, rrb.TimePanel(timeline=TIMELINE), collapse_panels=False)


# --------------------------------------------------------------------------- read


def _chunks(path: str | os.PathLike[str]):
    from rerun.chunk import RrdReader

    return RrdReader(os.fspath(path)).stream()  # the (first) recording store


def read_recording_entities(path: str | os.PathLike[str]) -> set[str]:
    """Entity paths with data in the recording store of an ``.rrd`` file, read
    back with rerun's own reader (``rerun.chunk.RrdReader``); spelled as they
    were logged (``world/terrain``), without rerun's internal ``__properties``."""
    entities = set()
    for chunk in _chunks(path):
        entity = chunk.entity_path.lstrip("/")
        if not entity.startswith("__"):
            entities.add(entity)
    return entities


def read_recording_timelines(path: str | os.PathLike[str]) -> set[str]:
    """Timeline names used in the recording store of an ``.rrd`` file."""
    timelines: set[str] = set()
    for chunk in _chunks(path):
        timelines.update(chunk.timeline_names)
    return timelines

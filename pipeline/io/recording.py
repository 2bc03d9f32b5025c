"""The rerun recording (``.rrd``) of one trajectory: the robot as bodies in a transform
hierarchy over its ground, and its time series grouped by unit and meaning.

Entity tree (``<name>`` escaped with :func:`rerun.escape_entity_path_part`)::

    world                       ViewCoordinates RIGHT_HAND_Z_UP (static)
    world/ground                Mesh3D (static): the terrain mesh coloured by height, or a
                                flat patch under the path on flat ground
    world/<body.path>           Transform3D per frame (relative to the enclosing body),
                                TransformAxes3D (static)
    world/robot/<ring>          a wheel or disk as a body: Transform3D per frame (origin at
                                its centre, local z along the axle, local x along the spoke,
                                scaled by the current radius) and its geometry once, static,
                                in that frame (unit rim and spoke)
    world/robot/<segment>       one segment (an axle, a rod) as a body: Transform3D per
                                frame, a static unit segment; several segments per step
                                are LineStrips3D per frame
    world/robot/<points>        one point (a pendulum bob) as a body with a static ball;
                                several (rim points, contacts) are Points3D per frame
    world/robot/contacts/normals  Arrows3D per frame: contact normals
    world/path/actual           LineStrips3D on at most PATH_KEYS key frames: the path
                                travelled so far
    world/path/reference        LineStrips3D (static); world/path/markers: labelled points
                                (Dubins transitions), static
    plots/positions|angles|velocities|states   the states, by unit
    plots/inputs                generalized inputs [N] or [N·m]
    plots/multipliers           multiplier states and constraint multipliers
    plots/residuals             log10 |residual| of each constraint
    plots/energy                energy, input and dissipated work, balance [J]
    plots/tracking              state − desired, where the trajectory has a reference
    plots/references            the reference series

Each plots entity holds one scalar per series in every row (Scalars with several
instances), named with their units by a static SeriesLines.

One timeline, ``sim_time`` (a duration in seconds). Time series are sent in bulk, one
columnar chunk per entity (rerun's ``send_columns``), decimated to at most ``max_samples`` rows by
min/max buckets (:func:`envelope`: oscillations keep their envelope; the HDF5 file holds
every step); the bodies' poses on at most ``max_frames`` frames.
A blueprint (the 3D view beside one time-series view per group) is sent with the data.
No viewer is ever spawned; open the file with ``dde view`` or ``rerun <file>.rrd``.

Written through :mod:`dde.io.recording_arrow` (rerun's compiled core and pyarrow,
without importing the ``rerun`` package or pandas: docs/output-format.md, "Size
and speed"); read back with rerun's own reader.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable
from pathlib import Path

import numpy as np

from dde.io import recording_arrow as ra
from dde.models.scene import Body, Scene
from dde.simulate.trajectory import Trajectory

__all__ = ["read_recording_entities", "read_recording_timelines", "write_recording"]

TIMELINE = "sim_time"

_RIM_SEGMENTS = 48
_LINE_WIDTH = -1.5  # a negative radius is in UI points (scale-free): 1.5 points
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
    "arrows": (250, 220, 60),
}


# --------------------------------------------------------------------------- write


def write_recording(
    path: str | os.PathLike[str],
    traj: Trajectory,
    scene: Scene | None,
    app_id: str = "dde",
    recording_name: str | None = None,
    *,
    max_frames: int = 200,
    trail_points: int = 100,
    max_samples: int | None = 200,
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
        At most this many points (plus the current one) in each key frame of the
        ``world/path/actual`` trail.
    max_samples:
        The scalar series are decimated to at most this many rows (first and last step
        exact, each bucket's minimum and maximum in between: :func:`envelope`; None:
        every step). A scalar sample costs about 20-40 bytes in the file; the HDF5 file
        holds every step.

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
    rec = ra.RrdStream(tmp, app_id, str(uuid.uuid4()), recording_name, TIMELINE)
    try:
        plotted = _log_plots(rec, traj, max_samples)
        if scene is not None:
            _log_scene(rec, scene, max_frames=max_frames, trail_points=trail_points)
        rec.blueprint(_blueprint(plotted, with_world=scene is not None,
                                 camera=camera(scene) if scene is not None else None))
        rec.close()
        os.replace(tmp, path)
    except BaseException:
        rec.close()
        tmp.unlink(missing_ok=True)
        raise
    return path


SCENE_SAMPLES = 100_000  # a model's scene is drawn from at most this many samples


def scene_trajectory(traj: Trajectory) -> Trajectory:
    """The samples a model's scene (:class:`~dde.models.scene.Scene`) is drawn
    from: every sample up to SCENE_SAMPLES (every thesis run: the recording is that of
    every step), else SCENE_SAMPLES evenly spaced ones, first and last kept (a long run:
    the 3D view shows at most ``max_frames`` of them, the plots every step's envelope),
    so the scene of a long run costs a bounded memory."""
    n = len(traj.t)
    return traj if n <= SCENE_SAMPLES else traj.take(_frames(n, SCENE_SAMPLES))


GROUPS = (  # (group, view title), in the blueprint's order
    ("positions", "positions [m]"),
    ("angles", "angles [rad]"),
    ("velocities", "velocities"),
    ("states", "other states"),
    ("inputs", "inputs"),
    ("tracking", "tracking errors (state − desired)"),
    ("multipliers", "multipliers"),
    ("residuals", "constraint residuals, log10 |·|"),
    ("energy", "energy and work [J]"),
    ("references", "references"),
)


def state_group(name: str, unit: str) -> str:
    """The plot group of a state: positions [m], angles [rad], velocities, multipliers."""
    if name.startswith(("lambda_", "nu_")):
        return "multipliers"
    if unit == "m":
        return "positions"
    if unit == "rad":
        return "angles"
    if unit.endswith("/s"):
        return "velocities"
    return "states"


def input_unit(name: str, state_units: dict[str, str]) -> str:
    """τ on a length coordinate is a force [N], on an angle a torque [N·m]."""
    unit = state_units.get(name.removeprefix("tau_"), "")
    return {"m": "N", "rad": "N·m"}.get(unit, "")


def _log_plots(rec: ra.RrdStream, traj: Trajectory, max_samples: int | None) -> set[str]:
    """Scalar series under ``plots/<group>/``; returns the groups that got data.

    Each series is a function of a block of samples (``traj.block(a, b)``), row by row,
    and the envelope (:func:`envelope`) is taken a chunk of whole buckets at a time
    (``CHUNK_ROWS`` rows or so): a trajectory read from its file (a streamed run) is
    never read whole, a short one is read in one go (reading it a bucket at a time
    opened the file a hundred times), and the rows are those of the whole arrays, to
    the last bit."""
    t = np.asarray(traj.t, dtype=np.float64)
    n = len(t)
    plotted: set[str] = set()
    if n == 0:
        return plotted
    groups: dict[str, list[tuple[Callable, str]]] = {}

    def series(group: str, values: Callable, label: str) -> None:
        groups.setdefault(group, []).append((values, label))

    def label(name: str, unit: str) -> str:
        return f"{name} [{unit}]" if unit else name

    def col(field: str, j: int, kind=np.float64) -> Callable:
        return lambda b: np.asarray(getattr(b, field), dtype=kind)[:, j]

    units = dict(zip(traj.state_names, traj.state_units, strict=True))
    for j, name in enumerate(traj.state_names):
        unit = units[name]
        series(state_group(name, unit), col("state", j), label(name, unit))
    if _has(traj, "inputs"):
        for j, name in enumerate(traj.input_names):
            series("inputs", col("inputs", j), label(name, input_unit(name, units)))
    if _has(traj, "multipliers"):
        for j, name in enumerate(traj.multiplier_names):
            series("multipliers", col("multipliers", j), name)
    for field, names in (("residuals_holonomic", traj.holonomic_names),
                         ("residuals_nonholonomic", traj.nonholonomic_names)):
        if not _has(traj, field):
            continue
        for j, name in enumerate(names):
            def logged(b, field=field, j=j):
                with np.errstate(divide="ignore"):
                    return np.log10(np.maximum(np.abs(
                        np.asarray(getattr(b, field), dtype=np.float64)[:, j]), 1e-300))
            series("residuals", logged, f"log10 |{name}|")
    if _has(traj, "energy"):
        def energy(b):
            return np.asarray(b.energy, dtype=np.float64).reshape(len(b.t), -1)[:, 0]
        series("energy", energy, "energy E [J]")
        for key, text in (("work_input", "input work W_in [J]"),
                          ("work_dissipated", "dissipated work W_diss [J]")):
            if _has(traj, key):
                series("energy", lambda b, key=key: np.asarray(getattr(b, key),
                                                                dtype=np.float64), text)
        if _has(traj, "work_input") and _has(traj, "work_dissipated"):
            e0 = traj.block(0, 1).energy[0]  # Trajectory.energy_balance, block by block

            def balance(b, e0=e0):
                with np.errstate(invalid="ignore"):
                    out = b.energy - e0 - b.work_input + b.work_dissipated
                return np.asarray(out, dtype=np.float64).reshape(len(b.t))
            series("energy", balance, "E − E(0) − W_in + W_diss [J]")
    for name, (shape, dtype) in traj.reference_layout().items():
        if len(shape) == 0 or shape[0] != n or np.dtype(dtype).kind not in "biuf":
            continue  # not a time series on the trajectory grid
        k = int(np.prod(shape[1:])) if len(shape) > 1 else 1

        def flat(b, name=name, k=k):
            v = np.asarray(b.reference[name])
            return v.reshape(len(v), k)
        coord = name.removesuffix("_desired")
        if name.endswith("_desired") and coord in units and k == 1:
            j = traj.state_names.index(coord)
            series("tracking", lambda b, j=j, flat=flat: np.asarray(
                b.state, dtype=np.float64)[:, j] - flat(b)[:, 0],
                label(f"{coord} − {coord}_desired", units[coord]))
            continue  # the set-point itself is the state minus this error
        if k == 1:
            series("references", lambda b, flat=flat: flat(b)[:, 0], name)
        else:
            for j in range(k):
                series("references", lambda b, flat=flat, j=j: flat(b)[:, j],
                       f"{name}[{j}]")
    # one entity per group, one scalar per series in each row: the row overhead (id and
    # time) is shared by the group's series, which the view draws as separate lines
    enveloped = _envelope_blocks(t, traj.block, {g: [f for f, _ in cols]
                                                 for g, cols in groups.items()}, max_samples)
    for group, cols in groups.items():
        times, values = enveloped[group]
        rec.columns(f"plots/{group}", times, {"Scalars:scalars": ra.rows(
            ra.values(values, np.float64), [len(cols)] * len(times))})
        rec.static(f"plots/{group}",
                   {"SeriesLines:names": ra.strings([lab for _, lab in cols])})
        plotted.add(group)
    return plotted


def _has(traj: Trajectory, field: str) -> bool:
    """Whether the trajectory has the per-sample array ``field`` (without reading it)."""
    present = getattr(traj, "_present", None)
    return field in present if present is not None else getattr(traj, field) is not None


CHUNK_ROWS = 1 << 16  # samples read back at a time for the plots (io.stream.BLOCK_ROWS)


def _envelope_blocks(t: np.ndarray, block: Callable, groups: dict[str, list[Callable]],
                     at_most: int | None, rows: int = CHUNK_ROWS
                     ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """:func:`envelope` of every group's series (functions of a block of samples, row by
    row), reading the samples a chunk of whole buckets at a time (about ``rows`` rows,
    at least one bucket): the same rows as :func:`envelope` of the whole arrays."""
    n = len(t)

    def values(b, fns) -> np.ndarray:
        return np.stack([np.asarray(f(b), dtype=np.float64) for f in fns], axis=1)

    if at_most is None or n <= at_most:
        b = block(0, n)
        return {g: (t, values(b, fns)) for g, fns in groups.items()}
    buckets = (at_most - 2) // 2
    edges = np.linspace(1, n - 1, buckets + 1).round().astype(np.int64)
    first, last = block(0, 1), block(n - 1, n)
    rows_t = [t[:1]]
    rows_v = {g: [values(first, fns)] for g, fns in groups.items()}
    held: dict[str, np.ndarray] = {}
    held_a = held_b = 0  # the chunk of rows held_a:held_b, its series in ``held``
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if b <= a:
            continue
        if b > held_b:  # the next chunk: the buckets from a that end within a + rows
            stop = max(int(edges[np.searchsorted(edges, a + rows, side="right") - 1]), int(b))
            chunk = block(int(a), stop)
            held = {g: values(chunk, fns) for g, fns in groups.items()}
            held_a, held_b = int(a), stop
        rows_t.append(np.array([t[a], t[b - 1]]))
        for g in groups:
            seg = held[g][a - held_a:b - held_a]
            lo, hi = seg.argmin(axis=0), seg.argmax(axis=0)
            cols = np.arange(seg.shape[1])
            first_v = np.where(lo <= hi, seg[lo, cols], seg[hi, cols])
            second_v = np.where(lo <= hi, seg[hi, cols], seg[lo, cols])
            rows_v[g].append(np.stack([first_v, second_v]))
    rows_t.append(t[-1:])
    times = np.concatenate(rows_t)
    return {g: (times, np.concatenate([*rows_v[g], values(last, fns)]))
            for g, fns in groups.items()}


def envelope(t: np.ndarray, values: np.ndarray,
             at_most: int | None) -> tuple[np.ndarray, np.ndarray]:
    """At most ``at_most`` rows of the series ``values`` (n, k) on ``t``, keeping what a
    plot of every step shows: the first and the last sample exactly, and in between,
    for each of ``(at_most - 2) // 2`` equal buckets of steps, each series' minimum and
    maximum in the order they occur, on the bucket's first and last time (min/max
    decimation: an oscillation faster than the sampling keeps its envelope instead of
    aliasing into a slow wave). Fewer steps than ``at_most``: every step."""
    n = len(t)
    if at_most is None or n <= at_most:
        return t, values
    buckets = (at_most - 2) // 2
    edges = np.linspace(1, n - 1, buckets + 1).round().astype(np.int64)
    rows_t = [t[:1]]
    rows_v = [values[:1]]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if b <= a:
            continue
        seg = values[a:b]
        lo, hi = seg.argmin(axis=0), seg.argmax(axis=0)
        cols = np.arange(values.shape[1])
        first = np.where(lo <= hi, seg[lo, cols], seg[hi, cols])
        second = np.where(lo <= hi, seg[hi, cols], seg[lo, cols])
        rows_t.append(np.array([t[a], t[b - 1]]))
        rows_v.append(np.stack([first, second]))
    rows_t.append(t[-1:])
    rows_v.append(values[-1:])
    return np.concatenate(rows_t), np.concatenate(rows_v)


# --------------------------------------------------------------------------- scene


def _frames(n: int, at_most: int) -> np.ndarray:
    """At most ``at_most`` evenly spread indices into range(n), first and last kept."""
    if n <= at_most:
        return np.arange(n)
    grid = np.linspace(0, n - 1, at_most).round().astype(np.int64)  # non-decreasing
    return grid[np.r_[True, np.diff(grid) > 0]]  # np.unique without its numpy.ma import


PATH_KEYS = 20  # key frames of the travelled path (a growing strip, logged sparsely)


def _strips_style(color: tuple[int, int, int], n: int = 1) -> dict:
    return {"LineStrips3D:colors": ra.values(ra.color([color] * n), np.uint32),
            "LineStrips3D:radii": ra.values([_LINE_WIDTH] * n, np.float32)}


def _log_scene(rec: ra.RrdStream, scene: Scene, *, max_frames: int, trail_points: int):
    rec.static("world", {"ViewCoordinates:xyz": ra.fixed(ra.RIGHT_HAND_Z_UP, np.uint8, 3)})
    rec.static("world/ground", _ground(scene))

    if scene.reference_path is not None and len(scene.reference_path) >= 2:
        rec.static("world/path/reference", {
            "LineStrips3D:strips": ra.line_strips([scene.reference_path]),
            **_strips_style(_COLORS["reference"])})
    if scene.markers:
        rec.static("world/path/markers", {
            "Points3D:positions": ra.fixed([m[1] for m in scene.markers], np.float32, 3),
            "Points3D:labels": ra.strings([m[0] for m in scene.markers]),
            "Points3D:colors": ra.values(ra.color(_COLORS["reference"]), np.uint32),
            "Points3D:radii": ra.values([-5.0], np.float32),  # 5 UI points
            "Points3D:show_labels": ra.booleans([True])})

    n = len(scene.t)
    if n == 0:
        return
    idx = _frames(n, max_frames)
    nf = len(idx)
    times = scene.t[idx]
    frames = _Frames(scene.bodies, idx)
    scale = _scene_scale(scene)

    def transforms(path: str, translation: np.ndarray, matrix: np.ndarray) -> None:
        """Per frame: translation and rotation × scale (stored column-major, as rerun's
        TransformMat3x3) relative to the enclosing body."""
        rec.columns(_entity(path), times, {
            "Transform3D:translation": ra.rows(ra.fixed(translation, np.float32, 3), [1] * nf),
            "Transform3D:mat3x3": ra.rows(ra.fixed(
                np.swapaxes(np.asarray(matrix), 1, 2), np.float32, 9), [1] * nf)})

    def pose(path: str, translation: np.ndarray, matrix: np.ndarray) -> None:
        """A leaf body's world pose (translation, rotation × scale) relative to its parent."""
        transforms(path, *frames.leaf_pose(path, translation, matrix))

    for body in scene.bodies:
        transforms(body.path, *frames.relative_pose(body))
        rec.static(_entity(body.path),
                   {"TransformAxes3D:axis_length": ra.values([scale], np.float32)})

    theta = np.linspace(0.0, 2.0 * np.pi, _RIM_SEGMENTS + 1)
    unit_rim = np.c_[np.cos(theta), np.sin(theta), np.zeros_like(theta)]
    unit_rim[-1] = unit_rim[0]
    for ring in scene.rings:
        translation, matrix = ring_frames(ring.center[idx], ring.axis[idx], ring.radius[idx],
                                          None if ring.spoke_angle is None
                                          else ring.spoke_angle[idx])
        pose(ring.path, translation, matrix)
        strips, colors = [unit_rim], [_COLORS["ring"]]
        if ring.spoke_angle is not None:
            strips.append(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]))
            colors.append(_COLORS["spoke"])
        rec.static(_entity(ring.path), {
            "LineStrips3D:strips": ra.line_strips(strips),
            "LineStrips3D:colors": ra.values(ra.color(colors), np.uint32),
            "LineStrips3D:radii": ra.values([_LINE_WIDTH] * len(strips), np.float32)})
        if ring.rim_points:
            ang = 2.0 * np.pi * np.arange(ring.rim_points) / ring.rim_points
            rec.static(_entity(ring.path) + "/rim_points", {
                "Points3D:positions": ra.fixed(np.c_[np.cos(ang), np.sin(ang), np.zeros_like(ang)],
                                               np.float32, 3),
                "Points3D:colors": ra.values(ra.color(_COLORS["points"]), np.uint32),
                "Points3D:radii": ra.values([-4.0], np.float32)})  # 4 UI points

    for seg in scene.segments:
        if seg.points.shape[1] == 1:  # one segment: a body along its local x, scaled
            a, b = seg.points[idx, 0, 0], seg.points[idx, 0, 1]
            pose(seg.path, 0.5 * (a + b), segment_frames(a, b))
            rec.static(_entity(seg.path), {
                "LineStrips3D:strips": ra.line_strips([np.array([[-0.5, 0.0, 0.0],
                                                                 [0.5, 0.0, 0.0]])]),
                **_strips_style(_COLORS["segments"])})
            continue
        points = frames.to_local(seg.path, seg.points[idx])  # (nf, k, 2, 3)
        k = points.shape[1]
        rec.columns(_entity(seg.path), times, {
            "LineStrips3D:strips": ra.rows(ra.line_strips(list(points.reshape(nf * k, 2, 3))),
                                           [k] * nf),
            **{c: ra.rows(a, [1] * nf)
               for c, a in _strips_style(_COLORS["segments"], nf).items()}})

    for pts in scene.points:
        style = {"Points3D:colors": ra.values(ra.color(_COLORS["points"]), np.uint32),
                 "Points3D:radii": ra.values([pts.radii], np.float32)}
        if pts.positions.shape[1] == 1:  # one point (a bob): a body with a ball at its origin
            pose(pts.path, pts.positions[idx, 0], np.broadcast_to(np.eye(3), (nf, 3, 3)))
            rec.static(_entity(pts.path), {
                "Points3D:positions": ra.fixed([0.0, 0.0, 0.0], np.float32, 3), **style})
            continue
        positions = frames.to_local(pts.path, pts.positions[idx])  # (nf, k, 3)
        k = positions.shape[1]
        rec.columns(_entity(pts.path), times, {
            "Points3D:positions": ra.rows(ra.fixed(positions, np.float32, 3), [k] * nf),
            "Points3D:colors": ra.rows(ra.values(ra.color([_COLORS["points"]] * nf),
                                                 np.uint32), [1] * nf),
            "Points3D:radii": ra.rows(ra.values([pts.radii] * nf, np.float32), [1] * nf)})

    for arr in scene.arrows:
        # contact normals: every other frame is plenty (all frames under a moving body)
        grid = idx[_frames(nf, max(2, nf // 2))] if frames.parent(arr.path) is None else idx
        origins = frames.to_local(arr.path, arr.origins[grid]) if grid is idx \
            else arr.origins[grid]
        tips = frames.to_local(arr.path, arr.origins[grid] + arr.vectors[grid]) if grid is idx \
            else arr.origins[grid] + arr.vectors[grid]
        vectors = tips - origins
        k, ng = origins.shape[1], len(grid)
        rec.columns(_entity(arr.path), scene.t[grid], {
            "Arrows3D:origins": ra.rows(ra.fixed(origins, np.float32, 3), [k] * ng),
            "Arrows3D:vectors": ra.rows(ra.fixed(vectors, np.float32, 3), [k] * ng),
            # the colour in every row rather than a static row of its own: a chunk (and
            # its footer entry) costs ~1.7 KB, a repeated colour a few bytes a row
            "Arrows3D:colors": ra.rows(ra.values(ra.color([_COLORS["arrows"]] * ng),
                                                 np.uint32), [1] * ng)})

    if scene.actual_path is not None:
        keys = idx[_frames(nf, PATH_KEYS)]
        trail = _trail(scene.actual_path, keys, trail_points)
        nk = len(keys)
        rec.columns("world/path/actual", scene.t[keys], {
            "LineStrips3D:strips": ra.rows(ra.line_strips(trail), [1] * nk),
            **{c: ra.rows(a, [1] * nk) for c, a in _strips_style(_COLORS["actual"], nk).items()}})


def ring_frames(center, axis, radius, spoke_angle=None) -> tuple[np.ndarray, np.ndarray]:
    """World pose of a wheel's frame: (translation (nf, 3), rotation × radius (nf, 3, 3)).

    Local z is the axle, local x the spoke (at ``spoke_angle`` about the axle from the
    reference direction of :class:`~dde.models.scene.Ring`), local y = z × x; the
    matrix is scaled by the current radius, so the static unit rim has the wheel's size.
    """
    a = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    u, v = _ring_basis(a)
    if spoke_angle is None:
        x = u
    else:
        x = np.cos(spoke_angle)[:, None] * u + np.sin(spoke_angle)[:, None] * v
    y = np.cross(a, x)
    rotation = np.stack([x, y, a], axis=2)  # columns: the local axes in world coordinates
    return np.asarray(center, float), rotation * np.asarray(radius, float)[:, None, None]


def segment_frames(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation × scale mapping the unit segment [(-½,0,0), (½,0,0)] onto a → b."""
    d = b - a
    length = np.linalg.norm(d, axis=1)
    x = d / np.where(length > 0, length, 1.0)[:, None]
    x[length == 0] = [1.0, 0.0, 0.0]
    helper = np.where(np.abs(x[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    y = np.cross(helper, x)
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    z = np.cross(x, y)
    return np.stack([x * length[:, None], y, z], axis=2)


def _ring_basis(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(u, v): u the reference direction of the spoke (world +z projected onto the ring
    plane, world +x for a vertical axle), v = a × u."""
    up = np.array([0.0, 0.0, 1.0])
    u = up - (a @ up)[:, None] * a
    norm = np.linalg.norm(u, axis=1)
    vertical = norm < 1e-9
    if vertical.any():  # axis along z: reference direction is world +x instead
        ex = np.array([1.0, 0.0, 0.0])
        u[vertical] = ex - (a[vertical] @ ex)[:, None] * a[vertical]
        norm[vertical] = np.linalg.norm(u[vertical], axis=1)
    u = u / norm[:, None]
    return u, np.cross(a, u)


def _planar_quad(v: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """A planar height field (flat ground, an incline) as the two triangles of its
    bounding box, or None if it is not planar (the mesh is then kept)."""
    if len(v) < 4:
        return None
    A = np.c_[v[:, 0], v[:, 1], np.ones(len(v))]
    coef, *_ = np.linalg.lstsq(A, v[:, 2], rcond=None)
    extent = max(float(np.ptp(v[:, 0])), float(np.ptp(v[:, 1])), 1.0)
    if np.max(np.abs(A @ coef - v[:, 2])) > 1e-9 * extent:
        return None
    (x0, y0), (x1, y1) = v[:, :2].min(axis=0), v[:, :2].max(axis=0)
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    quad = np.c_[corners, corners @ coef[:2] + coef[2]]
    return quad, np.array([[0, 1, 2], [0, 2, 3]])


def _ground(scene: Scene) -> dict:
    """The terrain mesh, or on flat ground a patch at z = 0 under everything drawn."""
    if scene.terrain_mesh is not None:
        vertices, triangles = scene.terrain_mesh
        quad = _planar_quad(np.asarray(vertices, float))
        return _terrain(*quad) if quad is not None else _terrain(vertices, triangles)
    pts = [r.center for r in scene.rings] + [b.translation for b in scene.bodies]
    pts += [p.positions.reshape(-1, 3) for p in scene.points]
    pts += [s.points.reshape(-1, 3) for s in scene.segments]
    if scene.actual_path is not None:
        pts.append(scene.actual_path)
    if scene.reference_path is not None:
        pts.append(scene.reference_path)
    lo, hi = _extent_xy(pts)
    margin = max(1.0, 0.15 * float(np.max(hi - lo)))
    (x0, y0), (x1, y1) = lo - margin, hi + margin
    vertices = np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])
    return _terrain(vertices, np.array([[0, 1, 2], [0, 2, 3]]))


def _extent_xy(pts: list, rows: int = 1 << 16) -> tuple[np.ndarray, np.ndarray]:
    """The (x, y) bounding box of the finite points of ``pts`` (arrays of points,
    (k, >= 2)), (0, 0) if there is none; a block of ``rows`` points at a time, so a long
    run's scene is never copied whole (minima and maxima: the same box, to the bit)."""
    lo = hi = None
    for p in pts:
        a = np.asarray(p)
        for i in range(0, len(a), rows):
            xy = a[i : i + rows, :2]
            xy = xy[np.all(np.isfinite(xy), axis=1)]
            if len(xy):
                blo, bhi = xy.min(axis=0), xy.max(axis=0)
                lo = blo if lo is None else np.minimum(lo, blo)
                hi = bhi if hi is None else np.maximum(hi, bhi)
    if lo is None:
        return np.zeros(2), np.zeros(2)
    return lo, hi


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

    def leaf_pose(self, path: str, translation: np.ndarray,
                  matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A world pose (translation, rotation × scale) relative to the body enclosing
        ``path`` (unchanged when none does)."""
        parent = self.parent(path)
        if parent is None:
            return translation, matrix
        tp, rp = self._pose[parent]
        return (np.einsum("fji,fj->fi", rp, translation - tp),
                np.einsum("fji,fjk->fik", rp, matrix))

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
    """World rim polylines (nf, S+1, 3) and spokes (nf, 2, 3) or None, as the recording
    draws them: its static unit rim and spoke mapped by :func:`ring_frames`."""
    translation, matrix = ring_frames(np.asarray(center, float), np.asarray(axis, float),
                                      np.asarray(radius, float), spoke_angle)
    theta = np.linspace(0.0, 2.0 * np.pi, _RIM_SEGMENTS + 1)
    unit = np.c_[np.cos(theta), np.sin(theta), np.zeros_like(theta)]
    rim = translation[:, None, :] + np.einsum("fij,sj->fsi", matrix, unit)
    rim[:, -1] = rim[:, 0]  # exactly closed
    if spoke_angle is None:
        return rim, None
    return rim, np.stack([translation, translation + matrix[:, :, 0]], axis=1)


def _trail(path: np.ndarray, keys: np.ndarray, at_most: int) -> list[np.ndarray]:
    """Per key frame: the travelled path so far on a grid of at most ``at_most`` samples
    of the whole path, plus the current point."""
    coarse = _frames(len(path), max(at_most, 2))
    strips = []
    for i in keys:
        sofar = coarse[coarse < i]
        strips.append(np.concatenate([path[sofar], path[i : i + 1]], axis=0))
    return strips


def _terrain(vertices: np.ndarray, triangles: np.ndarray) -> dict:
    """A static Mesh3D: the height field with area-weighted upward normals, coloured
    by height."""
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
    return {"Mesh3D:vertex_positions": ra.fixed(vertices, np.float32, 3),
            "Mesh3D:triangle_indices": ra.fixed(triangles, np.uint32, 3),
            "Mesh3D:vertex_normals": ra.fixed(normals, np.float32, 3),
            "Mesh3D:vertex_colors": ra.values(ra.color(colors), np.uint32)}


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


EYE_ORBITAL = 2  # rerun.blueprint.components.Eye3DKind.Orbital
EYE_OFFSET = np.array([-6.0, -6.0, 4.0])  # the eye from the robot, in robot sizes


def camera(scene: Scene) -> tuple[str, np.ndarray, np.ndarray] | None:
    """Where the 3D view's eye starts and what it follows: (the tracked entity, the eye's
    position, its look target), or None for a scene without a moving part. The tracked
    entity is the robot's outermost body (its chassis; a lone wheel's frame otherwise), so
    the camera follows the robot across a long run (a 40 m roll, a 5-bump field) instead
    of a fixed view of the whole scene in which the robot is a few pixels; the eye starts
    ``EYE_OFFSET`` robot sizes (``_scene_scale``: about a wheel radius) behind, beside and
    above it."""
    parts = [(b.path, b.translation) for b in scene.bodies]
    parts += [(r.path, r.center) for r in scene.rings]
    parts = [(p, np.asarray(x)) for p, x in parts if len(x)]
    if not parts:
        return None
    path, positions = min(parts, key=lambda item: item[0].count("/"))  # outermost first
    start = positions[0] if np.all(np.isfinite(positions[0])) else np.nanmean(positions, 0)
    if not np.all(np.isfinite(start)):
        return None
    eye = start + EYE_OFFSET * _scene_scale(scene)
    return f"world/{path}", eye, start


def _blueprint(plotted: set[str], *, with_world: bool,
               camera: tuple[str, np.ndarray, np.ndarray] | None = None
               ) -> list[tuple[str, dict]]:
    """The 3D view of ``world`` on the left; on the right one time-series view per group
    of quantities sharing a unit and a meaning (positions, angles, velocities, inputs,
    tracking errors, multipliers, residuals, energy, references): the first two stacked
    above tabs of the others. The rows rerun's blueprint API (``rerun.blueprint``) logs
    for ``Blueprint(Horizontal(Spatial3DView, Vertical(view, view, Tabs(...)),
    column_shares=[3, 2]), collapse_panels=False)``, the 3D view with
    ``eye_controls=EyeControls3D(kind=Orbital, position, look_target, tracking_entity)``
    from :func:`camera`. (No TimePanel: sim_time is the only timeline, which the viewer
    selects by itself; a row costs ~1.7 KB of file.)"""
    rows: list[tuple[str, dict]] = []

    def view(kind: str, origin: str, name: str) -> str:
        path = f"view/{uuid.uuid4()}"
        rows.append((path + "/ViewContents", {"ViewContents:query": ra.strings(["$origin/**"])}))
        rows.append((path, {"ViewBlueprint:class_identifier": ra.strings([kind]),
                            "ViewBlueprint:display_name": ra.strings([name]),
                            "ViewBlueprint:space_origin": ra.strings([origin])}))
        return path

    def container(kind: str, contents: list[str], **extra) -> str:
        path = f"container/{uuid.uuid4()}"
        row = {"ContainerBlueprint:container_kind": ra.values([ra.CONTAINER_KIND[kind]],
                                                              np.uint8),
               "ContainerBlueprint:contents": ra.strings(contents)}
        if "col_shares" in extra:
            row["ContainerBlueprint:col_shares"] = ra.values(extra["col_shares"], np.float32)
        if "active_tab" in extra:
            row["ContainerBlueprint:active_tab"] = ra.strings([extra["active_tab"]])
        rows.append((path, row))
        return path

    parts = []
    if with_world:
        parts.append(view("3D", "world", "world"))
        if camera is not None:
            entity, eye, target = camera
            rows.insert(len(rows) - 2, (parts[-1] + "/EyeControls3D", {
                "EyeControls3D:kind": ra.values([EYE_ORBITAL], np.uint8),
                "EyeControls3D:position": ra.fixed(eye, np.float32, 3),
                "EyeControls3D:look_target": ra.fixed(target, np.float32, 3),
                "EyeControls3D:tracking_entity": ra.strings([entity])}))
    views = [view("TimeSeries", f"plots/{group}", title)
             for group, title in GROUPS if group in plotted]
    if views:
        first, rest = views[:2], views[2:]
        if rest:
            first.append(container("tabs", rest, active_tab=rest[0]))
        parts.append(container("vertical", first))
    if not parts:
        parts.append(view("TimeSeries", "plots", "plots"))
    if len(parts) == 2:
        root = container("horizontal", parts, col_shares=[3.0, 2.0])
    elif parts[0].startswith("container/"):
        root = parts[0]
    else:  # a lone view: rerun puts it in tabs
        root = container("tabs", parts)
    rows.append(("viewport", {"ViewportBlueprint:root_container": ra.fixed(
        np.frombuffer(uuid.UUID(root.split("/")[1]).bytes, np.uint8), np.uint8, 16)}))
    return rows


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


def read_blueprint_views(path: str | os.PathLike[str]) -> dict[str, str]:
    """The views of the recording's blueprint: space origin → display name."""
    from rerun.chunk import RrdReader

    reader = RrdReader(os.fspath(path))
    views: dict[str, str] = {}
    for store in reader.blueprints():
        for chunk in reader.stream(store=store):
            batch = chunk.to_record_batch()
            cols = batch.schema.names
            if "ViewBlueprint:space_origin" in cols:
                origins = batch.column("ViewBlueprint:space_origin").to_pylist()
                names = (batch.column("ViewBlueprint:display_name").to_pylist()
                         if "ViewBlueprint:display_name" in cols else [None] * len(origins))
                for o, n in zip(origins, names, strict=True):
                    views[str(o[0] if isinstance(o, list) else o)] = str(
                        (n[0] if isinstance(n, list) else n) or "")
    return views


def read_transforms(path: str | os.PathLike[str], entity: str) -> tuple[np.ndarray, np.ndarray,
                                                                       np.ndarray]:
    """(times [s], translations (n, 3), mat3x3 (n, 3, 3) column-major as rerun stores it)
    of the per-frame Transform3D of ``entity`` (``world/robot/wheel_1``)."""
    times, trans, mats = [], [], []
    for chunk in _chunks(path):
        if chunk.entity_path != "/" + entity or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if "Transform3D:translation" not in batch.schema.names:
            continue
        times.append(batch.column(TIMELINE).cast("int64").to_numpy() * 1e-9)
        trans.append(np.array([v[0] for v in batch.column("Transform3D:translation").to_pylist()]))
        if "Transform3D:mat3x3" in batch.schema.names:
            mats.append(np.array([np.reshape(v[0], (3, 3)).T
                                  for v in batch.column("Transform3D:mat3x3").to_pylist()]))
    if not times:
        return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3, 3))
    t = np.concatenate(times)
    order = np.argsort(t, kind="stable")
    m = np.concatenate(mats) if mats else np.zeros((len(t), 3, 3))
    return t[order], np.concatenate(trans)[order], m[order]


def check_recording(path: str | os.PathLike[str], scene: Scene | None) -> list[str]:
    """What a recording of ``scene`` must hold (empty: all of it): a ground, a Transform3D
    on every body of the scene with its static geometry under it, the blueprint's views
    for every plotted group, entity names under ``world/robot/``."""
    problems = []
    entities = read_recording_entities(path)
    static = {c.entity_path.lstrip("/") for c in _chunks(path) if c.is_static}
    if scene is not None:
        if "world/ground" not in entities:
            problems.append("no world/ground")
        for body in scene.body_paths():
            e = _entity(body)
            t, _, _ = read_transforms(path, e)
            if len(t) == 0:
                problems.append(f"{e}: no per-frame Transform3D")
            if e not in static:
                problems.append(f"{e}: no static geometry in the body frame")
            if not e.startswith("world/robot/"):
                problems.append(f"{e}: not under world/robot/")
    views = read_blueprint_views(path)
    for entity in sorted(e for e in entities if e.startswith("plots/") and e.count("/") == 1):
        if entity not in views:
            problems.append(f"{entity}: no view in the blueprint")
    if scene is not None and "world" not in views:
        problems.append("no 3D view of world in the blueprint")
    return problems


def result_scene(h5_path: str | os.PathLike[str]) -> Scene | None:
    """The scene of a published result, rebuilt from its HDF5 file alone (the model's
    own geometry of the stored q, the stored parameters and terrain)."""
    import json

    import yaml

    from dde.io.hdf5 import read_trajectory
    from dde.models import get_model
    from dde.terrain import terrain_from_spec

    traj, attrs = read_trajectory(h5_path)
    spec = yaml.safe_load(attrs["spec"]) if isinstance(attrs.get("spec"), str) else {}
    section = (spec or {}).get("model") or {}
    if isinstance(section, dict) and isinstance(section.get("define"), dict):
        # a model file or an inline model: the resolved spec holds it whole
        from dde.models.declared import entry_from_data

        model = entry_from_data(section["define"], "model.define", "model.define",
                                str(attrs["model"]))
    else:
        model = get_model(str(attrs["model"]))
    if model.scene is None:
        return None
    params = attrs["parameters"]
    params = json.loads(params) if isinstance(params, str) else dict(params)
    terrain = (terrain_from_spec(spec.get("terrain") or {"type": "flat"})
               if model.uses_terrain else None)
    return model.scene(traj, params, terrain)


def check_result_recording(folder: str | os.PathLike[str], samples: int = 3) -> list[str]:
    """:func:`check_recording` of ``folder/recording.rrd``, and the poses it holds against
    the HDF5 trajectory: every ring's (wheel, disk) centre recomputed from q at
    ``samples`` frame times is, bit for bit, the float32 value rerun can store (its
    transforms are float32: 1e-9 m is below their resolution beyond ~10 m)."""
    folder = Path(folder)
    rrd = folder / "recording.rrd"
    if not rrd.is_file():
        return [f"{rrd}: missing"]
    scene = result_scene(folder / "trajectory.h5")
    problems = [f"{folder.name}: {p}" for p in check_recording(rrd, scene)]
    for ring in (scene.rings if scene is not None else []):
        t, trans, _ = read_transforms(rrd, _entity(ring.path))
        if len(t) == 0:
            continue
        for k in np.unique(np.linspace(0, len(t) - 1, samples).round().astype(int)):
            i = int(np.argmin(np.abs(scene.t - t[k])))
            # rerun stores transforms in float32: the recorded centre must be the float32
            # rounding of the centre recomputed from q (relative 6e-8), bit for bit
            expected = ring.center[i].astype(np.float32)
            if abs(scene.t[i] - t[k]) > 1e-9 or not np.array_equal(
                    trans[k].astype(np.float32), expected):
                problems.append(f"{folder.name}: {ring.path} at t = {t[k]:.4g} s: "
                                f"{trans[k]} in the recording, {ring.center[i]} from q")
    return problems

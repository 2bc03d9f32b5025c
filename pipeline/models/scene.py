"""A small, model-independent description of what to draw.

A model fills a :class:`Scene` from its trajectory; :mod:`dde.io.recording`
turns it into a rerun recording. Everything is given in **world coordinates**
(right-handed, z up, metres) on the scene's own time grid ``Scene.t`` (n,), which
may be the trajectory grid or a subsample of it. The recording writer converts
positions into the frame of the enclosing :class:`Body` when an element's path
lies under a body's path, so models never deal with the transform hierarchy.

Paths are entity paths relative to ``world`` (``"robot/body"`` is drawn at
``world/robot/body``).

Conventions
-----------
``Ring.spoke_angle`` is a right-handed rotation about ``Ring.axis``. At angle 0
the spoke points along the component of world +z perpendicular to the axis
(world +x if the axis is vertical), so for a wheel with axis +y rolling towards
+x the angle increases.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Arrows", "Body", "Points", "Ring", "Scene", "Segments"]


def _array(value: object, shape: tuple[int | None, ...], what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    ok = arr.ndim == len(shape) and all(
        s is None or s == d for s, d in zip(shape, arr.shape, strict=True)
    )
    if not ok:
        spelled = "(" + ", ".join("·" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{what} must have shape {spelled}, got {arr.shape}")
    return arr


def _path(path: str, what: str) -> str:
    if not isinstance(path, str) or not path.strip("/"):
        raise ValueError(f"{what}.path must be a non-empty entity path, got {path!r}")
    return path.strip("/")


@dataclass
class Body:
    """A rigid body: a frame that moves. Drawn as coordinate axes; rings,
    segments and points whose path lies under ``path`` move with it."""

    path: str
    translation: np.ndarray  # (n, 3) origin of the body frame in world coordinates
    rotation: np.ndarray | None = None  # (n, 3, 3) body-to-world rotation, or None

    def __post_init__(self) -> None:
        self.path = _path(self.path, "Body")
        self.translation = _array(self.translation, (None, 3), f"Body {self.path!r} translation")
        if self.rotation is not None:
            n = len(self.translation)
            self.rotation = _array(self.rotation, (n, 3, 3), f"Body {self.path!r} rotation")

    def __len__(self) -> int:
        return len(self.translation)


@dataclass
class Ring:
    """A wheel: a circle of (possibly varying) radius, with an optional spoke."""

    path: str
    center: np.ndarray  # (n, 3)
    axis: np.ndarray  # (n, 3) unit normal of the ring plane
    radius: np.ndarray  # (n,)
    spoke_angle: np.ndarray | None = None  # (n,) rotation about the axis, rad
    # material points marked on the rim, evenly spaced from the spoke (the six rim points
    # of the flexible wheels): drawn once, in the wheel's frame, turning and scaling with it
    rim_points: int = 0

    def __post_init__(self) -> None:
        self.path = _path(self.path, "Ring")
        self.center = _array(self.center, (None, 3), f"Ring {self.path!r} center")
        n = len(self.center)
        self.axis = _array(self.axis, (n, 3), f"Ring {self.path!r} axis")
        radius = np.asarray(self.radius, dtype=np.float64)
        if radius.ndim == 0:  # a constant radius
            radius = np.full(n, float(radius))
        self.radius = _array(radius, (n,), f"Ring {self.path!r} radius")
        if self.spoke_angle is not None:
            self.spoke_angle = _array(self.spoke_angle, (n,), f"Ring {self.path!r} spoke_angle")

    def __len__(self) -> int:
        return len(self.center)


@dataclass
class Segments:
    """k line segments per step (an axle, a pendulum rod): ``points[i, j]`` is
    the (start, end) pair of segment j at step i."""

    path: str
    points: np.ndarray  # (n, k, 2, 3)

    def __post_init__(self) -> None:
        self.path = _path(self.path, "Segments")
        self.points = _array(self.points, (None, None, 2, 3), f"Segments {self.path!r} points")

    def __len__(self) -> int:
        return len(self.points)


@dataclass
class Points:
    """k points per step (contact points, point masses), drawn as balls."""

    path: str
    positions: np.ndarray  # (n, k, 3)
    radii: float = 0.02  # ball radius, metres

    def __post_init__(self) -> None:
        self.path = _path(self.path, "Points")
        self.positions = _array(self.positions, (None, None, 3), f"Points {self.path!r} positions")
        self.radii = float(self.radii)

    def __len__(self) -> int:
        return len(self.positions)


@dataclass
class Arrows:
    """k arrows per step (contact normals): ``origins[i, j]`` and ``vectors[i, j]``."""

    path: str
    origins: np.ndarray  # (n, k, 3)
    vectors: np.ndarray  # (n, k, 3)

    def __post_init__(self) -> None:
        self.path = _path(self.path, "Arrows")
        self.origins = _array(self.origins, (None, None, 3), f"Arrows {self.path!r} origins")
        self.vectors = _array(self.vectors, self.origins.shape, f"Arrows {self.path!r} vectors")

    def __len__(self) -> int:
        return len(self.origins)


@dataclass
class Scene:
    """What to draw for one trajectory, sampled on ``t``."""

    t: np.ndarray  # (n,) seconds
    bodies: list[Body] = field(default_factory=list)
    rings: list[Ring] = field(default_factory=list)
    segments: list[Segments] = field(default_factory=list)
    points: list[Points] = field(default_factory=list)
    arrows: list[Arrows] = field(default_factory=list)
    actual_path: np.ndarray | None = None  # (n, 3) travelled path, e.g. the contact point
    reference_path: np.ndarray | None = None  # (m, 3) the path to follow (static)
    terrain_mesh: tuple[np.ndarray, np.ndarray] | None = None  # vertices (N,3), triangles (M,3)
    markers: list[tuple[str, np.ndarray]] = field(default_factory=list)  # (label, (3,)) static

    def body_paths(self) -> list[str]:
        """Every part drawn as a body with a pose per frame: declared bodies, rings, and
        single segments and points (several per step are drawn as geometry)."""
        return ([b.path for b in self.bodies] + [r.path for r in self.rings]
                + [s.path for s in self.segments if s.points.shape[1] == 1]
                + [p.path for p in self.points if p.positions.shape[1] == 1])

    def __post_init__(self) -> None:
        self.t = _array(self.t, (None,), "Scene.t")
        self.markers = [(str(label), _array(pos, (3,), f"marker {label!r}"))
                        for label, pos in self.markers]
        n = len(self.t)
        seen: set[str] = set()
        for item in [*self.bodies, *self.rings, *self.segments, *self.points]:
            kind = type(item).__name__
            if len(item) != n:
                raise ValueError(f"{kind} {item.path!r} has {len(item)} steps, Scene.t has {n}")
            if item.path in seen:
                raise ValueError(f"{kind} {item.path!r}: path used twice in the scene")
            seen.add(item.path)
        if self.actual_path is not None:
            self.actual_path = _array(self.actual_path, (n, 3), "Scene.actual_path")
        if self.reference_path is not None:
            self.reference_path = _array(self.reference_path, (None, 3), "Scene.reference_path")
        if self.terrain_mesh is not None:
            vertices, triangles = self.terrain_mesh
            vertices = _array(vertices, (None, 3), "Scene.terrain_mesh vertices")
            tri = np.asarray(triangles)
            if tri.ndim != 2 or tri.shape[1] != 3 or (tri.size and tri.dtype.kind not in "iu"):
                raise ValueError(
                    "Scene.terrain_mesh triangles must be an integer (M, 3) array, "
                    f"got {tri.shape} {tri.dtype}"
                )
            if tri.size and (tri.min() < 0 or tri.max() >= len(vertices)):
                raise ValueError("Scene.terrain_mesh triangles index outside the vertex array")
            self.terrain_mesh = (vertices, tri.astype(np.uint32))

    def __len__(self) -> int:
        return len(self.t)

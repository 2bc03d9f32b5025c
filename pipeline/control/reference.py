"""Planar reference trajectories (x, y)(t) with heading and derivatives.

Types (spec ``controller.reference``):
- ``line``: ``{type: line, start: [x, y], heading: psi, speed: v}``;
- ``circle``: ``{type: circle, center: [cx, cy], radius: R, speed: v, phase: a0,
  direction: 1 | -1}`` (counter-clockwise for +1; the start point is at angle ``phase``
  from the centre, default −π/2: (cx, cy − R) heading +x);
- ``dubins``: ``{type: dubins, start: [x, y, psi], goal: [x, y, psi], radius: rho,
  speed: v, word: null, hold: t0}`` — the shortest Dubins path at constant speed,
  optionally preceded by ``hold`` seconds of straight driving along the start heading;
  ``blend: b`` (m, default 0) smooths every curvature jump (see below).
The heading is the path tangent atan2(ẏ, ẋ) (erratum of 3.54 / 5.3.2).

Every type also takes ``point: com | contact_midpoint`` (default ``com``): which point
of the vehicle the reference is for (the model's ``nominal_coordinates`` reads it;
``contact_midpoint`` is the point that moves like a unicycle, docs/extensions.md).

Curvature blend (``blend: b > 0``, beyond the thesis): a Dubins path's curvature jumps
at the line–arc joins, where no finite lean torque can follow it. Each jump Δκ at arc
length s_j is replaced by the C² quintic smoothstep

    κ(s) = κ_before + Δκ S((s − s_j)/b + ½),   S(x) = 6x⁵ − 15x⁴ + 10x³ on [0, 1],

centred on the join (a clothoid-like transition; a clothoid ramps κ linearly and its
curvature rate jumps, this one's curvature rate and acceleration are continuous).
S(x) − step(x − ½) is odd about ½, so the heading change of every segment is kept and
the path differs from the Dubins path only near the joins (a few millimetres:
``goal_miss``). The reference then goes on along the last segment after the goal
(``arrival`` is the time it passes the goal) instead of stopping there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from dde.errors import SpecError


@dataclass
class PlanarReference:
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    v: np.ndarray
    kappa: np.ndarray
    point: str = "com"  # the vehicle point that follows the path
    # curvature and its first two time derivatives at any t, numpy array or CasADi scalar
    # (None: piecewise constant)
    profile: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None
    arrival: float | None = None  # time the reference passes the goal (blended Dubins)
    goal: np.ndarray | None = None  # the goal pose (x, y, ψ) of a Dubins reference
    goal_miss: float = 0.0  # distance of the blended path from the goal at ``arrival`` [m]

    @property
    def smooth(self) -> bool:
        """True if the curvature is C² (given by ``profile``)."""
        return self.profile is not None

    @property
    def kappa_dot(self):
        return self.profile(self.t)[1] if self.profile else np.zeros_like(self.t)

    @property
    def kappa_ddot(self):
        return self.profile(self.t)[2] if self.profile else np.zeros_like(self.t)

    @property
    def xd(self):
        return self.v * np.cos(self.psi)

    @property
    def yd(self):
        return self.v * np.sin(self.psi)

    @property
    def psid(self):
        return self.v * self.kappa

    @property
    def vd(self):
        return np.zeros_like(self.t)

    @property
    def psidd(self):
        # piecewise-constant curvature at constant speed, unless blended
        return self.v * self.kappa_dot if self.profile else np.zeros_like(self.t)

    @property
    def xdd(self):
        return -self.v * np.sin(self.psi) * self.psid

    @property
    def ydd(self):
        return self.v * np.cos(self.psi) * self.psid


def _vec(spec: dict, key: str, n: int, path: str, default=None) -> np.ndarray:
    v = spec.get(key, default)
    arr = np.asarray(v, float) if v is not None else None
    if arr is None or arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise SpecError(f"{path}.{key}", f"must be a list of {n} finite numbers", v)
    return arr


def _num(spec: dict, key: str, path: str, default=None, positive=False) -> float:
    v = spec.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise SpecError(f"{path}.{key}", "must be a finite number", v)
    if positive and v <= 0:
        raise SpecError(f"{path}.{key}", "must be > 0", v)
    return float(v)


REFERENCE_KEYS = {
    "line": {"type", "start", "heading", "speed", "point"},
    "circle": {"type", "center", "radius", "speed", "phase", "direction", "point"},
    "dubins": {"type", "start", "goal", "radius", "speed", "word", "hold", "blend", "point"},
}
POINTS = ("com", "contact_midpoint")
_POINT = ("point", "com", "-", "the vehicle point the path is for: com, or contact_midpoint "
          "(simplified_3d's point that moves like a unicycle; on a dubins path it needs "
          "blend > 0)")
# every key of every reference type: (key, default, unit, meaning); dde list controllers
# and the README print them (tests/control/test_reference_docs.py keeps them complete)
REFERENCE_DOCS: dict[str, list[tuple[str, str, str, str]]] = {
    "line": [
        ("start", "[0, 0]", "m", "the start point [x, y]: where the reference is at t = 0"),
        ("heading", "0", "rad", "the direction ψ of the line (0: along +x)"),
        ("speed", "required", "m/s", "speed along the path (> 0)"),
        _POINT],
    "circle": [
        ("center", "[0, 0]", "m", "the centre [cx, cy]"),
        ("radius", "required", "m", "the radius R (> 0)"),
        ("speed", "required", "m/s", "speed along the circle (> 0)"),
        ("phase", "-1.5708 (−π/2)", "rad", "the start point's angle seen from the centre: "
         "the reference starts at (cx + R cos phase, cy + R sin phase), heading along the "
         "circle; the default starts at (cx, cy − R) heading +x (counter-clockwise). Start "
         "the vehicle there (initial.q) or set phase to where the vehicle is"),
        ("direction", "1", "-", "1: counter-clockwise, −1: clockwise"),
        _POINT],
    "dubins": [
        ("start", "required", "m, m, rad", "the start pose [x, y, ψ]"),
        ("goal", "required", "m, m, rad", "the goal pose [x, y, ψ]"),
        ("radius", "required", "m", "the turning radius ρ (> 0)"),
        ("speed", "required", "m/s", "speed along the path (> 0)"),
        ("word", "null", "-", "LSL, LSR, RSL, RSR, RLR or LRL (null: the shortest)"),
        ("hold", "0", "s", "seconds of straight driving along the start heading before "
         "the path: the reference starts hold·speed behind start"),
        ("blend", "0", "m", "length over which each curvature jump is blended (a C² "
         "quintic smoothstep centred on the join; the reference then goes on past the "
         "goal); 0: the exact Dubins jumps"),
        _POINT],
}


def describe_references() -> list[str]:
    """The reference types and their keys, one line each (``dde list controllers``)."""
    out = ["    reference types (controller.reference: {type: TYPE, KEY: value}):"]
    for kind, keys in REFERENCE_DOCS.items():
        out.append(f"      {kind}:")
        for key, default, unit, what in keys:
            out.append(f"        {key:>10} = {default:<16} {unit:<10} {what}")
    return out


def _constant_profile(kappa: float):
    def profile(t):
        if isinstance(t, ca.SX | ca.MX):
            return ca.SX(kappa), ca.SX(0.0), ca.SX(0.0)
        t = np.asarray(t, float)
        return np.full_like(t, kappa), np.zeros_like(t), np.zeros_like(t)
    return profile


def reference_from_spec(spec: dict, t: np.ndarray, path: str) -> PlanarReference:
    if not isinstance(spec, dict):
        raise SpecError(path, "must be a mapping with a type", spec)
    kind = spec.get("type")
    if not isinstance(kind, str) or kind not in REFERENCE_KEYS:
        raise SpecError(f"{path}.type", "unknown reference", kind, sorted(REFERENCE_KEYS))
    for k in spec:
        if k not in REFERENCE_KEYS[kind]:
            raise SpecError(f"{path}.{k}", "unknown key", k, sorted(REFERENCE_KEYS[kind]))
    v = _num(spec, "speed", path, positive=True)
    point = spec.get("point", "com")
    if point not in POINTS:
        raise SpecError(f"{path}.point", "unknown point", point, list(POINTS))
    # the contact midpoint's nominal needs the curvature's derivatives (constant here)
    const = (lambda k: _constant_profile(k)) if point != "com" else (lambda k: None)
    ones = np.ones_like(t)
    if kind == "line":
        x0 = _vec(spec, "start", 2, path, [0.0, 0.0])
        psi = _num(spec, "heading", path, 0.0)
        s = v * t
        return PlanarReference(t, x0[0] + s * np.cos(psi), x0[1] + s * np.sin(psi), psi * ones,
                               v * ones, 0 * ones, point, const(0.0))
    if kind == "circle":
        c = _vec(spec, "center", 2, path, [0.0, 0.0])
        R = _num(spec, "radius", path, positive=True)
        a0 = _num(spec, "phase", path, -np.pi / 2)
        d = spec.get("direction", 1)
        if d not in (1, -1):
            raise SpecError(f"{path}.direction", "must be 1 or -1", d)
        a = a0 + d * v * t / R
        psi = np.unwrap(a + d * np.pi / 2)
        return PlanarReference(t, c[0] + R * np.cos(a), c[1] + R * np.sin(a), psi, v * ones,
                               d / R * ones, point, const(d / R))
    from dde.paths import dubins_path

    start = _vec(spec, "start", 3, path)
    goal = _vec(spec, "goal", 3, path)
    rho = _num(spec, "radius", path, positive=True)
    hold = _num(spec, "hold", path, 0.0)
    blend = _num(spec, "blend", path, 0.0)
    if hold < 0:
        raise SpecError(f"{path}.hold", "must be ≥ 0", hold)
    if blend < 0:
        raise SpecError(f"{path}.blend", "must be ≥ 0 (0: exact Dubins curvature jumps)", blend)
    try:
        dp = dubins_path(tuple(start), tuple(goal), rho, word=spec.get("word"))
    except ValueError as exc:
        raise SpecError(path, str(exc)) from None
    if blend > 0:
        return _blended_dubins(dp, t, v, hold, blend, point, path)
    if point != "com":
        raise SpecError(f"{path}.point", "contact_midpoint on a dubins reference needs "
                        "blend > 0 (its nominal needs a C² curvature)", point)
    tt = np.clip(t - hold, 0.0, None)
    samples = dp.sample_time(tt, v)
    x, y, psi, kappa = samples.x.copy(), samples.y.copy(), np.unwrap(samples.heading), \
        samples.curvature.copy()
    pre = t < hold
    x[pre] = start[0] - (hold - t[pre]) * v * np.cos(start[2])
    y[pre] = start[1] - (hold - t[pre]) * v * np.sin(start[2])
    kappa[pre] = 0.0
    speed = np.where(tt * v <= dp.length, v, 0.0)
    kappa = np.where(speed > 0, kappa, 0.0)
    return PlanarReference(t, x, y, psi, speed, kappa)


# --------------------------------------------------------------------------- blended Dubins
def _smoothstep(x, order: int = 0):
    """S(x) = 6x⁵ − 15x⁴ + 10x³ on [0, 1] (0 below, 1 above), its derivatives
    (``order`` 1, 2, which vanish at both ends) and its integral from 0 (``order`` −1:
    x⁶ − 3x⁵ + 2.5x⁴, then ½ + x − 1). Works on numpy arrays and CasADi expressions."""
    if isinstance(x, ca.SX | ca.MX):
        c, over = ca.fmin(ca.fmax(x, 0.0), 1.0), ca.fmax(x - 1.0, 0.0)
    else:
        c, over = np.clip(x, 0.0, 1.0), np.maximum(x - 1.0, 0.0)
    if order == 0:
        return c**3 * (10 - 15 * c + 6 * c**2)
    if order == 1:
        return 30 * c**2 * (1 - c) ** 2
    if order == 2:
        return 60 * c * (1 - c) * (1 - 2 * c)
    return c**4 * (2.5 - 3 * c + c**2) + over


@dataclass(frozen=True)
class CurvatureBlend:
    """κ(s) = κ_0 + Σ Δκ_j S((s − s_j)/b + ½) on s ≥ s_min, and the heading ψ(s)."""

    s_min: float
    psi0: float
    kappa0: float
    joins: np.ndarray  # s_j
    jumps: np.ndarray  # Δκ_j
    b: float

    def _x(self, s):
        return (np.asarray(s, float)[..., None] - self.joins) / self.b + 0.5

    def kappa(self, s, order: int = 0):
        """κ (order 0), dκ/ds (1), d²κ/ds² (2) at arc lengths s (array or CasADi scalar)."""
        k0 = self.kappa0 if order == 0 else 0.0
        if isinstance(s, ca.SX | ca.MX):
            return k0 + sum(float(dk) * _smoothstep((s - float(sj)) / self.b + 0.5, order)
                            for sj, dk in zip(self.joins, self.jumps, strict=True)) / self.b**order
        val = np.sum(self.jumps * _smoothstep(self._x(s), order), axis=-1) / self.b**order
        return val + k0

    def heading(self, s) -> np.ndarray:
        s = np.asarray(s, float)
        return (self.psi0 + self.kappa0 * (s - self.s_min)
                + np.sum(self.jumps * self.b * _smoothstep(self._x(s), -1), axis=-1))


_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)


def _integrate_position(blend: CurvatureBlend, s: np.ndarray, x0: float, y0: float):
    """x(s), y(s) = (x0, y0) + ∫ (cos ψ, sin ψ) from s_min, Gauss–Legendre (10 points) on
    every interval between consecutive sample and blend-boundary arc lengths."""
    marks = np.concatenate([blend.joins - blend.b / 2, blend.joins + blend.b / 2])
    knots = np.unique(np.concatenate([[blend.s_min], s, marks[marks > blend.s_min]]))
    knots = knots[knots <= max(s.max(), blend.s_min)]
    a, c = knots[:-1], knots[1:]
    nodes = 0.5 * (c - a)[:, None] * _GL_X + 0.5 * (c + a)[:, None]
    psi = blend.heading(nodes)
    w = 0.5 * (c - a)[:, None] * _GL_W
    cx = np.concatenate([[0.0], np.cumsum(np.sum(w * np.cos(psi), axis=1))])
    cy = np.concatenate([[0.0], np.cumsum(np.sum(w * np.sin(psi), axis=1))])
    idx = np.searchsorted(knots, s)
    return x0 + cx[idx], y0 + cy[idx]


def _blended_dubins(dp, t: np.ndarray, v: float, hold: float, b: float, point: str,
                    path: str) -> PlanarReference:
    """The Dubins path with every curvature jump blended over ``b`` metres (module doc)."""
    x0, y0, h0 = dp.start
    # segments: the straight hold, the three Dubins segments (empty ones dropped), then
    # the last segment goes on for ever
    segs = [(hold * v, 0.0)] if hold > 0 else []
    segs += [(length, k) for length, k in zip(dp.segment_lengths, dp.segment_curvatures,
                                               strict=True) if length > 0]
    merged: list[list[float]] = []
    for length, k in segs:
        if merged and merged[-1][1] == k:
            merged[-1][0] += length
        else:
            merged.append([length, k])
    s_min = -hold * v
    edges = s_min + np.cumsum([m[0] for m in merged])
    joins = edges[:-1]
    jumps = np.diff([m[1] for m in merged])
    # the blend cannot begin before the reference does: b/2 <= the first segment. Inner
    # segments shorter than b (random Dubins problems have nearly empty ones) and a last
    # segment shorter than b/2 (it goes on for ever) make neighbouring transitions
    # overlap: κ stays C², the heading is still exact (closed form), every segment keeps
    # its heading change; only the goal miss grows (reported as reference_goal_miss)
    first = merged[0][0] if len(merged) > 1 else np.inf
    if b / 2 > first:
        raise SpecError(f"{path}.blend", f"must not exceed twice the first segment "
                        f"({2 * first:.4g} m: the hold straight, else the first Dubins "
                        "segment)", b)
    blend = CurvatureBlend(s_min, h0, merged[0][1], np.asarray(joins, float),
                           np.asarray(jumps, float), b)
    s = s_min + v * np.asarray(t, float)
    x, y = _integrate_position(blend, s, x0 - hold * v * np.cos(h0), y0 - hold * v * np.sin(h0))
    xg, yg = _integrate_position(blend, np.array([dp.length]), x0 - hold * v * np.cos(h0),
                                 y0 - hold * v * np.sin(h0))

    def profile(tq):
        sq = s_min + v * (tq if isinstance(tq, ca.SX | ca.MX) else np.asarray(tq, float))
        return blend.kappa(sq), v * blend.kappa(sq, 1), v**2 * blend.kappa(sq, 2)

    return PlanarReference(
        t, x, y, blend.heading(s), np.full_like(s, v), blend.kappa(s), point, profile,
        arrival=hold + dp.length / v, goal=np.array(dp.goal, float),
        goal_miss=float(np.hypot(xg[0] - dp.goal[0], yg[0] - dp.goal[1])))

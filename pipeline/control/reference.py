"""Planar reference trajectories (x, y)(t) with heading and derivatives.

Types (spec ``controller.reference``):
- ``line``: ``{type: line, start: [x, y], heading: psi, speed: v}``;
- ``circle``: ``{type: circle, center: [cx, cy], radius: R, speed: v, phase: a0,
  direction: 1 | -1}`` (counter-clockwise for +1);
- ``dubins``: ``{type: dubins, start: [x, y, psi], goal: [x, y, psi], radius: rho,
  speed: v, word: null, hold: t0}`` — the shortest Dubins path at constant speed,
  optionally preceded by ``hold`` seconds of straight driving along the start heading.
The heading is the path tangent atan2(ẏ, ẋ) (erratum of 3.54 / 5.3.2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.errors import SpecError


@dataclass
class PlanarReference:
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    v: np.ndarray
    kappa: np.ndarray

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
        return np.zeros_like(self.t)  # piecewise-constant curvature at constant speed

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
    "line": {"type", "start", "heading", "speed"},
    "circle": {"type", "center", "radius", "speed", "phase", "direction"},
    "dubins": {"type", "start", "goal", "radius", "speed", "word", "hold"},
}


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
    ones = np.ones_like(t)
    if kind == "line":
        x0 = _vec(spec, "start", 2, path, [0.0, 0.0])
        psi = _num(spec, "heading", path, 0.0)
        s = v * t
        return PlanarReference(t, x0[0] + s * np.cos(psi), x0[1] + s * np.sin(psi), psi * ones,
                               v * ones, 0 * ones)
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
                               d / R * ones)
    from pipeline.paths import dubins_path

    start = _vec(spec, "start", 3, path)
    goal = _vec(spec, "goal", 3, path)
    rho = _num(spec, "radius", path, positive=True)
    hold = _num(spec, "hold", path, 0.0)
    try:
        dp = dubins_path(tuple(start), tuple(goal), rho, word=spec.get("word"))
    except ValueError as exc:
        raise SpecError(path, str(exc)) from None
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

"""Closed-form terrains: flat ground, Gaussian bump, smooth step and washboard."""

from __future__ import annotations

import math
from abc import abstractmethod
from typing import Any, ClassVar

import numpy as np

from dde.config import ComponentConfig, param, typed
from dde.terrain import _validate as V
from dde.terrain.base import Terrain, register_terrain


def _unit(dx: Any, dy: Any, m: Any) -> tuple[Any, Any]:
    """(dx, dy) / |(dx, dy)|, so a swept direction stays a unit vector."""
    n = m.sqrt(dx * dx + dy * dy)
    return dx / n, dy / n


class _RidgeTerrain(Terrain):
    """A height z = g(s) of the distance s = d·(x, y) along a unit direction d (the
    parameters ``direction_x``, ``direction_y``, normalized): the step and the washboard.

    Subclasses write g once in :meth:`_height` (through :meth:`_along`) and its
    derivatives g'(s), g''(s) in :meth:`_slope` and :meth:`_curvature`; the gradient
    g' d and the Hessian g'' d dᵀ are the same for every ridge.
    """

    @staticmethod
    def _along(x, y, p, m):
        """(d_x, d_y, d·(x, y)) in math namespace ``m``."""
        ux, uy = _unit(p["direction_x"], p["direction_y"], m)
        return ux, uy, ux * x + uy * y

    def _along_np(self, x, y, p):
        return self._along(np.asarray(x, dtype=float), np.asarray(y, dtype=float), p, np)

    @abstractmethod
    def _slope(self, s, p):
        """dz/ds at s = d·(x, y) (numpy)."""

    @abstractmethod
    def _curvature(self, s, p):
        """d²z/ds² at s = d·(x, y) (numpy)."""

    def _grad_np(self, x, y, p):
        ux, uy, s = self._along_np(x, y, p)
        d1 = self._slope(s, p)
        return d1 * ux, d1 * uy

    def _hess_np(self, x, y, p):
        ux, uy, s = self._along_np(x, y, p)
        d2 = self._curvature(s, p)
        return d2 * ux * ux, d2 * ux * uy, d2 * uy * uy


class FlatTerrain(Terrain):
    """Flat ground. Parameters: z0 (m, default 0). z = z0 (thesis 4.10–4.17, 5.1)."""

    type_name: ClassVar[str] = "flat"
    formula: ClassVar[str] = "z = z0"
    thesis: ClassVar[str] = "4.10-4.17, section 5.1"

    class Config(ComponentConfig):
        z0: typed(V.number) = param(0.0, "m", "constant height")

    def __init__(self, z0: float = 0.0, *, spec_path: str = "terrain"):
        self.z0 = self.configure(spec_path, z0=z0).z0

    def parameters(self) -> dict[str, float]:
        return {"z0": self.z0}

    def level_parameters(self) -> dict[str, float]:
        return self.parameters()

    def _height(self, x, y, p, m):
        return p["z0"] + 0.0 * x + 0.0 * y

    def _grad_np(self, x, y, p):
        z = np.zeros(np.broadcast(x, y).shape)
        return z, z.copy()

    def _hess_np(self, x, y, p):
        z = np.zeros(np.broadcast(x, y).shape)
        return z, z.copy(), z.copy()

    def to_spec(self) -> dict:
        return {"type": "flat", "z0": self.z0}


class GaussianTerrain(Terrain):
    """Gaussian bump. Parameters: center [cx, cy] (m, default [0, 0]), amplitude A (m, default 1),
    sigma [sx, sy] (m, default 1; a scalar means both, must be > 0).
    z = A exp(-(x-cx)²/(2 sx²) - (y-cy)²/(2 sy²)); thesis 4.18 (2D: center 10, sigma 1, A 1)
    and 4.33 (center [10, 0], sigma 1, A 1).
    """

    type_name: ClassVar[str] = "gaussian"
    formula: ClassVar[str] = "z = A exp(-(x-cx)^2/(2 sx^2) - (y-cy)^2/(2 sy^2))"
    thesis: ClassVar[str] = "4.18, 4.33"

    class Config(ComponentConfig):
        center: typed(V.vec2) = param([0.0, 0.0], "m", "bump centre [cx, cy]")
        amplitude: typed(V.number) = param(1.0, "m", "peak height A (negative for a dip)")
        sigma: typed(V.positive_vec2) = param(
            [1.0, 1.0], "m", "standard deviations [sx, sy] > 0 (scalar: both)")

    def __init__(
        self,
        center: Any = (0.0, 0.0),
        amplitude: float = 1.0,
        sigma: Any = 1.0,
        *,
        spec_path: str = "terrain",
    ):
        c = self.configure(spec_path, center=center, amplitude=amplitude, sigma=sigma)
        self.center, self.amplitude, self.sigma = c.center, c.amplitude, c.sigma

    def parameters(self) -> dict[str, float]:
        return {
            "amplitude": self.amplitude,
            "center_x": self.center[0],
            "center_y": self.center[1],
            "sigma_x": self.sigma[0],
            "sigma_y": self.sigma[1],
        }

    def level_parameters(self) -> dict[str, float]:
        return {**self.parameters(), "amplitude": 0.0}

    def _height(self, x, y, p, m):
        u = x - p["center_x"]
        v = y - p["center_y"]
        sx, sy = p["sigma_x"], p["sigma_y"]
        return p["amplitude"] * m.exp(-(u * u) / (2 * sx * sx) - (v * v) / (2 * sy * sy))

    def _parts(self, x, y, p):
        u = np.asarray(x, dtype=float) - p["center_x"]
        v = np.asarray(y, dtype=float) - p["center_y"]
        ax, ay = 1.0 / p["sigma_x"] ** 2, 1.0 / p["sigma_y"] ** 2
        h = p["amplitude"] * np.exp(-0.5 * (u * u * ax + v * v * ay))
        return u, v, ax, ay, h

    def _grad_np(self, x, y, p):
        u, v, ax, ay, h = self._parts(x, y, p)
        return -u * ax * h, -v * ay * h

    def _hess_np(self, x, y, p):
        u, v, ax, ay, h = self._parts(x, y, p)
        return (u * u * ax * ax - ax) * h, u * v * ax * ay * h, (v * v * ay * ay - ay) * h

    def to_spec(self) -> dict:
        return {
            "type": "gaussian",
            "center": list(self.center),
            "amplitude": self.amplitude,
            "sigma": list(self.sigma),
        }


class StepTerrain(_RidgeTerrain):
    """Smooth (C-infinity) step. Parameters: z0 (m, default 0), z1 (m, default 0.5),
    direction [dx, dy] (-, default [1, 0], normalized), position (m, default 0), width (m, > 0,
    default 1). z = z0 + (z1-z0)(1 + tanh(2 s/width))/2 with s = d·(x, y) - position;
    thesis Fig. 4.8 (a bump from 0 to 0.5).
    """

    type_name: ClassVar[str] = "step"
    formula: ClassVar[str] = "z = z0 + (z1-z0) (1 + tanh(2 s/width))/2, s = d.(x, y) - position"
    thesis: ClassVar[str] = "Fig. 4.8"

    class Config(ComponentConfig):
        z0: typed(V.number) = param(0.0, "m", "height far behind the step (s -> -inf)")
        z1: typed(V.number) = param(0.5, "m", "height far beyond the step (s -> +inf)")
        direction: typed(V.direction) = param(
            [1.0, 0.0], "-", "direction of ascent [dx, dy], normalized")
        position: typed(V.number) = param(
            0.0, "m", "signed distance of the step's midpoint along direction")
        width: typed(V.positive) = param(
            1.0, "m", "transition width > 0: 12%..88% of the rise, max slope (z1-z0)/width")

    def __init__(
        self,
        z0: float = 0.0,
        z1: float = 0.5,
        direction: Any = (1.0, 0.0),
        position: float = 0.0,
        width: float = 1.0,
        *,
        spec_path: str = "terrain",
    ):
        c = self.configure(spec_path, z0=z0, z1=z1, direction=direction, position=position,
                           width=width)
        self.z0, self.z1, self.direction = c.z0, c.z1, c.direction
        self.position, self.width = c.position, c.width

    def parameters(self) -> dict[str, float]:
        return {
            "z0": self.z0,
            "z1": self.z1,
            "direction_x": self.direction[0],
            "direction_y": self.direction[1],
            "position": self.position,
            "width": self.width,
        }

    def _height(self, x, y, p, m):
        s = self._along(x, y, p, m)[2] - p["position"]
        return p["z0"] + (p["z1"] - p["z0"]) * (1 + m.tanh(2 * s / p["width"])) / 2

    def _slope(self, s, p):
        w, t = p["width"], np.tanh(2 * (s - p["position"]) / p["width"])
        return (p["z1"] - p["z0"]) / w * (1 - t * t)

    def _curvature(self, s, p):
        w, t = p["width"], np.tanh(2 * (s - p["position"]) / p["width"])
        return -4 * (p["z1"] - p["z0"]) / (w * w) * t * (1 - t * t)

    def to_spec(self) -> dict:
        return {
            "type": "step",
            "z0": self.z0,
            "z1": self.z1,
            "direction": list(self.direction),
            "position": self.position,
            "width": self.width,
        }


class SinusoidTerrain(_RidgeTerrain):
    """Washboard. Parameters: amplitude (m, default 0.1), wavelength (m, > 0, default 2),
    direction [dx, dy] (-, default [1, 0], normalized), phase (rad, default 0), offset (m,
    default 0). z = offset + amplitude sin(2π s/wavelength + phase), s = d·(x, y)
    (no thesis equation: a periodic test surface).
    """

    type_name: ClassVar[str] = "sinusoid"
    formula: ClassVar[str] = "z = offset + amplitude sin(2 pi d.(x, y)/wavelength + phase)"
    thesis: ClassVar[str] = "-"

    class Config(ComponentConfig):
        amplitude: typed(V.number) = param(0.1, "m", "half the peak-to-peak height")
        wavelength: typed(V.positive) = param(2.0, "m", "distance between crests > 0")
        direction: typed(V.direction) = param(
            [1.0, 0.0], "-", "direction across the crests [dx, dy], normalized")
        phase: typed(V.number) = param(0.0, "rad", "phase at the origin")
        offset: typed(V.number) = param(0.0, "m", "mean height")

    def __init__(
        self,
        amplitude: float = 0.1,
        wavelength: float = 2.0,
        direction: Any = (1.0, 0.0),
        phase: float = 0.0,
        offset: float = 0.0,
        *,
        spec_path: str = "terrain",
    ):
        c = self.configure(spec_path, amplitude=amplitude, wavelength=wavelength,
                           direction=direction, phase=phase, offset=offset)
        self.amplitude, self.wavelength, self.direction = c.amplitude, c.wavelength, c.direction
        self.phase, self.offset = c.phase, c.offset

    def parameters(self) -> dict[str, float]:
        return {
            "amplitude": self.amplitude,
            "wavelength": self.wavelength,
            "direction_x": self.direction[0],
            "direction_y": self.direction[1],
            "phase": self.phase,
            "offset": self.offset,
        }

    def _height(self, x, y, p, m):
        arg = 2 * math.pi * self._along(x, y, p, m)[2] / p["wavelength"] + p["phase"]
        return p["offset"] + p["amplitude"] * m.sin(arg)

    def _slope(self, s, p):
        k = 2 * math.pi / p["wavelength"]
        return p["amplitude"] * k * np.cos(k * s + p["phase"])

    def _curvature(self, s, p):
        k = 2 * math.pi / p["wavelength"]
        return -p["amplitude"] * k * k * np.sin(k * s + p["phase"])

    def to_spec(self) -> dict:
        return {
            "type": "sinusoid",
            "amplitude": self.amplitude,
            "wavelength": self.wavelength,
            "direction": list(self.direction),
            "phase": self.phase,
            "offset": self.offset,
        }


for _cls in (FlatTerrain, GaussianTerrain, StepTerrain, SinusoidTerrain):
    register_terrain(_cls)

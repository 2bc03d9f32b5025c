"""A seeded random rough field: a sum of Gaussian bumps drawn from a seed.

For Monte-Carlo studies (a sweep draws ``terrain.seed``): every seed gives another
field of the same *structure* (``count`` bumps), so the bump centres, heights and widths
are numeric parameters of one compiled model, shared by every seed.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from dde.config import ComponentConfig, param, typed
from dde.errors import SpecError
from dde.terrain import _validate as V
from dde.terrain.analytic import GaussianTerrain
from dde.terrain.base import Terrain, register_terrain
from dde.terrain.composite import SumTerrain

MAX_BUMPS = 400


def _count(v: Any, path: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= MAX_BUMPS:
        raise SpecError(path, f"must be an integer from 1 to {MAX_BUMPS}", value=v)
    return int(v)


def _seed(v: Any, path: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
        raise SpecError(path, "must be an integer >= 0", value=v)
    return int(v)


def _positive_extent(v: Any, path: str) -> tuple[float, float]:
    lo, hi = V.vec2(v, path)
    if not 0 < lo <= hi:
        raise SpecError(path, "must be [lo, hi] with 0 < lo <= hi", value=v)
    return (lo, hi)


def _range(v: Any, path: str) -> tuple[float, float]:
    lo, hi = V.vec2(v, path)
    if not lo <= hi:
        raise SpecError(path, "must be [lo, hi] with lo <= hi", value=v)
    return (lo, hi)


class RandomBumpsTerrain(Terrain):
    """Seeded random field of Gaussian bumps. Parameters: seed (integer ≥ 0), count
    (bumps, default 20), x and y ([lo, hi] m: the region of the bump centres, default
    [-30, 30]), amplitude ([lo, hi] m, default [0.05, 0.2]; negative values are dips),
    sigma ([lo, hi] m, default [0.8, 1.5], drawn for x and y separately).
    z = Σ_i A_i exp(-(x-cx_i)²/(2 sx_i²) - (y-cy_i)²/(2 sy_i²)) (each term the bump of thesis 4.33)
    with (cx, cy, A, sx, sy)_i drawn uniformly by numpy's PCG64 generator from ``seed``
    (in that order, bump after bump), so a seed is the same field on every machine.
    """

    type_name: ClassVar[str] = "random_bumps"
    formula: ClassVar[str] = ("z = sum_i A_i exp(-(x-cx_i)^2/(2 sx_i^2) - (y-cy_i)^2/(2 sy_i^2)),"
                              " (cx, cy, A, sx, sy)_i uniform from seed")
    thesis: ClassVar[str] = "4.33 (each bump)"

    class Config(ComponentConfig):
        seed: typed(_seed) = param(0, "-", "random seed of the field (integer >= 0)")
        count: typed(_count) = param(20, "-", f"number of bumps (1..{MAX_BUMPS})")
        x: typed(V.extent) = param([-30.0, 30.0], "m", "region of the bump centres in x")
        y: typed(V.extent) = param([-30.0, 30.0], "m", "region of the bump centres in y")
        amplitude: typed(_range) = param([0.05, 0.2], "m", "range of the bump heights")
        sigma: typed(_positive_extent) = param([0.8, 1.5], "m", "range of the bump widths")

    def __init__(self, seed: Any = 0, count: Any = 20, x: Any = (-30.0, 30.0),
                 y: Any = (-30.0, 30.0), amplitude: Any = (0.05, 0.2),
                 sigma: Any = (0.8, 1.5), *, spec_path: str = "terrain"):
        c = self.configure(spec_path, seed=seed, count=count, x=x, y=y, amplitude=amplitude,
                           sigma=sigma)
        self.seed, self.count = c.seed, c.count
        self.x, self.y, self.amplitude, self.sigma = c.x, c.y, c.amplitude, c.sigma
        self.bumps = self.draw()
        self._sum = SumTerrain([GaussianTerrain(center=(b[0], b[1]), amplitude=b[2],
                                                sigma=(b[3], b[4]), spec_path=spec_path)
                                for b in self.bumps], spec_path=spec_path)

    def draw(self) -> np.ndarray:
        """(count, 5) rows cx, cy, A, sx, sy drawn from the seed."""
        rng = np.random.default_rng(self.seed)
        lo = np.array([self.x[0], self.y[0], self.amplitude[0], self.sigma[0], self.sigma[0]])
        hi = np.array([self.x[1], self.y[1], self.amplitude[1], self.sigma[1], self.sigma[1]])
        return lo + rng.random((self.count, 5)) * (hi - lo)

    def parameters(self) -> dict[str, float]:
        return self._sum.parameters()

    def level_parameters(self) -> dict[str, float] | None:
        return self._sum.level_parameters()

    def _height(self, x, y, p, m):
        return self._sum._height(x, y, p, m)

    def _grad_np(self, x, y, p):
        return self._sum._grad_np(x, y, p)

    def _hess_np(self, x, y, p):
        return self._sum._hess_np(x, y, p)

    def structure(self) -> dict:
        """The bump count only: every seed shares one compiled model."""
        return {"type": self.type_name, "count": self.count}

    def to_spec(self) -> dict:
        return {"type": self.type_name, "seed": self.seed, "count": self.count,
                "x": list(self.x), "y": list(self.y), "amplitude": list(self.amplitude),
                "sigma": list(self.sigma)}


register_terrain(RandomBumpsTerrain)

"""The sum of terrains (a bump on a washboard, two bumps, a step with a bump...)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from dde.config import ComponentConfig, param
from dde.errors import SpecError
from dde.terrain.base import Terrain, register_terrain, terrain_from_spec


class SumTerrain(Terrain):
    """Sum of terrains. Parameters: terms (list of terrain specs or Terrain objects, non-empty);
    the children's parameters appear prefixed ``t0_``, ``t1_``, ... z = Σ_i f_i(x, y)
    (thesis 4.33 plus the step of Fig. 4.8, etc.).

    ``requires_mx`` is True if any term requires MX.
    """

    type_name: ClassVar[str] = "sum"
    needs_base_dir: ClassVar[bool] = True
    formula: ClassVar[str] = "z = sum_i f_i(x, y); parameters of term i prefixed t<i>_"
    thesis: ClassVar[str] = "-"

    class Config(ComponentConfig):
        """``terms`` are terrain sections themselves, each checked by its own type."""

        terms: Any = param([], "-", "non-empty list of terrain specs")

    def __init__(
        self,
        terms: Any = (),
        *,
        spec_path: str = "terrain",
        base_dir: Any = None,
    ):
        tpath = f"{spec_path}.terms"
        if isinstance(terms, (str, bytes, Mapping)) or not isinstance(terms, (list, tuple)):
            raise SpecError(tpath, "must be a list of terrain specs", value=terms)
        if len(terms) == 0:
            raise SpecError(tpath, "must not be empty", value=list(terms))
        children: list[Terrain] = []
        for i, t in enumerate(terms):
            if isinstance(t, Terrain):
                children.append(t)
            else:
                children.append(terrain_from_spec(t, f"{tpath}[{i}]", base_dir=base_dir))
        self.terms: tuple[Terrain, ...] = tuple(children)
        self.requires_mx = any(c.requires_mx for c in self.terms)
        self._names = [list(c.parameters()) for c in self.terms]

    @staticmethod
    def prefix(i: int) -> str:
        """Parameter-name prefix of term ``i``."""
        return f"t{i}_"

    def parameters(self) -> dict[str, float]:
        out: dict[str, float] = {}
        for i, c in enumerate(self.terms):
            for k, v in c.parameters().items():
                out[f"{self.prefix(i)}{k}"] = v
        return out

    def level_parameters(self) -> dict[str, float] | None:
        out: dict[str, float] = {}
        for i, c in enumerate(self.terms):
            level = c.level_parameters()
            if level is None:
                return None
            out.update({f"{self.prefix(i)}{k}": v for k, v in level.items()})
        return out

    def _child_p(self, i: int, p: dict[str, Any]) -> dict[str, Any]:
        pre = self.prefix(i)
        return {k: p[pre + k] for k in self._names[i]}

    def _height(self, x, y, p, m):
        total = 0.0
        for i, c in enumerate(self.terms):
            total = total + c._height(x, y, self._child_p(i, p), m)
        return total

    def _grad_np(self, x, y, p):
        gx = np.zeros(np.broadcast(x, y).shape)
        gy = gx.copy()
        for i, c in enumerate(self.terms):
            a, b = c._grad_np(x, y, self._child_p(i, p))
            gx = gx + a
            gy = gy + b
        return gx, gy

    def _hess_np(self, x, y, p):
        hxx = np.zeros(np.broadcast(x, y).shape)
        hxy, hyy = hxx.copy(), hxx.copy()
        for i, c in enumerate(self.terms):
            a, b, d = c._hess_np(x, y, self._child_p(i, p))
            hxx, hxy, hyy = hxx + a, hxy + b, hyy + d
        return hxx, hxy, hyy

    def structure(self) -> dict:
        return {"type": "sum", "terms": [c.structure() for c in self.terms]}

    def to_spec(self) -> dict:
        return {"type": "sum", "terms": [c.to_spec() for c in self.terms]}


register_terrain(SumTerrain)

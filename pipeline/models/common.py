"""Pieces several model files share.

Not a model (``pipeline/models/__init__.py`` skips it); its source joins the
code_version of every model that imports it (``registry.helper_modules``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from dde.mechanics.system import SystemBuilder

TERRAIN_PREFIX = "terrain_"


def terrain_height(b: SystemBuilder, terrain, x: ca.SX, y: ca.SX | float = 0.0) -> ca.SX:
    """Height f(x, y) of ``terrain`` with its numbers declared as model parameters.

    Every terrain parameter becomes a parameter ``terrain_<name>`` of the compiled
    model, so one compiled model serves every amplitude, centre or width.
    """
    if terrain is None:
        return ca.SX(0)
    symbols = {}
    for name, value in terrain.parameters().items():
        symbols[name] = b.parameter(
            TERRAIN_PREFIX + name, value, "", f"terrain {name}", "terrain spec"
        )
    return terrain.height(x, y, symbols)


def terrain_surface(terrain, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Numeric height f and slopes (f_x, f_y) of ``terrain`` along a trajectory.

    ``x``, ``y``: arrays of one shape; the three results have that shape (zeros
    without a terrain). The scenes and figures use it with the terrain's own numbers.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if terrain is None:
        return np.zeros_like(x), np.zeros_like(x), np.zeros_like(x)
    from dde.terrain import gradient

    p = terrain.parameters()
    f = np.array(np.broadcast_to(np.asarray(terrain.height(x, y, p), dtype=float), x.shape))
    gx, gy = gradient(terrain, x, y, p)
    return f, gx, gy


def rotation_z(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def rotation_y(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def rotation_x(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def dubins_markers(params: dict) -> list[tuple[str, list[float]]]:
    """Labelled points where a planned Dubins path changes segment (the ``plan_*``
    parameters of ``sfeir_dubins`` / ``rough_dubins``), for the recording; empty without
    a plan."""
    from dde.paths import WORDS

    if "plan_x1" not in params or "plan_word" not in params:
        return []
    word = WORDS[int(params["plan_word"])]
    out = [(f"T{j} start: {word[j - 1]}", [params[f"plan_x{j}"], params[f"plan_y{j}"], 0.0])
           for j in (1, 2, 3)]
    out.append(("arrival", [params["plan_x4"], params["plan_y4"], 0.0]))
    return out

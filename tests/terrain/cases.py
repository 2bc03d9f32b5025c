"""Sample terrains and helpers shared by the terrain tests."""

from __future__ import annotations

import casadi as ca
import numpy as np

from dde.terrain import (
    gradient,
    hessian,
    symbolic_parameters,
    terrain_from_spec,
)

GAUSS = {"type": "gaussian", "center": [10.0, 0.5], "amplitude": 0.8, "sigma": [1.2, 0.7]}
STEP = {
    "type": "step",
    "z0": 0.1,
    "z1": 0.6,
    "direction": [1.0, 2.0],
    "position": 8.0,
    "width": 1.5,
}
SINE = {
    "type": "sinusoid",
    "amplitude": 0.2,
    "wavelength": 3.0,
    "direction": [1.0, -1.0],
    "phase": 0.4,
    "offset": 0.1,
}
# region where every sample terrain has structure (bump, step transition, waves)
X_RANGE = (7.0, 13.0)
Y_RANGE = (-2.0, 3.0)


def gaussian_grid(spec=GAUSS, x_extent=(5.0, 15.0), y_extent=(-4.0, 5.0), n=(81, 73)):
    """Heights of the gaussian ``spec`` on a grid, indexed [i, j] = (x_i, y_j)."""
    xs = np.linspace(*x_extent, n[0])
    ys = np.linspace(*y_extent, n[1])
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return terrain_from_spec(spec).height(X, Y)


def heightmap_spec(**extra):
    spec = {
        "type": "heightmap",
        "values": gaussian_grid().tolist(),
        "x_extent": [5.0, 15.0],
        "y_extent": [-4.0, 5.0],
        "offset": 0.05,
        "scale": 1.5,
    }
    spec.update(extra)
    return spec


SAMPLE_SPECS = {
    "flat": {"type": "flat", "z0": 0.3},
    "gaussian": GAUSS,
    "step": STEP,
    "sinusoid": SINE,
    "sum": {"type": "sum", "terms": [GAUSS, STEP, SINE]},
    "heightmap": heightmap_spec(),
    "random_bumps": {"type": "random_bumps", "seed": 4, "count": 6, "x": [-2.0, 12.0],
                     "y": [-3.0, 3.0], "amplitude": [-0.3, 0.5], "sigma": [0.5, 1.5]},
}


def random_points(n=25, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(*X_RANGE, n), rng.uniform(*Y_RANGE, n)


def compiled(terrain, sym=None):
    """Function(x, y, pvec) -> (h, grad, hess) built from the symbolic path."""
    Sym = sym or (ca.MX if terrain.requires_mx else ca.SX)
    x, y = Sym.sym("x"), Sym.sym("y")
    p, pvec, names = symbolic_parameters(terrain, Sym)
    h = terrain.height(x, y, p)
    g = gradient(terrain, x, y, p)
    H = hessian(terrain, x, y, p)
    return ca.Function("terrain", [x, y, pvec], [h, g, H], ["x", "y", "p"], ["h", "g", "H"])

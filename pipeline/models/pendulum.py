"""Planar pendulum in Cartesian coordinates q = (x, y) (thesis 2.22–2.24).

T = ½ m (ẋ² + ẏ²), U = m g y, holonomic rod constraint x² + y² − l² = 0.
Generalized inputs τ_x, τ_y. The thesis gives no numbers: m = 1 kg, l = 1 m,
g = 9.81 m/s² are assumed. An optional viscous damping c (default 0) adds
D = ½ c (ẋ² + ẏ²).
"""

from __future__ import annotations

import sys

import casadi as ca
import numpy as np

from dde.mechanics.system import MechanicalSystem, SystemBuilder
from dde.models.registry import ModelEntry, register


def build(terrain=None) -> MechanicalSystem:
    b = SystemBuilder("pendulum", __doc__.splitlines()[0], "2.22–2.24")
    x, y = b.coordinate("x", "m"), b.coordinate("y", "m")
    m = b.parameter("m", 1.0, "kg", "bob mass", "assumed: thesis gives none", positive=True)
    g = b.parameter("g", 9.81, "m/s^2", "gravity", "thesis 4.1 value", positive=True)
    length = b.parameter("l", 1.0, "m", "rod length", "assumed: thesis gives none", positive=True)
    c = b.parameter("c", 0.0, "N·s/m", "viscous damping", "assumed: 0 (thesis undamped)")
    pos = ca.vertcat(x, y)
    b.point_mass(m, pos, label="bob")
    b.potential(m * g * y)
    b.dissipation(0.5 * c * (b.velocity("x") ** 2 + b.velocity("y") ** 2))
    b.holonomic("rod", x**2 + y**2 - length**2, "rod length (2.23)", unit="m²")
    b.input("x")
    b.input("y")
    return b.build()


def scene(traj, params, terrain=None):
    from dde.models.scene import Points, Scene, Segments

    x, y = traj.column("x"), traj.column("y")
    bob = np.stack([x, np.zeros_like(x), y], axis=1)
    rod = np.stack([np.zeros_like(bob), bob], axis=1)[:, None, :, :]
    return Scene(
        t=traj.t,
        points=[Points("robot/bob", bob[:, None, :], 0.05)],
        segments=[Segments("robot/rod", rod)],
        actual_path=bob,
    )


def initial(params: dict) -> dict:
    """Hanging at rest below the pivot, (x, y) = (0, −l): on the rod constraint (at the
    pivot, (0, 0), its gradient vanishes and no state can be made consistent)."""
    return {"x": 0.0, "y": -float(params["l"])}


ENTRY = register(
    ModelEntry(
        name="pendulum",
        build=build,
        description="planar pendulum, Cartesian coordinates, holonomic rod constraint",
        equations="2.22–2.24, 2.46–2.52, 3.18–3.20",
        default_formulation="lambda_dot",
        default_gains={"alpha": 5.0, "beta": 5.0, "gamma": 5.0, "sigma": 5.0},
        scene=scene,
        initial=initial,
        module=sys.modules[__name__],
    )
)

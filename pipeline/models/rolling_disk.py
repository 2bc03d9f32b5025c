"""Vertical disk rolling without slipping on a plane, q = (x, y, θ, φ) (thesis 2.25–2.28).

T = ½ m (ẋ² + ẏ²) + ½ J_θ θ̇² + ½ J_φ φ̇², no potential. Nonholonomic
constraints ẋ − r cos θ φ̇ = 0 and ẏ − r sin θ φ̇ = 0 as in 2.6/2.26.

Erratum (docs/errata.md): equations 2.28, 2.53, 3.21 and 3.22 swap
sin and cos relative to 2.6/2.26; the printed version makes the disk roll
sideways. The physically correct ẋ = r cos θ φ̇, ẏ = r sin θ φ̇ is implemented.
The thesis gives no numbers: m = 1 kg, r = 1 m and the inertias of a uniform
thin disk, J_φ = ½ m r², J_θ = ¼ m r², are assumed. Inputs τ_θ and τ_φ (the
drift study drives the disk with a small torque).
"""

from __future__ import annotations

import sys

import casadi as ca
import numpy as np

from dde.mechanics.system import MechanicalSystem, SystemBuilder
from dde.models.registry import ModelEntry, register


def build(terrain=None) -> MechanicalSystem:
    b = SystemBuilder("rolling_disk", __doc__.splitlines()[0], "2.25–2.28")
    x, y = b.coordinate("x", "m"), b.coordinate("y", "m")
    theta, _phi = b.coordinate("theta", "rad"), b.coordinate("phi", "rad")
    m = b.parameter("m", 1.0, "kg", "disk mass", "assumed: thesis gives none", positive=True)
    r = b.parameter("r", 1.0, "m", "disk radius", "assumed: thesis gives none", positive=True)
    J_theta = b.parameter(
        "J_theta", 0.25, "kg·m^2", "inertia about the vertical",
        "assumed: uniform thin disk, m r²/4", positive=True,
    )
    J_phi = b.parameter(
        "J_phi", 0.5, "kg·m^2", "inertia about the axle",
        "assumed: uniform thin disk, m r²/2", positive=True,
    )
    xd, yd, thd, phd = (b.velocity(c) for c in ("x", "y", "theta", "phi"))
    b.point_mass(m, ca.vertcat(x, y), label="center")
    b.kinetic(0.5 * J_theta * thd**2 + 0.5 * J_phi * phd**2)
    b.nonholonomic("roll_x", xd - r * ca.cos(theta) * phd, "no slip along x (2.26)")
    b.nonholonomic("roll_y", yd - r * ca.sin(theta) * phd, "no slip along y (2.26)")
    b.input("theta")
    b.input("phi")
    return b.build()


def scene(traj, params, terrain=None):
    from dde.models.scene import Ring, Scene

    r = params["r"]
    x, y, th, ph = (traj.column(c) for c in ("x", "y", "theta", "phi"))
    center = np.stack([x, y, np.full_like(x, r)], axis=1)
    axis = np.stack([-np.sin(th), np.cos(th), np.zeros_like(th)], axis=1)
    return Scene(
        t=traj.t,
        rings=[Ring("robot/disk", center, axis, np.full_like(x, r), ph)],
        actual_path=np.stack([x, y, np.zeros_like(x)], axis=1),
    )


ENTRY = register(
    ModelEntry(
        name="rolling_disk",
        build=build,
        description="vertical disk rolling without slip on a plane (nonholonomic)",
        equations="2.25–2.28, 2.53–2.57, 3.21–3.23",
        default_formulation="lambda_dot",
        default_gains={"alpha": 5.0, "beta": 5.0, "gamma": 5.0, "sigma": 5.0},
        scene=scene,
        module=sys.modules[__name__],
    )
)

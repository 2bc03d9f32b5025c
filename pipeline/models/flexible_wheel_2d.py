"""Two-dimensional flexible wheel on terrain f(x), q = (x, θ, r) (thesis 4.1–4.16).

Contact point (x, f(x)), contact angle ε = arctan f'(x) (4.1), centre
P_c = (x, f) + r(−sin ε, cos ε) (4.3), six rim points of mass m/6 at
P_c + r(cos(θ + iπ/3), −sin(θ + iπ/3)) (4.4). T = ½ (m/6) Σ vᵢ·vᵢ,
U = ½ k (r − r0)² + m g y_c (4.5), D = ½ μ ṙ² (4.9), no-slip constraint
ẋ − r θ̇ cos ε = 0 (4.6), input τ_θ (the PD law 4.16 is a controller).

Departures from the printed text (docs/errata.md):
- damping: the thesis writes μ = −10 with −∂D/∂q̇; that is ordinary positive
  damping, implemented as +∂D/∂q̇ with μ = +10 N·s/m;
- 4.14–4.15 are garbled; the stabilized constraint is derived from 4.6 by
  Ṅ + γN = 0 by the engine;
- 4.6 is not the material no-slip condition on curved ground (which is
  ẋ = r cos ε (θ̇ + ε̇)); 4.6 is the default and ``material_no_slip = 1`` blends in
  the ε̇ term: N = ẋ − r cos ε (θ̇ + s ε̇) with s = material_no_slip ∈ [0, 1].
On flat ground the derived equations are exactly 4.10–4.12 (including 2m r̈).
"""

from __future__ import annotations

import sys

import casadi as ca
import numpy as np

from dde.mechanics.system import MechanicalSystem, SystemBuilder
from dde.models.common import terrain_height, terrain_surface
from dde.models.registry import ModelEntry, register


def build(terrain=None) -> MechanicalSystem:
    b = SystemBuilder("flexible_wheel_2d", __doc__.splitlines()[0], "4.1–4.16")
    x = b.coordinate("x", "m", "contact point abscissa")
    theta = b.coordinate("theta", "rad", "rolling angle")
    r = b.coordinate("r", "m", "wheel radius")
    m = b.parameter("m", 1.0, "kg", "wheel mass", "thesis 4.1", positive=True)
    r0 = b.parameter("r0", 1.0, "m", "natural radius l0", "thesis 4.1", positive=True)
    k = b.parameter("k", 100.0, "N/m", "total radial stiffness k_tot", "thesis 4.1", positive=True)
    g = b.parameter("g", 9.81, "m/s^2", "gravity", "thesis 4.1", positive=True)
    mu = b.parameter("mu", 10.0, "N·s/m", "radial damping", "thesis 4.1 (sign erratum: +10)")
    s_mat = b.parameter(
        "material_no_slip", 0.0, "-", "0: constraint 4.6 as printed, 1: material no-slip",
        "option (docs/errata.md, Section 4.1)",
    )
    f = terrain_height(b, terrain, x, 0.0)
    eps = ca.atan(ca.jacobian(f, x))
    contact = ca.vertcat(x, f)
    center = contact + r * ca.vertcat(-ca.sin(eps), ca.cos(eps))
    b.point("contact", contact)
    b.point("center", center)
    for i in range(6):
        a = theta + i * ca.pi / 3
        b.point_mass(m / 6, center + r * ca.vertcat(ca.cos(a), -ca.sin(a)), label=f"rim_{i}")
    b.potential(0.5 * k * (r - r0) ** 2 + m * g * center[1])
    b.dissipation(0.5 * mu * b.velocity("r") ** 2)
    eps_dot = b.time_derivative(eps)
    b.nonholonomic(
        "no_slip",
        b.velocity("x") - r * ca.cos(eps) * (b.velocity("theta") + s_mat * eps_dot),
        "no slip along the ground (4.6)",
    )
    b.input("theta")
    return b.build()


def scene(traj, params, terrain=None):
    from dde.models.scene import Arrows, Ring, Scene

    x, th, r = traj.column("x"), traj.column("theta"), traj.column("r")
    f, fp, _ = terrain_surface(terrain, x, np.zeros_like(x))
    eps = np.arctan(fp)
    cx, cz = x - r * np.sin(eps), f + r * np.cos(eps)
    center = np.stack([cx, np.zeros_like(x), cz], axis=1)
    axis = np.tile([0.0, 1.0, 0.0], (len(x), 1))
    contact = np.stack([x, np.zeros_like(x), f], axis=1)
    normal = np.stack([-np.sin(eps), np.zeros_like(eps), np.cos(eps)], axis=1)
    out = Scene(
        t=traj.t,
        # spoke angle θ + π/2 (dde.models.scene): the Ring's spoke at 0 points up and turns
        # from +z towards +x about the axle +y; rim point 0 (4.4) starts along +x
        # the six rim points of 4.4 sit at the spoke + kπ/3: fixed in the wheel's frame
        rings=[Ring("robot/wheel", center, axis, r, th + np.pi / 2, rim_points=6)],
        arrows=[Arrows("robot/contacts/normals", contact[:, None, :],
                       (0.5 * r[:, None] * normal)[:, None, :])],
        actual_path=contact,
    )
    if terrain is not None:
        from dde.terrain import mesh

        out.terrain_mesh = mesh(terrain, (x.min() - 2, x.max() + 2), (-1.0, 1.0), (120, 2))
    return out


def initial(params: dict) -> dict:
    """Static radius of 4.12 on flat ground, r(0) = r0 − m g / k (thesis 4.2)."""
    return {"r": params["r0"] - params["m"] * params["g"] / params["k"]}


def metrics(traj, params) -> dict:
    r = traj.column("r")
    return {"r_min": float(r.min()), "r_max": float(r.max()), "r_final": float(r[-1]),
            "r_static": params["r0"] - params["m"] * params["g"] / params["k"]}


ENTRY = register(
    ModelEntry(
        name="flexible_wheel_2d",
        build=build,
        description="2D six-point flexible wheel with spring-damper radius on terrain f(x)",
        equations="4.1–4.18",
        uses_terrain=True,
        default_formulation="lambda_dot",
        default_gains={"alpha": 1.0, "beta": 1.0, "gamma": 1.0},
        scene=scene,
        initial=initial,
        metrics=metrics,
        module=sys.modules[__name__],
    )
)

"""Three-dimensional flexible disk on terrain f(x, y), q = (x, y, θ, φ, r) (thesis 4.19–4.32).

The disk stands upright (inclination β = 0 at all times, Section 4.2); (x, y) is
the contact point, θ the heading about z, φ the rolling angle about the axle and
r the varying radius. Contact point P_contact = (x, y, f(x, y)) (4.21), contact
angle ε = arctan(∇f · (cos θ, sin θ)) (4.20), centre

    P_center = P_contact + R_z(θ) R_y(−ε − π/2) (r, 0, 0)
             = P_contact + r (−sin ε cos θ, −sin ε sin θ, cos ε)          (4.22)

and six rim points of mass m/6, P_i = P_center + R_z(θ) R_y(φ + iπ/3) (r, 0, 0)
(4.23). T = ½ (m/6) Σ vᵢ·vᵢ, U = m g z_center + ½ k (r − r_i)² (4.24),
D = ½ μ ṙ² (4.29), no-slip constraints (4.25–4.26)

    ẋ − r φ̇ cos θ cos ε = 0,      ẏ − r φ̇ sin θ cos ε = 0,

stabilized by the formulation (Ṅ + γN = 0, 4.31–4.32; ``lambda_dot`` is the
thesis' method). Input τ_φ on φ (the thesis keeps "the rotational velocity φ̇
constant": a PD law on φ with φ_d = ω t does that, see the experiments).

With the six symmetric rim points the kinetic energy is exactly
T = ½ m |v_center|² + ½ m ṙ² + ½ m r² φ̇² + ¼ m r² θ̇² (a ring: J_φ = m r²,
J_θ = m r²/2). On a terrain symmetric in y with θ = y = 0 the motion stays in
the plane y = 0 and the model is the 2D wheel of Section 4.1 (``flexible_wheel_2d``
with its θ equal to φ here), as the thesis says after Fig. 4.7.

Departures from the printed equations (docs/errata.md):
- 4.22 sign check: with the right-handed R_y(a) = [[cos a, 0, sin a], [0, 1, 0],
  [−sin a, 0, cos a]] the printed rotation R_y(−ε − π/2) gives the centre ABOVE
  the ground, at distance r from the contact point along the normal of the
  terrain curve inside the (vertical) wheel plane: (−sin ε e_f + cos ε ẑ) with
  e_f = (cos θ, sin θ, 0). It is implemented as printed. (With the left-handed
  R_y some texts use, the same expression puts the centre below the ground.)
  On curved terrain this in-plane normal is not the surface normal unless the
  terrain's lateral slope ∇f·e_n vanishes: the upright disk (β = 0) touches the
  surface along the terrain curve in its own plane, as the thesis intends.
- damping: the thesis writes μ = −10 N·s/m with −∂D/∂q̇ (4.30); that is ordinary
  positive damping, implemented as +∂D/∂q̇ with μ = +10 N·s/m;
- 4.30 writes the constraint forces as −f_c with f_c of 4.28; the engine uses
  +Aᵀλ. Only the sign of the multiplier differs (the motion is the same);
- 4.25–4.26 are not the material no-slip condition on curved ground: the rim
  material point at the contact has velocity ċ − r (φ̇ + ε̇) t_f with the in-plane
  tangent t_f = cos ε e_f + sin ε ẑ, so rolling without slip is
  ẋ = r cos ε cos θ (φ̇ + ε̇), ẏ = r cos ε sin θ (φ̇ + ε̇) (the θ̇ terms cancel,
  and the vertical component then holds by itself). As for the 2D wheel the
  printed 4.25–4.26 are the default; ``material_no_slip = s`` ∈ [0, 1] blends in
  the ε̇ term: N = (ẋ, ẏ) − r cos ε (φ̇ + s ε̇) (cos θ, sin θ);
- the thesis gives no control law for Section 4.2 and starts from rest, yet its
  plots show forward motion at constant φ̇: the experiments use the PD law 4.16
  of Section 4.1 on φ with φ_d = 0.5 t (4.17), kp = 100, kd = 10 (assumed, the
  2D values, so that the 3D and 2D runs are comparable, as the thesis compares
  them);
- the natural radius is called r_i in 4.24 and r0 in 4.35; one parameter ``r_i``;
- 4.34 (m g sin ε = m a) is the static force balance along the slope (what the
  contact of a held disk supplies); a released disk of this model, all its mass on
  the rim (J = m r²), rolls down at g sin ε / 2 (fig-4.10 experiments);
- Fig. 4.8's step is not specified: a tanh step at x = 10, width 1 m is assumed
  (experiments/fig-4.8-disk3d-step.yaml).
The mass matrix is singular where the terrain's concave curvature radius in the
wheel plane equals r (the centre then sits at the centre of curvature and a
contact shift moves no mass); the engine solves the KKT system and never
inverts M, and the thesis' terrains stay far from that (r κ < 0.7).
"""

from __future__ import annotations

import sys

import casadi as ca
import numpy as np

from dde.mechanics.system import MechanicalSystem, SystemBuilder
from dde.models.common import rotation_y, rotation_z, terrain_height, terrain_surface
from dde.models.registry import ModelEntry, register

N_RIM = 6  # rim points of mass m/6 (4.23)


def build(terrain=None) -> MechanicalSystem:
    b = SystemBuilder("flexible_disk_3d", __doc__.splitlines()[0], "4.19–4.32")
    x = b.coordinate("x", "m", "contact point x")
    y = b.coordinate("y", "m", "contact point y")
    theta = b.coordinate("theta", "rad", "heading about z")
    phi = b.coordinate("phi", "rad", "rolling angle about the axle")
    r = b.coordinate("r", "m", "disk radius")
    m = b.parameter("m", 1.0, "kg", "disk mass (six rim points of m/6)", "thesis 4.2",
                    positive=True)
    r_i = b.parameter("r_i", 1.0, "m", "natural radius r_i (r0 of 4.35)", "thesis 4.2",
                      positive=True)
    k = b.parameter("k", 100.0, "N/m", "radial stiffness", "thesis 4.2", positive=True)
    g = b.parameter("g", 9.81, "m/s^2", "gravity", "thesis 4.2", positive=True)
    mu = b.parameter("mu", 10.0, "N·s/m", "radial damping", "thesis 4.2 (sign erratum: +10)")
    s_mat = b.parameter(
        "material_no_slip", 0.0, "-", "0: constraints 4.25-4.26 as printed, 1: material no-slip",
        "option (errata: 4.25-4.26 omit the ε̇ term)",
    )
    f = terrain_height(b, terrain, x, y)
    grad = ca.jacobian(f, ca.vertcat(x, y))
    eps = ca.atan(grad[0] * ca.cos(theta) + grad[1] * ca.sin(theta))  # 4.20
    contact = ca.vertcat(x, y, f)  # 4.21
    Rz = rotation_z(theta)
    center = contact + Rz @ rotation_y(-eps - ca.pi / 2) @ ca.vertcat(r, 0, 0)  # 4.22
    b.point("contact", contact)
    b.point("center", center)
    for i in range(N_RIM):
        rim = center + Rz @ rotation_y(phi + i * ca.pi / 3) @ ca.vertcat(r, 0, 0)  # 4.23
        b.point_mass(m / N_RIM, rim, label=f"rim_{i}")
    b.potential(m * g * center[2] + 0.5 * k * (r - r_i) ** 2)  # 4.24
    b.dissipation(0.5 * mu * b.velocity("r") ** 2)  # 4.29, μ > 0
    roll = b.velocity("phi") + s_mat * b.time_derivative(eps)
    b.nonholonomic("no_slip_x", b.velocity("x") - r * roll * ca.cos(theta) * ca.cos(eps),
                   "no forward slip, x component (4.25)")
    b.nonholonomic("no_slip_y", b.velocity("y") - r * roll * ca.sin(theta) * ca.cos(eps),
                   "no forward slip / lateral skid, y component (4.26)")
    b.input("phi")
    return b.build()


# --------------------------------------------------------------------------- numeric geometry
def geometry(terrain, x, y, theta, r):
    """Numeric contact height, contact angle ε (4.20) and centre (4.22) along a trajectory.

    Returns ``(f, eps, center)`` with ``center`` of shape (n, 3). Figures and the
    scene use it; it mirrors the symbolic expressions of :func:`build`.
    """
    x, y, theta, r = (np.asarray(v, dtype=float) for v in (x, y, theta, r))
    f, gx, gy = terrain_surface(terrain, x, y)
    eps = np.arctan(gx * np.cos(theta) + gy * np.sin(theta))
    center = np.stack([x - r * np.sin(eps) * np.cos(theta),
                       y - r * np.sin(eps) * np.sin(theta),
                       f + r * np.cos(eps)], axis=1)
    return f, eps, center


def scene(traj, params, terrain=None):
    from dde.models.scene import Arrows, Ring, Scene

    x, y, th, ph, r = (traj.column(c) for c in ("x", "y", "theta", "phi", "r"))
    f, _eps, center = geometry(terrain, x, y, th, r)
    axis = np.stack([-np.sin(th), np.cos(th), np.zeros_like(th)], axis=1)  # axle e_n (β = 0)
    contact = np.stack([x, y, f], axis=1)
    out = Scene(
        t=traj.t,
        # spoke angle φ + π/2: the Ring's spoke at 0 points up; rim point 0 starts along e_f
        # rim point i at φ + iπ/3 is the spoke (φ + π/2 from up) + iπ/3: fixed in the frame
        rings=[Ring("robot/disk", center, axis, r, ph + np.pi / 2, rim_points=N_RIM)],
        # the contact normal in the disk's plane: from the contact point to the centre
        arrows=[Arrows("robot/contacts/normals", contact[:, None, :],
                       (0.5 * (center - contact))[:, None, :])],
        actual_path=contact,
    )
    if terrain is not None:
        from dde.terrain import mesh

        out.terrain_mesh = mesh(terrain, (min(x.min(), 0.0) - 2, x.max() + 2),
                                (y.min() - 3.0, y.max() + 3.0), (64, 16))
    return out


def static_radius(params: dict, eps: float = 0.0) -> float:
    """Quasi-static radius on a slope ε, r = r_i − m g cos ε / k (4.35)."""
    return float(params["r_i"] - params["m"] * params["g"] * np.cos(eps) / params["k"])


def initial(params: dict) -> dict:
    """r(0) = r_i − m g / k, all else zero (thesis 4.2)."""
    return {"r": static_radius(params)}


def metrics(traj, params) -> dict:
    r = traj.column("r")
    return {"r_min": float(r.min()), "r_max": float(r.max()), "r_final": float(r[-1]),
            "r_static": static_radius(params),
            "x_final": float(traj.column("x")[-1])}


ENTRY = register(
    ModelEntry(
        name="flexible_disk_3d",
        build=build,
        description="3D upright six-point flexible disk, spring-damper radius, terrain f(x, y)",
        equations="4.19–4.35",
        uses_terrain=True,
        default_formulation="lambda_dot",
        default_gains={"alpha": 1.0, "beta": 1.0, "gamma": 1.0},
        scene=scene,
        initial=initial,
        metrics=metrics,
        module=sys.modules[__name__],
    )
)

"""Sfeir's single-actuator vehicle on flat terrain, q = (x, y, θ, β, r, φ, d, α) (thesis 5.1–5.18).

Two spring-damper wheels of radii r_r, r_l on a common axle of half length L; a
disk (the only actuator) slides along the axle (offset d, positive to the left)
and spins relative to the body (angle α). (x, y) is the body centre over the
ground, θ the heading, β the inclination of the axle, r = (r_r + r_l)/2 the
nominal radius and φ the rolling angle of the body frame (5.1). By 5.2

    r_r = r + L tan β,      r_l = r − L tan β.

Axle direction e_a = cos β d_l − sin β ẑ with d_f = (cos θ, sin θ, 0) and
d_l = (cos(θ + π/2), sin(θ + π/2), 0) (5.11), body centre
P_b = (x, y, r cos β) and disk centre P_d = P_b + d e_a (5.3). The wheel centres
are P_b ∓ L e_a (right, left): with the wheels perpendicular to the axle and
touching the ground at their lowest points, their heights r_r cos β and
r_l cos β are exactly 5.2 and 5.3.

    T = ½ m_b V_b·V_b + ½ J_b1 (θ̇² + β̇²) + ½ J_b2 φ̇²                       (5.5)
      + ½ m_d V_d·V_d + ½ J_d1 (θ̇² + β̇²) + ½ J_d2 (φ̇ + α̇)²              (5.6, erratum)
    U = m_b g z_b + m_d g z_d + ½ k (r_r − r_i)² + ½ k (r_l − r_i)²           (5.7)
    D = ½ μ (ṙ_r² + ṙ_l²)                                                    (5.15)

Constraints: no forward slip of each wheel centre, C_1 = V_wr·d_f − r_r φ̇,
C_2 = V_wl·d_f − r_l φ̇, and the averaged no-skid C_3 = ½(V_wr + V_wl)·d_l
(5.8–5.10), with the wheel-centre velocities V_w derived by the engine from the
positions; they are combined as in 5.12 into ((C_1 + C_2)/2, C_3,
(C_1 − C_2) cos β / (2L)). Inputs τ_d and τ_α (5.16); the law 5.18 is a
controller (``pd``, or ``sfeir_dubins`` for the Dubins schedule of 5.1.2).

Departures from the printed text (docs/errata.md):
- 5.6: the disk spin energy is ½ J_d2 (φ̇ + α̇)², as in 5.26 (the disk turns by
  φ + α); with the printed ½ J_d2 (φ̇² + α̇²) the disk is decoupled from the body
  and the vehicle never moves;
- 5.12, third row: it is θ̇ cos²β − φ̇ sin β (derived here from 5.8–5.10, never
  typed in); the printed + sign would make the vehicle turn away from the loaded
  side; 5.13–5.14 put the φ entries in the β row (the engine forms A = ∂N/∂q̇);
- 5.11: d_l = (cos(θ + π/2), sin(θ + π/2), 0); 5.15: the second β̇² is β̇;
- damping: the thesis writes μ = −12 with −∂D/∂q̇; that is ordinary positive
  damping, implemented as +∂D/∂q̇ with μ = +12 N·s/m.
Assumed values (the thesis gives none): half axle length L = 0.675 m (see below), gravity
9.81 m/s², the disk a uniform disk of radius 0.1 m (J_d2 = ½ m_d R², J_d1 = ¼ m_d R²),
the body two thin hoops of mass m_b/2 and radius r_i at ±L (J_b2 = m_b r_i²,
J_b1 = m_b (r_i²/2 + L²)). The rotational terms are those printed in 5.5–5.6
(constant inertias, no gyroscopic coupling of the spinning disk with θ̇ and β̇).
L sets how far the disk must move for a given turning radius, and the speed gain in
a turn grows with d/ρ (about 1/(1 − (m_d/M) d/ρ), the disk riding on the inner,
slower side of the turn); 0.675 m gives nearly the thesis' corrected arc time
(21.95 s against 22.13 s) for the 1.8 m turns its durations imply. With L = r_i = 0.25 m the gain
would be 3.5 %, not 38 %.
With Table 5.1 values the wheels are compressed by a third at rest
(r = r_i − (m_b + m_d) g / 2k ≈ 0.1666 m) and a centred disk is unstable without
the d controller (tilting lowers the disk: ∂²U/∂d² < 0 along the static β(d)).
"""

from __future__ import annotations

import sys

import casadi as ca
import numpy as np

from dde.mechanics.system import MechanicalSystem, SystemBuilder
from dde.models.registry import ModelEntry, register

COORDS = ("x", "y", "theta", "beta", "r", "phi", "d", "alpha")

# Table 5.1 and the assumed geometry; inertias follow from them (see the docstring).
M_B, M_D, R_I, R_DISK, L_HALF = 1.0, 16.0, 0.25, 0.1, 0.675


def _geometry(q, L):
    """Directions, centres and wheel radii (5.2, 5.3, 5.11) of a state, symbolic."""
    x, y, theta, beta, r, _phi, d, _alpha = (q[i] for i in range(8))
    c, s = ca.cos(theta), ca.sin(theta)
    e_f = ca.vertcat(c, s, 0)  # d_f of 5.11
    e_l = ca.vertcat(ca.cos(theta + ca.pi / 2), ca.sin(theta + ca.pi / 2), 0)  # d_l (erratum)
    e_a = ca.cos(beta) * e_l - ca.sin(beta) * ca.vertcat(0, 0, 1)  # the inclined axle
    p_b = ca.vertcat(x, y, r * ca.cos(beta))  # 5.3
    p_d = p_b + d * e_a  # 5.3
    r_r = r + L * ca.tan(beta)  # 5.2
    r_l = r - L * ca.tan(beta)
    return {"e_f": e_f, "e_l": e_l, "e_a": e_a, "p_b": p_b, "p_d": p_d,
            "p_wr": p_b - L * e_a, "p_wl": p_b + L * e_a, "r_r": r_r, "r_l": r_l}


def build(terrain=None) -> MechanicalSystem:
    b = SystemBuilder("sfeir_flat", __doc__.splitlines()[0], "5.1–5.18")
    units = {"x": "m", "y": "m", "theta": "rad", "beta": "rad", "r": "m", "phi": "rad",
             "d": "m", "alpha": "rad"}
    descr = {"x": "body centre x", "y": "body centre y", "theta": "heading",
             "beta": "axle inclination (tan β = (r_r − r_l)/2L)",
             "r": "nominal wheel radius (r_r + r_l)/2", "phi": "rolling angle of the body frame",
             "d": "disk offset along the axle, + to the left",
             "alpha": "disk rotation relative to the body"}
    q = ca.vertcat(*[b.coordinate(c, units[c], descr[c]) for c in COORDS])
    m_b = b.parameter("m_b", M_B, "kg", "body mass", "thesis Table 5.1", positive=True)
    m_d = b.parameter("m_d", M_D, "kg", "disk mass", "thesis Table 5.1", positive=True)
    r_i = b.parameter("r_i", R_I, "m", "natural (initial) wheel radius", "thesis Table 5.1",
                      positive=True)
    k = b.parameter("k", 1000.0, "N/m", "wheel radial stiffness", "thesis Table 5.1",
                    positive=True)
    mu = b.parameter("mu", 12.0, "N·s/m", "wheel radial damping",
                     "thesis Table 5.1 (sign erratum: printed −12, +12 with +∂D/∂q̇)",
                     positive=True)
    g = b.parameter("g", 9.81, "m/s^2", "gravity", "assumed: standard gravity (as in Ch. 4)",
                    positive=True)
    L = b.parameter("L", L_HALF, "m", "half axle length (wheel centre to body centre)",
                    "assumed: thesis gives none; 0.675 m makes the speed gain in the "
                    "Table 5.2 turns (ρ ≈ 1.8 m) that of the thesis' corrected T_c "
                    "(docs/errata.md)",
                    positive=True)
    J_b1 = b.parameter("J_b1", M_B * (R_I**2 / 2 + L_HALF**2), "kg·m^2",
                       "body inertia in θ and β",
                       "assumed: two thin hoops m_b/2, radius r_i, at ±L: m_b (r_i²/2 + L²)",
                       positive=True)
    J_b2 = b.parameter("J_b2", M_B * R_I**2, "kg·m^2", "body inertia in φ (about the axle)",
                       "assumed: two thin hoops m_b/2 of radius r_i: m_b r_i²", positive=True)
    J_d1 = b.parameter("J_d1", M_D * R_DISK**2 / 4, "kg·m^2", "disk inertia in θ and β",
                       "assumed: uniform disk, Table 5.1 radius 0.1 m: m_d R²/4", positive=True)
    J_d2 = b.parameter("J_d2", M_D * R_DISK**2 / 2, "kg·m^2", "disk inertia in α and φ",
                       "assumed: uniform disk, Table 5.1 radius 0.1 m: m_d R²/2", positive=True)
    b.parameter("R_disk", R_DISK, "m", "disk radius (drawing; sets the J_d defaults)",
                "thesis Table 5.1", positive=True)
    s_spin = b.parameter(
        "spin_coupling", 1.0, "-",
        "1: disk spin energy ½J_d2(φ̇ + α̇)² (erratum), 0: as printed ½J_d2(φ̇² + α̇²)",
        "option (erratum 5.6; 0 reproduces the printed, decoupled energy)",
    )

    G = _geometry(q, L)
    vel = {c: b.velocity(c) for c in COORDS}
    b.point_mass(m_b, G["p_b"], label="body")  # ½ m_b V_b·V_b (5.4–5.5)
    b.point_mass(m_d, G["p_d"], label="disk")  # ½ m_d V_d·V_d (5.4, 5.6)
    b.kinetic(0.5 * J_b1 * (vel["theta"] ** 2 + vel["beta"] ** 2) + 0.5 * J_b2 * vel["phi"] ** 2)
    b.kinetic(0.5 * J_d1 * (vel["theta"] ** 2 + vel["beta"] ** 2)  # erratum: (φ̇ + α̇)²
              + 0.5 * J_d2 * (vel["phi"] ** 2 + vel["alpha"] ** 2
                              + 2 * s_spin * vel["phi"] * vel["alpha"]))
    r_r, r_l = G["r_r"], G["r_l"]
    b.potential(m_b * g * G["p_b"][2] + m_d * g * G["p_d"][2]
                + 0.5 * k * (r_r - r_i) ** 2 + 0.5 * k * (r_l - r_i) ** 2)  # 5.7
    b.dissipation(0.5 * mu * (b.time_derivative(r_r) ** 2 + b.time_derivative(r_l) ** 2))  # 5.15
    b.point("wheel_right", G["p_wr"])
    b.point("wheel_left", G["p_wl"])

    v_wr, v_wl = b.time_derivative(G["p_wr"]), b.time_derivative(G["p_wl"])
    c1 = ca.dot(v_wr, G["e_f"]) - r_r * vel["phi"]  # 5.8
    c2 = ca.dot(v_wl, G["e_f"]) - r_l * vel["phi"]  # 5.9
    c3 = ca.dot(0.5 * (v_wr + v_wl), G["e_l"])  # 5.10
    b.nonholonomic("roll", (c1 + c2) / 2, "mean no forward slip (5.12, row 1)")
    b.nonholonomic("no_skid", c3, "averaged no lateral skid (5.12, row 2)")
    b.nonholonomic("yaw", (c1 - c2) / (2 * L) * ca.cos(q[3]),
                   "differential rolling, θ̇ cos²β − φ̇ sin β (5.12 row 3, sign erratum)",
                   unit="rad/s")
    b.input("d")
    b.input("alpha")
    return b.build()


# --------------------------------------------------------------------------- numeric helpers
def _p(params: dict, name: str) -> float:
    defaults = {"m_b": M_B, "m_d": M_D, "r_i": R_I, "k": 1000.0, "mu": 12.0, "g": 9.81,
                "L": L_HALF, "R_disk": R_DISK}
    return float(params.get(name, defaults.get(name, 0.0)))


def wheel_radii(beta, r, params: dict):
    """r_r, r_l of 5.2 (numeric)."""
    L = _p(params, "L")
    return r + L * np.tan(beta), r - L * np.tan(beta)


def static_radius(params: dict) -> float:
    """Nominal radius at rest with a centred disk: r_i − (m_b + m_d) g / 2k (5.7 balance)."""
    w = (_p(params, "m_b") + _p(params, "m_d")) * _p(params, "g")
    return _p(params, "r_i") - w / (2 * _p(params, "k"))


def static_state(params: dict, d_desired: float = 0.0, kp_d: float | None = None) -> dict:
    """Rest state (β, r, d) under gravity, springs and, optionally, τ_d = kp_d (d_d − d).

    Solves ∂U/∂β = ∂U/∂r = 0 and ∂U/∂d = τ_d (with ``kp_d`` None, d = d_desired is
    held exactly) by Newton's method on the engine's own potential.
    """
    system = _cached_system()
    s = system
    pv = s.parameter_vector({k: v for k, v in params.items() if k in s.parameter_names})
    grad = ca.gradient(s.potential, s.q)
    i_b, i_r, i_d = (COORDS.index(c) for c in ("beta", "r", "d"))
    z = ca.vertcat(s.q[i_b], s.q[i_r], s.q[i_d])
    if kp_d is None:
        res = ca.vertcat(grad[i_b], grad[i_r], s.q[i_d] - d_desired)
    else:
        res = ca.vertcat(grad[i_b], grad[i_r], grad[i_d] - kp_d * (d_desired - s.q[i_d]))
    jac = ca.jacobian(res, z)
    f = ca.Function("static", [s.q, s.p], [res, jac])
    qv = np.zeros(8)
    qv[i_r], qv[i_d] = static_radius(params), d_desired
    for _ in range(50):
        rv, J = (np.array(v, float) for v in f(qv, pv))
        step = np.linalg.solve(J, rv.ravel())
        qv[[i_b, i_r, i_d]] -= step
        if np.max(np.abs(step)) < 1e-14:
            break
    beta, r, d = qv[i_b], qv[i_r], qv[i_d]
    r_r, r_l = wheel_radii(beta, r, params)
    kappa = np.sin(beta) / (r * np.cos(beta) ** 2)  # θ̇ / (r φ̇) from 5.12 rows 1 and 3
    return {"beta": float(beta), "r": float(r), "d": float(d), "r_r": float(r_r),
            "r_l": float(r_l), "curvature": float(kappa),
            "turning_radius": float(1 / abs(kappa)) if kappa != 0 else float("inf")}


_SYSTEM_CACHE: dict = {}


def _cached_system() -> MechanicalSystem:
    if "s" not in _SYSTEM_CACHE:
        _SYSTEM_CACHE["s"] = build()
    return _SYSTEM_CACHE["s"]


def speed(traj) -> np.ndarray:
    """Forward speed of the body centre, V_b·d_f = ẋ cos θ + ẏ sin θ."""
    th = traj.column("theta")
    return traj.column("x_dot") * np.cos(th) + traj.column("y_dot") * np.sin(th)


def dissipation_rate(traj, params: dict) -> np.ndarray:
    """2D = μ (ṙ_r² + ṙ_l²), the power lost in the wheel dampers (5.15)."""
    L, mu = _p(params, "L"), _p(params, "mu")
    beta, bd, rd = traj.column("beta"), traj.column("beta_dot"), traj.column("r_dot")
    drr = rd + L * bd / np.cos(beta) ** 2
    drl = rd - L * bd / np.cos(beta) ** 2
    return mu * (drr**2 + drl**2)


def input_power(traj) -> np.ndarray:
    """τ·q̇ = τ_d ḋ + τ_α α̇ (5.16)."""
    return (traj.column("tau_d") * traj.column("d_dot")
            + traj.column("tau_alpha") * traj.column("alpha_dot"))


def energy_balance(traj, params: dict) -> np.ndarray:
    """E(t) − E(0) − ∫(τ·q̇ − 2D) dt along the output grid (trapezoidal rule)."""
    from scipy.integrate import cumulative_trapezoid

    net = input_power(traj) - dissipation_rate(traj, params)
    work = cumulative_trapezoid(net, traj.t, initial=0.0)
    return traj.energy - traj.energy[0] - work


def pose_at(traj, t: float) -> np.ndarray:
    """(x, y, θ) interpolated at time t."""
    return np.array([np.interp(t, traj.t, traj.column(c)) for c in ("x", "y", "theta")])


# --------------------------------------------------------------------------- registry hooks
def initial(params: dict) -> dict:
    """At rest, disk centred: r = r_i − (m_b + m_d) g / 2k, β = d = 0."""
    return {"r": static_radius(params)}


def metrics(traj, params) -> dict:
    r = traj.column("r")
    out = {
        "r_static": static_radius(params),
        "r_min": float(r.min()),
        "r_max": float(r.max()),
        "beta_max": float(np.max(np.abs(traj.column("beta")))),
        "speed_final": float(speed(traj)[-1]),
        "speed_max": float(np.max(speed(traj))),
        "phi_dot_final": float(traj.column("phi_dot")[-1]),
    }
    exact = traj.energy_balance() if hasattr(traj, "energy_balance") else None
    if exact is None and traj.energy is not None and len(traj.t) > 2:
        # no engine quadratures: trapezoidal rule on the output grid
        out["energy_balance_max"] = float(np.max(np.abs(energy_balance(traj, params))))
    ref = traj.reference
    if "plan_arrival" in ref:  # a Dubins plan (controller sfeir_dubins): pose at arrival
        t_arr = float(ref["plan_arrival"][0])
        goal = np.array([float(ref[f"plan_goal_{c}"][0]) for c in ("x", "y", "theta")])
        arrived = t_arr <= float(traj.t[-1]) + 1e-9
        pose = pose_at(traj, t_arr) if arrived else np.full(3, np.nan)  # horizon too short
        err = pose[:2] - goal[:2]
        dth = float(np.angle(np.exp(1j * (pose[2] - goal[2])))) if arrived else np.nan
        out.update({
            "t_arrival": t_arr,
            "arrived": bool(arrived),
            "arrival_x": float(pose[0]), "arrival_y": float(pose[1]),
            "arrival_theta": float(pose[2]),
            "position_error": float(np.hypot(*err)),
            "orientation_error": abs(dth),
            "goal_x": float(goal[0]), "goal_y": float(goal[1]), "goal_theta": float(goal[2]),
        })
    return out


def scene(traj, params, terrain=None):
    from dde.models.common import dubins_markers
    from dde.models.scene import Ring, Scene, Segments

    q = {c: traj.column(c) for c in COORDS}
    L, R = _p(params, "L"), _p(params, "R_disk")
    th, be, r, d = q["theta"], q["beta"], q["r"], q["d"]
    e_l = np.stack([-np.sin(th), np.cos(th), np.zeros_like(th)], axis=1)
    e_a = np.cos(be)[:, None] * e_l - np.sin(be)[:, None] * np.array([0.0, 0.0, 1.0])
    p_b = np.stack([q["x"], q["y"], r * np.cos(be)], axis=1)
    p_wr, p_wl = p_b - L * e_a, p_b + L * e_a
    p_d = p_b + d[:, None] * e_a
    r_r, r_l = wheel_radii(be, r, params)
    rings = [
        Ring("robot/wheel_1", p_wl, e_a, r_l, q["phi"]),  # the left wheel, +L e_a
        Ring("robot/wheel_2", p_wr, e_a, r_r, q["phi"]),
        Ring("robot/disk", p_d, e_a, np.full_like(r, R), q["phi"] + q["alpha"]),
    ]
    axle = Segments("robot/axle", np.stack([p_wr, p_wl], axis=1)[:, None, :, :])
    out = Scene(t=traj.t, rings=rings, segments=[axle], markers=dubins_markers(params),
                actual_path=np.stack([q["x"], q["y"], np.zeros_like(th)], axis=1))
    ref = traj.reference
    if "plan_x" in ref:
        mask = traj.t <= float(ref["plan_arrival"][0]) if "plan_arrival" in ref else slice(None)
        out.reference_path = np.stack([ref["plan_x"][mask], ref["plan_y"][mask],
                                       np.zeros_like(ref["plan_x"][mask])], axis=1)
    return out


ENTRY = register(
    ModelEntry(
        name="sfeir_flat",
        build=build,
        description="Sfeir's single-actuator vehicle (sliding spinning disk, two "
                    "spring-damper wheels) on flat terrain",
        equations="5.1–5.18",
        default_formulation="lambda_dot",
        default_gains={"alpha": 1.0, "beta": 1.0, "gamma": 1.0},
        scene=scene,
        initial=initial,
        metrics=metrics,
        module=sys.modules[__name__],
    )
)

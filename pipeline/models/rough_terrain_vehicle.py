"""Sfeir's vehicle on rough terrain, 13 coordinates (thesis 5.20–5.41).

q = (x1, y1, x2, y2, δ1, δ2, θ, β, φ, r1, r2, d, α) (5.20): (x_i, y_i) the contact
point of wheel i on the terrain z = f(x, y), δ_i its contact angle, θ the heading,
β the inclination, φ the rolling angle shared by both wheels, r_i the wheel radii,
d the disk offset along the axle and α the disk rotation relative to the body.

Frames (as 5.22 and ``dde.terrain.geometry``): R = R_z(θ) R_x(−β); forward
e_f = R x̂ = (cos θ, sin θ, 0), axle a = R ŷ = cos β e_n − sin β ẑ, in-plane up
w = R ẑ = sin β e_n + cos β ẑ with e_n = (−sin θ, cos θ, 0). Wheel 1 is on the −a
side (right), wheel 2 on the +a side (left), l the axle length, L = l/2.

    P_con,i = (x_i, y_i, f(x_i, y_i))                                      (5.21)
    P_cen,i = P_con,i + R R_y(−δ_i) (0, 0, r_i) = P_con,i + r_i v_i,
              v_i = −sin δ_i e_f + cos δ_i w                               (5.22)
    P_c,1 = P_cen,1 + (l/2) a,   P_c,2 = P_cen,2 − (l/2) a                 (5.23)
    P_d = P_c,1 − d a            (d > 0 towards wheel 1)                   (5.24)
    P_i,j = P_cen,i + R R_y(φ + jπ/3) (r_i, 0, 0),  j = 1..6               (5.25)
    P_d,j = P_d + R R_y(φ + α + jπ/3) (r_d, 0, 0)                           (5.26)
    T = ½ Σ_i (m_i/6) Σ_j V_i,j·V_i,j + ½ (m_d/6) Σ_j V_d,j·V_d,j          (5.27, erratum)
    U = Σ_i m_i g z_cen,i + m_d g z_d + ½ k Σ_i (r_i − r_ini)²             (5.28)
    D = ½ μ (ṙ1² + ṙ2²)                                                     (5.39)

Constraints, all derived by the engine from these expressions:

    N_i = V_con,i · u_i − r_i φ̇,  u_i = R R_y(−δ_i) x̂ = cos δ_i e_f + sin δ_i w   (5.30)
    N_3 = w_1 V_con,1·ℓ_1 + w_2 V_con,2·ℓ_2,  w_{1,2} = (1 ± s d/L)/2            (5.31, erratum)
    H_1..3 = P_c,1 − P_c,2                                                        (5.32)
    H_3+i = δ_i − atan2(∇f·e_f, cos β − sin β ∇f·e_n) at (x_i, y_i)               (5.33, erratum)

with ℓ_i the terrain tangent perpendicular to the rolling direction
(``dde.terrain.contact_frame``). Inputs τ_d and τ_α (5.40); the PD laws 5.43
are ``pd`` controllers (``feedforward`` is the unscaled d̈_d, α̈_d term).

Departures from the printed text (docs/errata.md):
- 5.27: the disk term is ½ (m_d/6) Σ V_d,j·V_d,j (the dot product is missing) and
  the wheel sum runs over the wheel i and its points j (5.26's P_d,i mixes the
  indices: the disk points are P_d,j);
- 5.31: the printed rotation chain is garbled; the lateral direction is the terrain
  tangent perpendicular to the rolling direction. The printed weights (1 ∓ d)/2 are
  weights only with d divided by L, and their sign contradicts the text: with 5.24
  d > 0 moves the disk towards wheel 1, so wheel 1 (more weight, more traction,
  less skid) gets w_1 = (1 + d/L)/2. ``traction_sign`` s = +1 (default) is that;
  s = −1 is the printed sign;
- 5.33: g(x, y, θ, β) is never printed: δ = atan2(∇f·e_f, cos β − sin β ∇f·e_n),
  the slope of the terrain curve in the wheel plane (it is 4.20 at β = 0);
- damping: μ = −12 printed with −∂D/∂q̇ is ordinary positive damping, +12 here;
- Table 5.3's k = 25 N/m gives a negative static radius,
  0.75 − (0.5 + 4/2)·9.81/25 = −0.23 m; k = 250 N/m (ten times) is used;
- the mass matrix is singular (rank 11 of 13): shifting a contact point along the
  rolling direction by r_i dδ_i while δ_i turns by dδ_i moves no mass. Only the
  KKT matrix [M −Aᵀ; A 0] is regular (δ_i is fixed by 5.33); M is never inverted.
Assumed (the thesis gives none): axle length l = 2.5 m, g = 9.81 m/s².
"""

from __future__ import annotations

import sys

import casadi as ca
import numpy as np

from dde.mechanics.system import MechanicalSystem, SystemBuilder
from dde.models.common import TERRAIN_PREFIX, rotation_x, rotation_y, rotation_z
from dde.models.registry import ModelEntry, register

COORDS = ("x1", "y1", "x2", "y2", "delta1", "delta2", "theta", "beta", "phi", "r1", "r2", "d",
          "alpha")
UNITS = {"x1": "m", "y1": "m", "x2": "m", "y2": "m", "delta1": "rad", "delta2": "rad",
         "theta": "rad", "beta": "rad", "phi": "rad", "r1": "m", "r2": "m", "d": "m",
         "alpha": "rad"}
DESCR = {
    "x1": "contact point of wheel 1 (right), x", "y1": "contact point of wheel 1 (right), y",
    "x2": "contact point of wheel 2 (left), x", "y2": "contact point of wheel 2 (left), y",
    "delta1": "contact angle of wheel 1 (5.33)", "delta2": "contact angle of wheel 2 (5.33)",
    "theta": "heading", "beta": "inclination (axle about the forward direction)",
    "phi": "rolling angle of both wheels", "r1": "radius of wheel 1", "r2": "radius of wheel 2",
    "d": "disk offset along the axle, + towards wheel 1",
    "alpha": "disk rotation relative to the body",
}
N_POINTS = 6  # points per wheel and on the disk (5.25–5.26)

# Table 5.3 and the assumed/changed values (docs/errata.md)
M_D, M_W, R_INI, R_DISK, K_PRINTED, K = 4.0, 0.5, 0.75, 0.4, 25.0, 250.0
MU, AXLE, G = 12.0, 2.5, 9.81
GAMMA = 12.0  # γ1 = γ2 = γ3 (Table 5.3)


def _terrain_symbols(b: SystemBuilder, terrain) -> dict:
    """Terrain numbers as model parameters ``terrain_<name>`` (one compiled model serves all)."""
    if terrain is None:
        return {}
    return {name: b.parameter(TERRAIN_PREFIX + name, value, "", f"terrain {name}", "terrain spec")
            for name, value in terrain.parameters().items()}


def frame(theta, beta):
    """R = R_z(θ) R_x(−β) and its columns e_f, a (axle), w (in-plane up)."""
    R = rotation_z(theta) @ rotation_x(-beta)
    return R, R[:, 0], R[:, 1], R[:, 2]


def build(terrain=None) -> MechanicalSystem:
    b = SystemBuilder("rough_terrain_vehicle", __doc__.splitlines()[0], "5.20–5.41")
    q = {c: b.coordinate(c, UNITS[c], DESCR[c]) for c in COORDS}
    qd = {c: b.velocity(c) for c in COORDS}
    m_d = b.parameter("m_d", M_D, "kg", "disk mass", "thesis Table 5.3", positive=True)
    m_1 = b.parameter("m_1", M_W, "kg", "mass of wheel 1 (six rim points)", "thesis Table 5.3",
                      positive=True)
    m_2 = b.parameter("m_2", M_W, "kg", "mass of wheel 2 (six rim points)", "thesis Table 5.3",
                      positive=True)
    r_ini = b.parameter("r_ini", R_INI, "m", "natural (initial) wheel radius r_i",
                        "thesis Table 5.3", positive=True)
    r_d = b.parameter("r_d", R_DISK, "m", "disk radius (six points)", "thesis Table 5.3",
                      positive=True)
    k = b.parameter("k", K, "N/m", "wheel radial stiffness",
                    "changed: Table 5.3 prints 25 N/m, which gives a negative static radius "
                    "(0.75 − 2.5·9.81/25 < 0); ten times that (docs/errata.md)",
                    positive=True)
    mu = b.parameter("mu", MU, "N·s/m", "wheel radial damping",
                     "thesis Table 5.3 (sign erratum: printed −12, +12 with +∂D/∂q̇)")
    g = b.parameter("g", G, "m/s^2", "gravity", "assumed: standard gravity", positive=True)
    l_ax = b.parameter("l", AXLE, "m", "axle length (wheel centre to wheel centre)",
                       "assumed: the thesis gives none; 2.5 m (docs/errata.md)",
                       positive=True)
    s_tr = b.parameter("traction_sign", 1.0, "-",
                       "+1: the wheel nearer the disk gets the larger lateral weight (text of "
                       "5.31); −1: the printed (1 ∓ d)/2", "option (erratum 5.31)")
    tp = _terrain_symbols(b, terrain)

    R, e_f, a, w = frame(q["theta"], q["beta"])
    L = l_ax / 2
    centres, contacts, rolls = [], [], []
    for i, (xi, yi, di, ri) in enumerate((("x1", "y1", "delta1", "r1"),
                                          ("x2", "y2", "delta2", "r2")), start=1):
        x, y = q[xi], q[yi]
        f = terrain.height(x, y, tp) if terrain is not None else ca.SX(0)
        con = ca.vertcat(x, y, f)  # 5.21
        Rd = R @ rotation_y(-q[di])
        cen = con + Rd @ ca.vertcat(0, 0, q[ri])  # 5.22
        contacts.append(con)
        centres.append(cen)
        rolls.append(Rd[:, 0])  # rolling direction u_i of 5.30
        b.point(f"contact_{i}", con)
        b.point(f"wheel_{i}", cen)
    p_c1 = centres[0] + L * a  # 5.23
    p_c2 = centres[1] - L * a
    p_d = p_c1 - q["d"] * a  # 5.24
    b.point("centre", p_c1)
    b.point("disk", p_d)

    # 5.25–5.27: six points per wheel and on the disk. Their kinetic energy is declared
    # in closed form (exactly the six-point sum, see ``six_point_kinetic``, which the
    # tests compare): ½ m |V_c|² + ½ m ṙ² + ½ m ρ² ω_a² + ¼ m ρ² (ω_f² + ω_w²), ω the
    # body angular velocity (ω_a about the axle, plus φ̇ or φ̇ + α̇)
    om_f, om_a, om_w = body_rates(qd["theta"], qd["beta"], q["beta"])
    masses = (m_1, m_2)
    for i, (cen, ri) in enumerate(zip(centres, ("r1", "r2"), strict=True)):
        b.point_mass(masses[i], cen)
        b.kinetic(_ring(masses[i], q[ri], qd[ri], om_f, om_a + qd["phi"], om_w))
    b.point_mass(m_d, p_d)
    b.kinetic(_ring(m_d, r_d, 0, om_f, om_a + qd["phi"] + qd["alpha"], om_w))

    b.potential(m_1 * g * centres[0][2] + m_2 * g * centres[1][2] + m_d * g * p_d[2]
                + 0.5 * k * ((q["r1"] - r_ini) ** 2 + (q["r2"] - r_ini) ** 2))  # 5.28
    b.dissipation(0.5 * mu * (qd["r1"] ** 2 + qd["r2"] ** 2))  # 5.39

    # nonholonomic constraints 5.30–5.31 on the contact-point velocities
    v_con = [b.time_derivative(c) for c in contacts]
    for i in range(2):
        b.nonholonomic(f"no_slip_{i + 1}",
                       ca.dot(v_con[i], rolls[i]) - q[f"r{i + 1}"] * qd["phi"],
                       f"no forward slip of wheel {i + 1} (5.30)")
    lateral = [_lateral(terrain, q[xi], q[yi], q["theta"], q["beta"], tp)
               for xi, yi in (("x1", "y1"), ("x2", "y2"))]
    w1 = 0.5 * (1 + s_tr * q["d"] / L)
    w2 = 0.5 * (1 - s_tr * q["d"] / L)
    b.nonholonomic("no_skid", w1 * ca.dot(v_con[0], lateral[0]) + w2 * ca.dot(v_con[1], lateral[1]),
                   "mass-weighted lateral no-skid (5.31, erratum)")

    # holonomic constraints 5.32–5.33
    rig = p_c1 - p_c2
    for n, comp in enumerate("xyz"):
        b.holonomic(f"rigid_{comp}", rig[n], f"rigid axle, P_c,1 − P_c,2 ({comp}) (5.32)")
    for i, (xi, yi, di) in enumerate((("x1", "y1", "delta1"), ("x2", "y2", "delta2")), start=1):
        delta = _contact_angle(terrain, q[xi], q[yi], q["theta"], q["beta"], tp)
        b.holonomic(f"contact_angle_{i}", q[di] - delta,
                    f"δ_{i} = atan2(∇f·e_f, cos β − sin β ∇f·e_n) (5.33, erratum)",
                    unit="rad")
    b.input("d")
    b.input("alpha")
    return b.build()


def body_rates(theta_dot, beta_dot, beta):
    """Angular velocity of R = R_z(θ) R_x(−β) in body axes (forward, axle, up)."""
    return -beta_dot, -theta_dot * ca.sin(beta), theta_dot * ca.cos(beta)


def _ring(m, rho, rho_dot, om_f, om_a, om_w):
    """Kinetic energy about the centre of six points m/6 at radius ρ in the (e_f, w) plane."""
    return (0.5 * m * rho_dot**2 + 0.5 * m * rho**2 * om_a**2
            + 0.25 * m * rho**2 * (om_f**2 + om_w**2))


def six_point_kinetic(system: MechanicalSystem) -> ca.SX:
    """T of 5.25–5.27 summed over the six points of each wheel and of the disk.

    The model declares the same energy in closed form; the tests check they agree.
    """
    P = system.points
    q = {c: system.q[i] for i, c in enumerate(COORDS)}
    p = {n: system.p[i] for i, n in enumerate(system.parameter_names)}
    R, _e_f, _a, _w = frame(q["theta"], q["beta"])
    qv, qdv = system.q, system.qd
    T = ca.SX(0)
    for i in (1, 2):
        for j in range(1, N_POINTS + 1):
            pt = P[f"wheel_{i}"] + R @ rotation_y(q["phi"] + j * ca.pi / 3) @ ca.vertcat(
                q[f"r{i}"], 0, 0)
            v = ca.jtimes(pt, qv, qdv)
            T += 0.5 * p[f"m_{i}"] / N_POINTS * ca.dot(v, v)
    for j in range(1, N_POINTS + 1):
        pt = P["disk"] + R @ rotation_y(q["phi"] + q["alpha"] + j * ca.pi / 3) @ ca.vertcat(
            p["r_d"], 0, 0)
        v = ca.jtimes(pt, qv, qdv)
        T += 0.5 * p["m_d"] / N_POINTS * ca.dot(v, v)
    return T


def _contact_angle(terrain, x, y, theta, beta, tp):
    if terrain is None:
        return ca.SX(0)
    from dde.terrain import wheel_plane_angles

    delta, _eta = wheel_plane_angles(terrain, x, y, theta, beta, tp)
    return delta


def _lateral(terrain, x, y, theta, beta, tp):
    """The terrain tangent perpendicular to the rolling direction (erratum 5.31)."""
    if terrain is None:
        _, ell, _ = _flat_frame(theta, beta)
        return ell
    from dde.terrain import contact_frame

    _u, ell, _n = contact_frame(terrain, x, y, theta, beta, tp)
    return ell


def _flat_frame(theta, beta):
    c, s = ca.cos(theta), ca.sin(theta)
    return ca.vertcat(c, s, 0), ca.vertcat(-s, c, 0), ca.vertcat(0, 0, 1)


# --------------------------------------------------------------------------- numeric helpers
def _p(params: dict, name: str) -> float:
    defaults = {"m_d": M_D, "m_1": M_W, "m_2": M_W, "r_ini": R_INI, "r_d": R_DISK, "k": K,
                "mu": MU, "g": G, "l": AXLE, "traction_sign": 1.0}
    return float(params.get(name, defaults[name]))


def static_radii(params: dict) -> tuple[float, float]:
    """Radii at rest on flat ground, disk centred: r_ini − (m_i + m_d/2) g / k."""
    g, k, r = _p(params, "g"), _p(params, "k"), _p(params, "r_ini")
    half = _p(params, "m_d") / 2
    return (r - (_p(params, "m_1") + half) * g / k, r - (_p(params, "m_2") + half) * g / k)


def centre_xy(q: dict, l: float) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal position of the axle centre P_c,1 = P_cen,1 + (l/2) a (5.22–5.23).

    Independent of the terrain height: (x1, y1) + r1 (−sin δ1 e_f + cos δ1 sin β e_n)
    + (l/2) cos β e_n. ``q`` maps x1, y1, delta1, theta, beta, r1 to arrays.
    """
    th, be, de, r1 = (np.asarray(q[c], float) for c in ("theta", "beta", "delta1", "r1"))
    ef = np.stack([np.cos(th), np.sin(th)])
    en = np.stack([-np.sin(th), np.cos(th)])
    off = r1 * (-np.sin(de) * ef + np.cos(de) * np.sin(be) * en) + 0.5 * l * np.cos(be) * en
    return np.asarray(q["x1"], float) + off[0], np.asarray(q["y1"], float) + off[1]


def trajectory_centre(traj, params: dict) -> tuple[np.ndarray, np.ndarray]:
    q = {c: traj.column(c) for c in ("x1", "y1", "delta1", "theta", "beta", "r1")}
    return centre_xy(q, _p(params, "l"))


def speed(traj, params: dict) -> np.ndarray:
    """Horizontal speed of the axle centre (finite differences on the output grid)."""
    x, y = trajectory_centre(traj, params)
    return np.hypot(np.gradient(x, traj.t), np.gradient(y, traj.t))


def pose_at(traj, params: dict, t: float) -> np.ndarray:
    """(x, y, θ) of the axle centre interpolated at time t."""
    x, y = trajectory_centre(traj, params)
    return np.array([np.interp(t, traj.t, v) for v in (x, y, traj.column("theta"))])


def bump_window(traj, threshold: float = 1e-3) -> tuple[float, float] | None:
    """First and last time a contact angle exceeds ``threshold`` (the wheels on relief)."""
    d = np.maximum(np.abs(traj.column("delta1")), np.abs(traj.column("delta2")))
    idx = np.nonzero(d > threshold)[0]
    return (float(traj.t[idx[0]]), float(traj.t[idx[-1]])) if idx.size else None


def heading_report(traj, params: dict) -> dict:
    """Heading θ and lateral offset of the axle centre after the relief, against the
    straight line of the start pose (Fig. 5.13): ``mean_heading_change_after_bump``, the
    mean of θ − θ(0) over the samples from 2 s after the wheels leave the relief to the
    end (the deviation the open-loop correction cancels); ``final_heading_change``,
    θ(T) − θ(0) at the last sample; ``heading_peak``, max |θ − θ(0)|;
    ``lateral_offset_final``, the axle centre's offset from the start line at the end."""
    win = bump_window(traj)
    if win is None:
        return {}
    t, th = traj.t, traj.column("theta")
    x, y = trajectory_centre(traj, params)
    after = t >= min(win[1] + 2.0, t[-1])
    n0 = np.array([-np.sin(th[0]), np.cos(th[0])])
    lat = (x - x[0]) * n0[0] + (y - y[0]) * n0[1]
    return {"bump_t_in": win[0], "bump_t_out": win[1],
            "mean_heading_change_after_bump": float(np.mean(th[after]) - th[0]),
            "final_heading_change": float(th[-1] - th[0]),
            "heading_peak": float(np.max(np.abs(th - th[0]))),
            "lateral_offset_final": float(lat[-1])}


def initial(params: dict) -> dict:
    """At rest on flat ground, wheel 1 at the origin, heading 0, disk centred.

    Wheel 2's contact point is l to the left, δ = β = 0 and the radii are static
    (β = 0 requires r1 = r2; with unequal wheel masses the projection onto the
    constraints corrects the remainder). A spec that moves the start pose must move
    both contact points.
    """
    r1, r2 = static_radii(params)
    return {"x1": 0.0, "y1": 0.0, "x2": 0.0, "y2": _p(params, "l"), "r1": r1, "r2": r2}


PLAN_WINDOW = 10.0  # s: search window of the projection onto a planned Dubins path


def metrics(traj, params) -> dict:
    r1s, r2s = static_radii(params)
    x, y = trajectory_centre(traj, params)
    v = speed(traj, params)
    out = {"r1_static": r1s, "r2_static": r2s,
           "x_final": float(x[-1]), "y_final": float(y[-1]),
           "theta_final": float(traj.column("theta")[-1]),
           "speed_final": float(v[-1]), "speed_max": float(np.max(v)),
           "phi_dot_final": float(traj.column("phi_dot")[-1]),
           "beta_max": float(np.max(np.abs(traj.column("beta")))),
           "r_min": float(min(traj.column("r1").min(), traj.column("r2").min())),
           "r_max": float(max(traj.column("r1").max(), traj.column("r2").max()))}
    out.update(heading_report(traj, params))
    ref = traj.reference
    if "x_desired" in ref:  # a planar reference (lqr): errors of the axle centre
        from dde.control.tracking import tracking_metrics

        th = traj.column("theta")
        if "path_x" in ref:
            arrival = float(ref["path_arrival"][0]) if "path_arrival" in ref else None
            goal = ([float(ref[f"path_goal_{c}"][0]) for c in ("x", "y", "theta")]
                    if arrival is not None else None)
            out.update(tracking_metrics(traj.t, x, y, th, ref["path_x"], ref["path_y"],
                                        ref["path_theta"], ref["path_kappa"], arrival=arrival,
                                        goal=goal))
        else:
            out.update(tracking_metrics(traj.t, x, y, th, ref["x_desired"], ref["y_desired"],
                                        ref["theta_desired"]))
    if "plan_arrival" in ref:  # a Dubins plan (rough_dubins): pose at the planned arrival
        t_arr = float(ref["plan_arrival"][0])
        goal = np.array([float(ref[f"plan_goal_{c}"][0]) for c in ("x", "y", "theta")])
        pose = pose_at(traj, params, min(t_arr, float(traj.t[-1])))
        dth = float(np.angle(np.exp(1j * (pose[2] - goal[2]))))
        out.update({"t_arrival": t_arr, "arrival_x": float(pose[0]),
                    "arrival_y": float(pose[1]), "arrival_theta": float(pose[2]),
                    "position_error": float(np.hypot(*(pose[:2] - goal[:2]))),
                    "orientation_error": abs(dth)})
        upto = traj.t <= t_arr
        if "plan_x" in ref and np.count_nonzero(upto) >= 2:
            # off the planned Dubins path up to the planned arrival (the schedule lags
            # along the path by its spin-up: the projection searches ±PLAN_WINDOW s)
            from dde.control.tracking import tracking_metrics

            cut = {k: np.asarray(ref[k])[upto] for k in ("plan_x", "plan_y", "plan_theta")}
            tm = tracking_metrics(traj.t[upto], x[upto], y[upto],
                                  traj.column("theta")[upto], cut["plan_x"], cut["plan_y"],
                                  cut["plan_theta"], window=PLAN_WINDOW)
            out.update({k: tm[k] for k in ("max_cross_track_error", "max_heading_error")})
    return out


SCENE_FRAMES = 1000  # the recording is subsampled to at most this many frames


def scene(traj, params, terrain=None):
    from dde.models.common import dubins_markers
    from dde.models.scene import Arrows, Points, Ring, Scene, Segments

    step = max(1, int(np.ceil(len(traj.t) / SCENE_FRAMES)))
    idx = np.unique(np.append(np.arange(0, len(traj.t), step), len(traj.t) - 1))
    q = {c: traj.column(c)[idx] for c in COORDS}
    n = len(idx)
    th, be = q["theta"], q["beta"]
    e_f = np.stack([np.cos(th), np.sin(th), np.zeros(n)], axis=1)
    e_n = np.stack([-np.sin(th), np.cos(th), np.zeros(n)], axis=1)
    zhat = np.array([0.0, 0.0, 1.0])
    a = np.cos(be)[:, None] * e_n - np.sin(be)[:, None] * zhat
    w = np.sin(be)[:, None] * e_n + np.cos(be)[:, None] * zhat
    L = 0.5 * _p(params, "l")
    cen, ground = [], []
    for i in (1, 2):
        x, y = q[f"x{i}"], q[f"y{i}"]
        f = (np.broadcast_to(np.asarray(terrain.height(x, y, terrain.parameters()), float), x.shape)
             if terrain is not None else np.zeros(n))
        de, r = q[f"delta{i}"][:, None], q[f"r{i}"][:, None]
        ground.append(f)
        cen.append(np.stack([x, y, f], axis=1) + r * (-np.sin(de) * e_f + np.cos(de) * w))
    p_c = cen[0] + L * a
    p_d = p_c - q["d"][:, None] * a
    rings = [Ring("robot/wheel_1", cen[0], a, q["r1"], q["phi"]),
             Ring("robot/wheel_2", cen[1], a, q["r2"], q["phi"]),
             Ring("robot/disk", p_d, a, np.full(n, _p(params, "r_d")), q["phi"] + q["alpha"])]
    axle = Segments("robot/axle", np.stack([cen[0], cen[1]], axis=1)[:, None, :, :])
    xc, yc = centre_xy(q, _p(params, "l"))
    contacts = np.stack([np.stack([q[f"x{i}"], q[f"y{i}"], ground[i - 1]], axis=1)
                         for i in (1, 2)], axis=1)  # (n, 2, 3)
    towards_centre = np.stack(cen, axis=1) - contacts  # the normal force's line, length r
    out = Scene(t=traj.t[idx], rings=rings, segments=[axle],
                points=[Points("robot/contacts", contacts, 0.03)],
                arrows=[Arrows("robot/contacts/normals", contacts, 0.5 * towards_centre)],
                markers=dubins_markers(params),
                actual_path=np.stack([xc, yc, 0.5 * (ground[0] + ground[1])], axis=1))
    ref = traj.reference
    if "plan_x" in ref:
        mask = traj.t[idx] <= float(ref["plan_arrival"][0])
        out.reference_path = np.stack([ref["plan_x"][idx][mask], ref["plan_y"][idx][mask],
                                       np.zeros(int(np.sum(mask)))], axis=1)
    if terrain is not None:
        from dde.terrain import mesh

        allx = np.concatenate([q["x1"], q["x2"]])
        ally = np.concatenate([q["y1"], q["y2"]])
        out.terrain_mesh = mesh(terrain, (allx.min() - 2, allx.max() + 2),
                                (ally.min() - 2, ally.max() + 2), (120, 60))
    return out


ENTRY = register(
    ModelEntry(
        name="rough_terrain_vehicle",
        build=build,
        description="Sfeir's vehicle on terrain f(x, y): two six-point flexible wheels, "
                    "sliding spinning disk, 13 coordinates, 5 holonomic + 3 nonholonomic",
        equations="5.20–5.43",
        uses_terrain=True,
        default_formulation="lambda_dot",
        default_gains={"alpha": GAMMA, "beta": GAMMA, "gamma": GAMMA},
        scene=scene,
        initial=initial,
        metrics=metrics,
        nominal_coordinates=lambda ref, params: nominal_coordinates(ref, params),
        module=sys.modules[__name__],
    )
)


# --------------------------------------------------------------------------- statics
_FREE = ("x2", "y2", "delta1", "delta2", "beta", "r1", "r2")
_CACHE: dict = {}


def _static_functions(terrain=None):
    key = ("static", None if terrain is None else repr(terrain.structure()))
    if key not in _CACHE:
        s = build(terrain)
        from dde.mechanics import derive

        e = derive(s)
        grad = ca.gradient(s.potential, s.q)
        idx = [COORDS.index(c) for c in _FREE]
        i_d = COORDS.index("d")
        mu = ca.SX.sym("mu", e.H.numel())
        kp, dd = ca.SX.sym("kp"), ca.SX.sym("dd")
        # held: x1, y1, θ, φ, α; d by τ_d = kp (d_d − d) (kp = 0: d held exactly)
        res = ca.vertcat(grad[idx] - e.A_H[:, idx].T @ mu, e.H,
                         ca.if_else(kp > 0, grad[i_d] - kp * (dd - s.q[i_d]), s.q[i_d] - dd))
        z = ca.vertcat(s.q[idx], s.q[i_d], mu)
        _CACHE[key] = (s, ca.Function("static", [s.q, mu, s.p, kp, dd],
                                      [res, ca.jacobian(res, z)]), idx, i_d)
    return _CACHE[key]


def static_state(params: dict, d_desired: float = 0.0, kp_d: float = 0.0, terrain=None,
                 pose: dict | None = None) -> dict:
    """Rest state under gravity and springs, Newton on the engine's own potential.

    x1, y1, θ, φ, α are held (``pose``); the free coordinates (x2, y2, δ_i, β, r_i)
    satisfy ∂U/∂q = A_Hᵀ μ and H = 0; d = d_desired exactly (``kp_d`` = 0) or with
    τ_d = kp_d (d_d − d) (the P law of 5.43 at rest). On flat ground the nonholonomic
    constraints carry no force at rest, so this is the free equilibrium.
    """
    s, f, idx, i_d = _static_functions(terrain)
    pv = s.parameter_vector({k: v for k, v in params.items() if k in s.parameter_names})
    q = np.zeros(len(COORDS))
    for c, v in {**initial(params), **(pose or {})}.items():
        q[COORDS.index(c)] = v
    q[i_d] = d_desired
    mu = np.zeros(5)
    for _ in range(60):
        r, J = (np.array(v, float) for v in f(q, mu, pv, kp_d, d_desired))
        step = np.linalg.solve(J, r.ravel())
        q[idx] -= step[:7]
        q[i_d] -= step[7]
        mu -= step[8:]
        if np.max(np.abs(step)) < 1e-14:
            break
    out = {c: float(q[COORDS.index(c)]) for c in COORDS}
    beta, r1, r2 = out["beta"], out["r1"], out["r2"]
    r = 0.5 * (r1 + r2)
    kappa = np.sin(beta) / (r * np.cos(beta) ** 2)  # curvature of the axle centre's path
    out.update({"curvature": float(kappa),
                "turning_radius": float(1 / abs(kappa)) if kappa != 0 else float("inf")})
    return out


# --------------------------------------------------------------------------- nominal (beyond)
def _roll_functions():
    """G = [B_u, Aᵀ] and b = M q̈ + bias (2.21) of the flat-ground model, built once."""
    key = ("roll",)
    if key not in _CACHE:
        from dde.mechanics import derive

        s = build(None)
        e = derive(s)
        qdd = ca.SX.sym("qdd", len(COORDS))
        _CACHE[key] = (s, ca.Function("roll", [s.q, s.qd, qdd, s.p],
                                      [ca.horzcat(e.Bu, e.A.T), e.M @ qdd + e.bias]))
    return _CACHE[key]


def _steady_pose(t, x, y, psi, v, kappa, beta, r1, r2, d, params):
    """q, q̇, q̈ of the axle centre at (x, y) with heading ψ moving at speed v on
    curvature κ (yaw rate ω = v κ), the wheels leaning by β with radii r_1, r_2, the disk
    at d and at rest relative to the body (α̇ = 0), on flat ground (δ = 0).

    The contact points sit across the axle centre (5.22–5.23 with δ = 0):
    P_con,1 = P_c − (r_1 sin β + L cos β) e_n, P_con,2 = P_c + (L cos β − r_2 sin β) e_n;
    a point at lateral offset y_i moves at (v − ω y_i) e_f, and N1–N2 give
    φ̇ = (v − ω y_i) / r_i (the same for both wheels in a steady turn)."""
    L = 0.5 * _p(params, "l")
    n = len(t)
    zero = np.zeros(n)
    s, c = np.sin(psi), np.cos(psi)
    sb, cb = np.sin(beta), np.cos(beta)
    off1, off2 = -(r1 * sb + L * cb), L * cb - r2 * sb
    om = v * kappa
    v1, v2 = v - om * off1, v - om * off2
    phid = v1 / r1
    q = {"x1": x - off1 * s, "y1": y + off1 * c, "x2": x - off2 * s, "y2": y + off2 * c,
         "delta1": zero, "delta2": zero, "theta": psi, "beta": beta + zero, "r1": r1 + zero,
         "r2": r2 + zero, "d": d + zero, "alpha": zero,
         "phi": np.concatenate([[0.0], np.cumsum(0.5 * (phid[1:] + phid[:-1]) * np.diff(t))])}
    qd = {c_: zero.copy() for c_ in COORDS}
    qd.update({"x1": v1 * c, "y1": v1 * s, "x2": v2 * c, "y2": v2 * s, "theta": om,
               "phi": phid})
    qdd = {c_: zero.copy() for c_ in COORDS}
    qdd.update({"x1": -v1 * om * s, "y1": v1 * om * c, "x2": -v2 * om * s, "y2": v2 * om * c})
    return q, qd, qdd


def _straight_roll(t, x, y, psi, v, r, params):
    """q, q̇ of straight rolling (:func:`_steady_pose` with κ = β = d = 0, r_1 = r_2 = r)."""
    z = np.zeros(len(t))
    q, qd, _ = _steady_pose(t, x, y, psi, v, z, z, r, r, z, params)
    return q, qd


def _kkt_residual(q: dict, qd: dict, qdd: dict, params: dict):
    """Least-squares residual e = G (τ, λ̇) − b of [B_u, Aᵀ](τ, λ̇) = M q̈ + bias at one
    sample (flat ground), and the solution (τ, λ̇)."""
    s, f = _roll_functions()
    pv = [float(params.get(n, s.parameter_defaults()[n])) for n in s.parameter_names]
    G, b = (np.array(v_, float) for v_ in f([q[c][0] for c in COORDS],
                                           [qd[c][0] for c in COORDS],
                                           [qdd[c][0] for c in COORDS], pv))
    sol, *_ = np.linalg.lstsq(G, b.ravel(), rcond=None)
    return G @ sol - b.ravel(), sol


def steady_turn(speed: float, kappa: float, params: dict) -> dict:
    """Steady turn of the axle centre at ``speed`` on curvature ``kappa`` (flat ground,
    disk at rest relative to the body): the lean β̄ and the disk offset d̄ that hold it.

    Kinematics (N1–N3, 5.32 with δ = 0): the rigid axle gives r_1 − r_2 = l tan β and
    equal rolling rates give κ = sin β / (r̄ cos² β), r̄ = (r_1 + r_2)/2 (as
    :func:`static_state`); so (β, d) are the unknowns, and the three Euler–Lagrange
    combinations that τ_d, τ_α and the eight multipliers cannot balance are solved by
    least squares (scipy, to ~1e-13). κ = 0 is :func:`steady_roll`. ``d`` beyond the half
    axle (|d| > l/2) means the curvature is not feasible at this speed: ``feasible``."""
    from scipy.optimize import least_squares

    if kappa == 0:
        roll = steady_roll(speed, params)
        return {"beta": 0.0, "d": 0.0, "r1": roll["r"], "r2": roll["r"],
                "phi_dot": roll["phi_dot"], "tau": roll["tau"], "residual": roll["residual"],
                "feasible": True}
    L = 0.5 * _p(params, "l")
    one = np.ones(1)

    def radii(beta):
        rb = np.sin(beta) / (kappa * np.cos(beta) ** 2)
        return rb + L * np.tan(beta), rb - L * np.tan(beta)

    def fun(w):
        r1, r2 = radii(w[0])
        q, qd, qdd = _steady_pose(np.zeros(1), 0 * one, 0 * one, 0 * one, speed * one,
                                  kappa * one, w[0], r1, r2, w[1], params)
        return _kkt_residual(q, qd, qdd, params)[0]

    r_s = steady_roll(speed, params)["r"]
    beta0 = float(np.arcsin(np.clip(r_s * kappa, -0.5, 0.5)))
    # the load moved by d, m_d g d / L, makes k (r_1 − r_2) = 2 k L tan β
    d0 = -2 * _p(params, "k") * L * np.tan(beta0) * L / (_p(params, "m_d") * _p(params, "g"))
    sol = least_squares(fun, [beta0, d0], xtol=1e-15, ftol=1e-15, gtol=1e-15)
    beta, d = (float(v_) for v_ in sol.x)
    r1, r2 = radii(beta)
    q, qd, qdd = _steady_pose(np.zeros(1), 0 * one, 0 * one, 0 * one, speed * one, kappa * one,
                              beta, r1, r2, d, params)
    e, tl = _kkt_residual(q, qd, qdd, params)
    return {"beta": beta, "d": d, "r1": float(r1), "r2": float(r2),
            "phi_dot": float(qd["phi"][0]), "tau": tl[:2], "residual": float(np.linalg.norm(e)),
            "feasible": bool(abs(d) < L)}


def steady_roll(speed: float, params: dict) -> dict:
    """Straight steady rolling on flat ground at ``speed``: the radius r̄ (both wheels,
    equal masses) at which the springs, weight and the rim points' centrifugal force
    balance, found by Brent's method on the one Euler–Lagrange combination that the
    inputs and the eight multipliers cannot balance (the least-squares residual of
    [B_u, Aᵀ](τ, λ̇) = M q̈ + bias, signed along its direction at the static radius).
    Returns ``r``, ``phi_dot``, the inputs ``tau`` (0: nothing to hold) and ``residual``."""
    from scipy.optimize import brentq

    s, f = _roll_functions()
    pv = [float(params.get(n, s.parameter_defaults()[n])) for n in s.parameter_names]

    def residual(r):
        q, qd = _straight_roll(np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1), speed,
                               np.full(1, r), params)
        G, b = (np.array(v_, float) for v_ in f([q[c][0] for c in COORDS],
                                               [qd[c][0] for c in COORDS], np.zeros(13), pv))
        sol, *_ = np.linalg.lstsq(G, b.ravel(), rcond=None)
        return G @ sol - b.ravel(), sol

    r0 = static_radii(params)[0]
    e0 = residual(r0)[0]
    if np.linalg.norm(e0) < 1e-12:  # at rest: the static radius
        r = r0
    else:
        d0 = e0 / np.linalg.norm(e0)
        r = brentq(lambda r_: residual(r_)[0] @ d0, r0, _p(params, "r_ini") * 1.5, xtol=1e-15)
    e, sol = residual(r)
    return {"r": float(r), "phi_dot": speed / r, "tau": sol[:2],
            "residual": float(np.linalg.norm(e))}


def nominal_coordinates(ref, params: dict) -> tuple[dict, dict, dict]:
    """q̄, q̄̇, q̄̈ along a planar reference of the axle centre at constant speed (beyond the
    thesis, docs/extensions.md), on flat ground: at every instant the steady roll or the
    steady turn of the reference's curvature (:func:`steady_turn`: β̄, d̄, r̄_1, r̄_2 from
    the model itself; the disk at rest relative to the body). Exact on lines and circles;
    where the curvature changes (Dubins joins, even blended ones) the steady values are
    taken instant by instant and the nominal is not a solution there."""
    kappa = np.asarray(ref.kappa, float)
    v = np.asarray(ref.v, float)
    if np.ptp(v) > 0 or v[0] <= 0:
        raise ValueError("rough_terrain_vehicle follows references at a constant speed > 0 "
                         "only (a Dubins reference with blend > 0 does not stop at the goal)")
    if getattr(ref, "point", "com") != "com":
        raise ValueError("rough_terrain_vehicle: the reference is for the axle centre "
                         "(point: com)")
    n = len(ref.t)
    cols = {k: np.zeros(n) for k in ("beta", "d", "r1", "r2")}
    cache: dict[float, dict] = {}
    for i, k in enumerate(np.round(kappa, 12)):
        if k not in cache:
            cache[k] = steady_turn(float(v[0]), float(k), params)
            if not cache[k]["feasible"]:
                raise ValueError(f"rough_terrain_vehicle: curvature {k:.4g} 1/m at "
                                 f"{v[0]:g} m/s needs the disk at d = {cache[k]['d']:.3g} m, "
                                 f"beyond the half axle {0.5 * _p(params, 'l'):g} m (use a "
                                 "larger turning radius)")
        for c in cols:
            cols[c][i] = cache[k][c]
    return _steady_pose(ref.t, ref.x, ref.y, ref.psi, v, kappa, cols["beta"], cols["r1"],
                        cols["r2"], cols["d"], params)

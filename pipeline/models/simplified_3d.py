"""Simplified three-dimensional vehicle: centre of mass, two flexible wheels (thesis 5.44–5.57).

q = (x, y, z, θ, β, φ) (5.44): the centre of mass P = (x, y, z) (5.45), the heading
θ, the inclination β about the forward direction and the common rolling angle φ of
the two wheels. With R = R_z(θ) R_x(−β) and the axle vector a = (0, l, 0):

    P_w1,2 = P ± R a                       wheel centres (5.46, corrected axle)
    P_c,i  = P_w,i − R (0, 0, r_i)         contact points (5.47)
    r_1,2  = (z ∓ l sin β) / cos β         wheel radii (5.48)
    T = ½ M |Ṗ|² + ½ m (|Ṗ_w1|² + |Ṗ_w2|²) + ½ m (r_1² + r_2²) φ̇²        (5.49)
    U = ½ k (r_1 − r_i)² + ½ k (r_2 − r_i)² + M g z + m g (z_w1 + z_w2)
    N_1,2 = Ṗ_c,i · (cos θ, sin θ, 0) − r_i φ̇     no slip of each wheel   (5.51)
    N_3   = (Ṗ_c,1 + Ṗ_c,2) · (−sin θ, cos θ, 0)   combined no skid
    D = ½ μ (ṙ_1² + ṙ_2²)                             (5.55)

Inputs τ_β and τ_φ (5.56). Under ``lambda_dot`` the state is the 15-vector
(x, y, z, θ, β, φ, their rates, λ1–λ3) of 5.57 with Ṅ + γN = 0 (5.52).

What the constraints say (derived from N1–N3, checked in the tests): with
v_f = ẋ cos θ + ẏ sin θ and v_l = −ẋ sin θ + ẏ cos θ,

    θ̇ = sin β · φ̇,     v_f = z cos β · φ̇,     v_l = d/dt (z tan β).

The lean steers: the lower wheel has the smaller radius and rolls slower. A steady
turn of curvature κ therefore has tan β̄ = z̄ κ (kinematics alone), and φ̇̄ = v/(z̄ cos β̄).
The height z is left free by the constraints; the nominal takes it from the
steady force balance of the z equation (springs, weight, the "centrifugal" term
∂T/∂z = m (r_1 ∂r_1/∂z + r_2 ∂r_2/∂z) φ̇² of the spin energy, and the z component
−2 tan β λ̇_3 of the lateral constraint force), solved exactly by Newton with the
two inputs and three multipliers (:func:`steady_state`). At rest on flat ground
z_s = r_i − (M + 2m) g / (2k) = 0.2762 m; rolling inflates the wheels
(2k (z − r_i) + (M + 2m) g = 2 m z φ̇² on a line: z̄ = 0.3127 m at 2 m/s).

Departures from the printed equations (docs/errata.md):

- 5.46: the printed axle vector (l, 0, 0) lies along the forward axis, which
  R_x(−β) leaves unchanged: the wheels would sit one behind the other, β would move
  no mass (the mass matrix is singular, rank 5 of 6: M_ββ = 0) and the contact points
  of 5.47 would not be on the ground. The axle is body y: a = (0, l, 0). With it
  5.48 is exactly the ground-contact condition z_c,i = 0 (tested).
- 5.56 writes −dD/dq̇ on the left; the engine uses +∂D/∂q̇ (dissipative for μ > 0).
  The thesis' "c = 5" of 5.3.2 is this μ.
- 5.57 writes M⁻¹(τ + Aᵀλ̇ − …): the engine solves the KKT system for (q̈, λ̇) instead
  (the same equations; M is regular here, but nothing inverts it).
- 5.3.1: "θ = arctan(y/ẋ)" is the path tangent atan2(ẏ, ẋ) (erratum of 5.3.2/3.54).
- 5.3.1 says (z, β, φ) follow from N1–N3: they give β̄ and φ̇̄ only; z̄ needs the
  force balance above (and φ̄ = ∫ φ̇̄ dt).
- The reference path of the LQR is the path of the centre of mass (x, y); the
  thesis does not say which point follows it.
- Kept as printed: N1–N3 use the velocity of the geometric contact point dP_c/dt
  (not the material velocity of the wheel there), both wheels share one rolling angle
  φ, and the spin energy is a hoop's, m r_i² φ̇².
- The thesis gives no Baumgarte γ (γ1 of 5.52): γ = 5 s⁻¹ is assumed.

Controllability along a line (:func:`controllability_report`): 8 of the 15 states by
the staircase and PBH tests; the thesis' "four" is numpy's default-tolerance rank of
a controllability matrix whose singular values span ~23 decades. Uncontrollable:
three Baumgarte constraint modes (μ = −γ), three momentum-minus-impulse balances (the
λ integrators) and one rolling relation of x, φ and z.
"""

from __future__ import annotations

import sys
from functools import lru_cache

import casadi as ca
import numpy as np

from dde.mechanics.system import MechanicalSystem, SystemBuilder
from dde.models.common import rotation_x, rotation_z
from dde.models.registry import ModelEntry, register

COORDS = ("x", "y", "z", "theta", "beta", "phi")
PRINTED_AXLE = (1.0, 0.0, 0.0)  # 5.46 as printed, in units of l
CORRECTED_AXLE = (0.0, 1.0, 0.0)  # erratum: the axle is body y
RECOVERY_TOL = 0.01  # rad: β recovered when |β − β̄| stays below this
Z_RECOVERY_TOL = 0.005  # m: z recovered when |z − z̄| stays below this


def build(terrain=None, axle: tuple[float, float, float] = CORRECTED_AXLE) -> MechanicalSystem:
    """The model of 5.44–5.56; ``axle`` (unit vector times l) only for the erratum test."""
    b = SystemBuilder("simplified_3d", __doc__.splitlines()[0], "5.44–5.57")
    x = b.coordinate("x", "m", "centre of mass x")
    y = b.coordinate("y", "m", "centre of mass y")
    z = b.coordinate("z", "m", "centre of mass height")
    th = b.coordinate("theta", "rad", "heading")
    be = b.coordinate("beta", "rad", "inclination about the forward axis")
    b.coordinate("phi", "rad", "rolling angle of the wheels")
    M = b.parameter("M", 2.0, "kg", "mass at the centre", "thesis 5.3.2", positive=True)
    m = b.parameter("m", 1.0, "kg", "mass at each wheel centre", "thesis 5.3.2", positive=True)
    l = b.parameter("l", 0.5, "m", "half axle length", "thesis 5.3.2", positive=True)
    g = b.parameter("g", 10.0, "m/s^2", "gravity", "thesis 5.3.2")
    k = b.parameter("k", 350.0, "N/m", "wheel stiffness", "thesis 5.3.2", positive=True)
    ri = b.parameter("r_i", 1.0 / 3.0, "m", "unloaded wheel radius", "thesis 5.3.2",
                     positive=True)
    mu = b.parameter("mu", 5.0, "N·s/m", "radial damping of 5.55 (the thesis' c = 5)",
                     "thesis 5.3.2 (c = 5)")
    v = {c: b.velocity(c) for c in COORDS}

    P = ca.vertcat(x, y, z)
    R = rotation_z(th) @ rotation_x(-be)
    a = l * ca.DM(axle)
    pw1, pw2 = P + R @ a, P - R @ a
    r1 = (z - l * ca.sin(be)) / ca.cos(be)
    r2 = (z + l * ca.sin(be)) / ca.cos(be)
    pc1 = pw1 - R @ ca.vertcat(0, 0, r1)
    pc2 = pw2 - R @ ca.vertcat(0, 0, r2)

    b.point_mass(M, P, label="centre")
    b.point_mass(m, pw1, label="wheel_1")
    b.point_mass(m, pw2, label="wheel_2")
    b.kinetic(0.5 * m * (r1**2 + r2**2) * v["phi"] ** 2)
    b.potential(0.5 * k * (r1 - ri) ** 2 + 0.5 * k * (r2 - ri) ** 2 + M * g * z
                + m * g * (pw1[2] + pw2[2]))
    b.point("contact_1", pc1)
    b.point("contact_2", pc2)

    vc1, vc2 = b.time_derivative(pc1), b.time_derivative(pc2)
    e_f = ca.vertcat(ca.cos(th), ca.sin(th), 0)
    e_l = ca.vertcat(-ca.sin(th), ca.cos(th), 0)
    b.nonholonomic("no_slip_1", ca.dot(vc1, e_f) - r1 * v["phi"], "wheel 1 rolls (5.51)")
    b.nonholonomic("no_slip_2", ca.dot(vc2, e_f) - r2 * v["phi"], "wheel 2 rolls (5.51)")
    b.nonholonomic("no_skid", ca.dot(vc1, e_l) + ca.dot(vc2, e_l), "combined no skid (5.51)")
    r1d, r2d = b.time_derivative(r1), b.time_derivative(r2)
    b.dissipation(0.5 * mu * (r1d**2 + r2d**2))
    b.input("beta")
    b.input("phi")
    return b.build()


# --------------------------------------------------------------------------- geometry
def radii(z, beta, l):
    """(r_1, r_2) of 5.48."""
    c = np.cos(beta)
    return (z - l * np.sin(beta)) / c, (z + l * np.sin(beta)) / c


def static_height(params: dict) -> float:
    """Height at rest on flat ground, β = 0: 2k (z − r_i) + (M + 2m) g = 0."""
    return float(params["r_i"] - (params["M"] + 2 * params["m"]) * params["g"] / (2 * params["k"]))


def initial(params: dict) -> dict:
    """At rest at the static height (assumed start of every 5.3.2 run)."""
    return {"z": static_height(params)}


# --------------------------------------------------------------------------- steady state
@lru_cache(maxsize=1)
def _steady_solver():
    """Newton solver of the steady-turn force balance, built once.

    Unknowns w = (z, τ_β, τ_φ, λ̇_1..3); parameters (v, κ, model parameters, γ). The
    coordinates of a steady turn of curvature κ at speed v (pose at the origin,
    heading 0) are β = atan(z κ), φ̇ = v / (z cos β), θ̇ = v κ, (ẋ, ẏ) = (v, 0),
    (ẍ, ÿ) = (0, v² κ); the six Euler–Lagrange rows must hold with the inputs and
    multipliers as unknowns.
    """
    from dde.mechanics import derive

    sysm = build()
    eom = derive(sysm)
    w = ca.SX.sym("w", 6)
    vk = ca.SX.sym("vk", 2)
    zz, speed, kap = w[0], vk[0], vk[1]
    be = ca.atan(zz * kap)
    phid = speed / (zz * ca.cos(be))
    q = ca.vertcat(0, 0, zz, 0, be, 0)
    qd = ca.vertcat(speed, 0, 0, speed * kap, 0, phid)
    qdd = ca.vertcat(0, speed**2 * kap, 0, 0, 0, 0)
    res = eom.el_residual(qdd, w[1:3], w[3:])
    res = ca.substitute([res], [sysm.q, sysm.qd], [q, qd])[0]
    g = ca.Function("steady", [w, ca.vertcat(vk, sysm.p)], [res])
    rf = ca.rootfinder("steady_rf", "newton", g, {"abstol": 1e-12, "max_iter": 100})
    return rf, g, sysm.parameter_names


def steady_state(speed: float, kappa: float, params: dict) -> dict:
    """Steady roll at ``speed`` on curvature ``kappa``: z̄, β̄, φ̇̄, inputs and λ̇.

    Returns a dict with ``z``, ``beta``, ``phi_dot``, ``tau_beta``, ``tau_phi`` and
    ``lambda_dot`` (3,), the Euler–Lagrange residual ``residual`` (≈ 0).
    """
    rf, g, names = _steady_solver()
    p = [float(params[n]) for n in names]
    z0 = static_height(params)
    w0 = [z0, 0, 0, 0, 0, 0]
    sol = np.array(rf(w0, [speed, kappa, *p])).ravel()
    z = float(sol[0])
    beta = float(np.arctan(z * kappa))
    phid = speed / (z * np.cos(beta))
    res = float(np.max(np.abs(np.array(g(sol, [speed, kappa, *p])))))
    return {"z": z, "beta": beta, "phi_dot": phid, "tau_beta": float(sol[1]),
            "tau_phi": float(sol[2]), "lambda_dot": sol[3:], "residual": res}


def nominal_coordinates(ref, params: dict) -> tuple[dict, dict, dict]:
    """q̄, q̄̇, q̄̈ along a planar reference (5.3.1).

    ``ref.point == "com"`` (the thesis' reading): the centre of mass follows the path.
    θ̄ is the path heading atan2(ẏ, ẋ); for each (speed, curvature) the steady state
    gives z̄ (force balance), β̄ = atan(z̄ κ) (N1 − N2 with N3) and φ̇̄ = v/(z̄ cos β̄)
    (N1 + N2); φ̄ = ∫ φ̇̄ dt. Exact (dynamically feasible, residual ~1e-12) on lines and
    circles at constant speed; on a Dubins path β̄ and z̄ jump at the arc/line joins,
    where the nominal is not feasible.

    ``ref.point == "contact_midpoint"``: the midpoint of the two contact points follows
    the path, exactly, through any C² curvature (:func:`contact_midpoint_nominal`).
    """
    if getattr(ref, "point", "com") == "contact_midpoint":
        return contact_midpoint_nominal(ref, params)
    v, kap = np.asarray(ref.v, float), np.asarray(ref.kappa, float)
    n = len(ref.t)
    z, be, phid = np.zeros(n), np.zeros(n), np.zeros(n)
    cache: dict[tuple[float, float], dict] = {}
    for i in range(n):
        key = (round(float(v[i]), 12), round(float(kap[i]), 12))
        if key not in cache:
            if key[0] == 0.0:
                cache[key] = {"z": static_height(params), "beta": 0.0, "phi_dot": 0.0}
            else:
                cache[key] = steady_state(key[0], key[1], params)
        s = cache[key]
        z[i], be[i], phid[i] = s["z"], s["beta"], s["phi_dot"]
    zero = np.zeros(n)
    phi = np.concatenate([[0.0], np.cumsum(0.5 * (phid[1:] + phid[:-1]) * np.diff(ref.t))])
    q = {"x": ref.x, "y": ref.y, "z": z, "theta": ref.psi, "beta": be, "phi": phi}
    qd = {"x": ref.xd, "y": ref.yd, "z": zero, "theta": ref.psid, "beta": zero, "phi": phid}
    qdd = {"x": ref.xdd, "y": ref.ydd, "z": zero, "theta": ref.psidd, "beta": zero, "phi": zero}
    return q, qd, qdd


# ------------------------------------------------------------ the contact-midpoint nominal
def contact_midpoint_offset(z, kappa):
    """w = z tan β̄ that makes the contact midpoint turn with curvature ``kappa``:
    κ = w / (z² + w²), the root w = 2κz² / (1 + √(1 − 4κ²z²)) that vanishes with κ."""
    return 2 * kappa * z**2 / (1 + np.sqrt(1 - 4 * kappa**2 * z**2))


@lru_cache(maxsize=1)
def _midpoint_functions():
    """q, q̇, q̈ and z̈ of the contact-midpoint nominal as CasADi functions.

    The midpoint of the contact points is Q = P − w e_n with w = z tan β (5.47–5.48 at
    z_c = 0), and the constraints give Q̇ = (v_f + w θ̇) e_f: Q moves like a unicycle
    with heading θ (N3 says v_l = ẇ). So along a path of Q with speed u and curvature
    κ(t): θ̇ = u κ, w = w(z, κ) (:func:`contact_midpoint_offset`), β = atan(w / z),
    P = Q + w e_n, φ̇ = u (1 − w κ) / (z cos β) (N1 + N2). Everything follows from
    s = (x_Q, y_Q, θ, κ, κ̇, z, ż); z itself obeys the one Euler–Lagrange combination
    that the two inputs and three multipliers cannot balance: [G, −∂b/∂z̈] (u, λ̇, z̈) =
    b|_{z̈=0} with G = [B_u, Aᵀ] and b = M q̈ + bias (2.21), solved exactly (6 × 6).
    """
    from dde.mechanics import derive

    sysm = build()
    eom = derive(sysm)
    s = ca.SX.sym("s", 7)
    xq, yq, th, kap, kapd, zz, zd = (s[i] for i in range(7))
    speed, kapdd, zdd = ca.SX.sym("u"), ca.SX.sym("kdd"), ca.SX.sym("zdd")
    w = 2 * kap * zz**2 / (1 + ca.sqrt(1 - 4 * kap**2 * zz**2))
    be = ca.atan2(w, zz)
    q5 = ca.vertcat(xq - w * ca.sin(th), yq + w * ca.cos(th), zz, th, be)
    sdot = ca.vertcat(speed * ca.cos(th), speed * ca.sin(th), speed * kap, kapd, kapdd, zd, zdd)
    qd = ca.vertcat(ca.jacobian(q5, s) @ sdot, speed * (1 - w * kap) / (zz * ca.cos(be)))
    qdd = ca.jacobian(qd, s) @ sdot
    q = ca.vertcat(q5, 0)  # φ is cyclic: its value enters nothing
    subs = lambda e: ca.substitute([e], [sysm.q, sysm.qd], [q, qd])[0]  # noqa: E731
    G = subs(ca.horzcat(eom.Bu, eom.A.T))
    b = subs(eom.M @ qdd + eom.bias)
    b1 = ca.jacobian(b, zdd)
    b0 = ca.substitute(b, zdd, 0)
    sol = ca.solve(ca.horzcat(G, -b1), b0)
    args = [s, speed, kapdd, sysm.p]
    zdd_fn = ca.Function("midpoint_zdd", args, [sol[-1]])
    coords = ca.Function("midpoint_coords", [*args, zdd], [q, qd, qdd])
    # right-hand side of (z, ż, φ) for the integration (heading and position do not enter)
    y = ca.SX.sym("y", 3)
    k3 = ca.SX.sym("k3", 3)
    s0 = ca.vertcat(0, 0, 0, k3[0], k3[1], y[0], y[1])
    rhs = ca.substitute(ca.vertcat(y[1], sol[-1], qd[5]), ca.vertcat(s, kapdd),
                        ca.vertcat(s0, k3[2]))
    rhs_fn = ca.Function("midpoint_rhs", [y, k3, speed, sysm.p], [rhs])
    return zdd_fn, coords, rhs_fn, sysm.parameter_names


def contact_midpoint_nominal(ref, params: dict) -> tuple[dict, dict, dict]:
    """Dynamically consistent q̄, q̄̇, q̄̈ with the contact midpoint on the path (see
    :func:`_midpoint_functions`): z̄(t) is integrated (CVODES, rtol 1e-11) from the
    steady height of the starting curvature, φ̄ = ∫ φ̇̄ along with it. The curvature
    must be C² (``ref.profile``: lines, circles, blended Dubins paths)."""
    from scipy.optimize import brentq

    if ref.profile is None:
        raise ValueError("the contact-midpoint nominal needs a C² curvature profile "
                         "(a dubins reference needs blend > 0)")
    zdd_fn, coords, rhs_fn, names = _midpoint_functions()
    p = [float(params[n]) for n in names]
    u = float(ref.v[0])
    if np.any(np.abs(np.asarray(ref.v) - u) > 0):
        raise ValueError("the contact-midpoint nominal needs a constant speed")

    def zdd(t, z, zd):
        k, kd, kdd = (float(np.asarray(a).ravel()[0]) for a in ref.profile(np.array([t])))
        return float(zdd_fn([0, 0, 0, k, kd, z, zd], u, kdd, p))

    t0 = float(ref.t[0])
    z_s = static_height(params)
    z0 = brentq(lambda z: zdd(t0, z, 0.0), 0.5 * z_s, float(params["r_i"]) * 1.5, xtol=1e-15)

    ts = ca.SX.sym("t")
    ys = ca.SX.sym("y", 3)
    ode = rhs_fn(ys, ca.vertcat(*ref.profile(ts)), u, p)
    grid = np.asarray(ref.t, float)
    integ = ca.integrator("midpoint_height", "cvodes", {"x": ys, "t": ts, "ode": ode},
                          t0, grid[1:], {"abstol": 1e-12, "reltol": 1e-11,
                                         "max_num_steps": 1_000_000})
    try:
        out = np.array(integ(x0=[z0, 0.0, 0.0])["xf"])
    except RuntimeError as exc:  # pragma: no cover - a smooth, stable height dynamics
        raise ValueError(f"contact-midpoint nominal: height integration failed: {exc}") from None
    sol_y = np.hstack([np.array([[z0], [0.0], [0.0]]), out])
    z, zd, phi = sol_y
    k, kd, kdd = ref.profile(ref.t)
    S = np.stack([ref.x, ref.y, ref.psi, k, kd, z, zd])
    n = len(ref.t)
    zdd_v = np.array(zdd_fn.map(n)(S, u, kdd, p)).ravel()
    Q, QD, QDD = (np.array(a) for a in coords.map(n)(S, u, kdd, p, zdd_v))
    Q[5] = phi
    q = {c: Q[i] for i, c in enumerate(COORDS)}
    qd = {c: QD[i] for i, c in enumerate(COORDS)}
    qdd = {c: QDD[i] for i, c in enumerate(COORDS)}
    return q, qd, qdd


# --------------------------------------------------------------------------- drawing
def geometry(x, y, z, th, be, l):
    """Wheel centres, contact points and radii along a trajectory (arrays (n, 3))."""
    c, s = np.cos(th), np.sin(th)
    cb, sb = np.cos(be), np.sin(be)
    P = np.stack([x, y, z], axis=1)
    axle = np.stack([-s * cb, c * cb, -sb], axis=1)  # R (0, 1, 0)
    down = np.stack([-s * sb, c * sb, cb], axis=1)  # R (0, 0, 1)
    r1, r2 = radii(z, be, l)
    w1, w2 = P + l * axle, P - l * axle
    return w1, w2, w1 - r1[:, None] * down, w2 - r2[:, None] * down, r1, r2, axle


def scene(traj, params, terrain=None):
    from dde.models.scene import Ring, Scene, Segments

    x, y, z, th, be, ph = (traj.column(c) for c in COORDS)
    w1, w2, c1, c2, r1, r2, axle = geometry(x, y, z, th, be, params["l"])
    P = np.stack([x, y, z], axis=1)
    ref = None
    if "x_desired" in traj.reference:
        ref = np.stack([traj.reference["x_desired"], traj.reference["y_desired"],
                        np.zeros_like(traj.t)], axis=1)
    return Scene(
        t=traj.t,
        rings=[Ring("robot/wheel_1", w1, axle, r1, ph), Ring("robot/wheel_2", w2, axle, r2, ph)],
        segments=[Segments("robot/axle", np.stack([w1, w2], axis=1)[:, None, :, :]),
                  Segments("robot/spokes", np.stack([np.stack([w1, c1], 1),
                                                     np.stack([w2, c2], 1)], axis=1))],
        actual_path=P * np.array([1.0, 1.0, 0.0]),
        reference_path=ref,
    )


# --------------------------------------------------------------------------- metrics
def disturbance_times(traj, threshold: float = 1e-3) -> list[float]:
    """Times of instantaneous jumps of a coordinate (impulse disturbances).

    A jump is a sample where a coordinate changes by more than ``threshold`` plus
    ten times what its rate can explain over the step.
    """
    t = traj.t
    if len(t) < 3:
        return []
    dt = np.diff(t)
    hits = np.zeros(len(t) - 1, bool)
    for c in ("z", "beta"):
        qv, qdv = traj.column(c), traj.column(f"{c}_dot")
        step = np.abs(np.diff(qv))
        explained = 0.5 * np.abs(qdv[1:] + qdv[:-1]) * dt
        hits |= step > threshold + 10 * explained
    return [float(t[i + 1]) for i in np.flatnonzero(hits)]


def recovery_time(t, err, t0: float, tol: float = RECOVERY_TOL, t1: float | None = None) -> float:
    """Time after ``t0`` until |err| < tol for good, up to ``t1`` (the next disturbance,
    default the end); inf if it has not settled by then."""
    win = (t >= t0) if t1 is None else (t >= t0) & (t < t1)
    ta, ea = t[win], np.abs(err[win])
    if ta.size == 0:
        return float("nan")
    bad = np.flatnonzero(ea >= tol)
    if bad.size == 0:
        return 0.0
    if bad[-1] == ta.size - 1:
        return float("inf")
    return float(ta[bad[-1] + 1] - t0)


def fit_circle(x, y) -> tuple[float, float, float]:
    """Least-squares circle (cx, cy, R) through points (exact for points on a circle)."""
    A = np.column_stack([2 * x, 2 * y, np.ones_like(x)])
    sol, *_ = np.linalg.lstsq(A, x**2 + y**2, rcond=None)
    cx, cy, c = sol
    return float(cx), float(cy), float(np.sqrt(c + cx**2 + cy**2))


def contact_midpoint(traj) -> tuple[np.ndarray, np.ndarray]:
    """Midpoint of the two contact points, Q = P − z tan β e_n (5.46–5.48)."""
    x, y, z, th, be = (traj.column(c) for c in ("x", "y", "z", "theta", "beta"))
    w = z * np.tan(be)
    return x + w * np.sin(th), y - w * np.cos(th)


def path_metrics(traj) -> dict:
    """Cross-track error, along-track lag, heading error and endpoint error against the
    reference path (``dde.control.tracking``), for any planar reference.

    With a smooth reference (``path_*`` columns) the tracked point is the one the
    reference is for (the contact midpoint or the centre of mass) and the path is the
    reference path itself; otherwise the centre of mass against its nominal (x̄, ȳ).
    The curvature changes (for ``max_cross_track_error_settled``) are those of the
    reference's curvature, or of the nominal heading's rate.
    """
    from dde.control.tracking import tracking_metrics

    ref, t = traj.reference, traj.t
    th = traj.column("theta")
    if "path_x" in ref:
        x, y = contact_midpoint(traj) if float(ref["path_contact_midpoint"][0]) > 0.5 else \
            (traj.column("x"), traj.column("y"))
        arrival = float(ref["path_arrival"][0]) if "path_arrival" in ref else None
        goal = ([float(ref[f"path_goal_{c}"][0]) for c in ("x", "y", "theta")]
                if arrival is not None else None)
        out = tracking_metrics(t, x, y, th, ref["path_x"], ref["path_y"], ref["path_theta"],
                               ref["path_kappa"], arrival=arrival, goal=goal)
        if arrival is not None:
            out["reference_goal_miss"] = float(ref["path_goal_miss"][0])
        return out
    psi = np.unwrap(ref["theta_desired"])
    ds = np.hypot(np.diff(ref["x_desired"]), np.diff(ref["y_desired"]))
    kappa = np.concatenate([[0.0], np.diff(psi) / np.maximum(ds, 1e-12)])
    kappa[1:][ds < 1e-12] = 0.0
    kappa = np.round(kappa, 6)  # the heading's rate from interpolated tables: keep jumps only
    return tracking_metrics(t, traj.column("x"), traj.column("y"), th, ref["x_desired"],
                            ref["y_desired"], ref["theta_desired"], kappa)


def metrics(traj, params) -> dict:
    """Tracking errors and β recovery (5.3.2).

    - for every path (:func:`path_metrics`): ``max_cross_track_error``,
      ``max_cross_track_error_settled``, ``max_along_track_lag``, ``max_heading_error``,
      ``endpoint_error``; ``path`` is ``line``, ``circle`` or ``general`` (no circle
      fit unless the reference heading turns at a constant rate);
    - ``max_lateral_error`` (line): largest distance of the centre of mass from the
      reference line; ``max_lateral_error_disturbed``: the same after the first
      disturbance (the start transient excluded);
    - ``rms_radial_error`` (circle): RMS of (distance to the circle's centre − R);
    - ``beta_recovery_<i>``: time after the i-th detected impulse until |β − β̄| < 0.01
      rad for good (up to the next impulse), ``beta_recovery`` the largest of them,
      ``beta_settle_initial`` the same from t = 0 to the first impulse;
    - ``max_z_error_after_<i>`` the largest |z − z̄| after the i-th impulse and
      ``z_recovery_<i>`` the time until |z − z̄| < 5 mm for good.
    """
    out: dict = {}
    ref = traj.reference
    if "x_desired" not in ref:
        return out
    t = traj.t
    x, y = traj.column("x"), traj.column("y")
    xr, yr, psi = ref["x_desired"], ref["y_desired"], ref["theta_desired"]
    ex, ey = x - xr, y - yr
    times = disturbance_times(traj)
    t_first = times[0] if times else None
    out["disturbance_times"] = ", ".join(f"{v:g}" for v in times)
    out["rms_position_error"] = float(np.sqrt(np.mean(ex**2 + ey**2)))
    out["final_position_error"] = float(np.hypot(ex[-1], ey[-1]))
    out.update(path_metrics(traj))
    dpsi = np.diff(np.unwrap(psi))
    if np.ptp(psi) < 1e-9:  # a line through the reference points
        lateral = -(x - xr) * np.sin(psi) + (y - yr) * np.cos(psi)
        out["path"] = "line"
        out["max_lateral_error"] = float(np.max(np.abs(lateral)))
        if t_first is not None:
            out["max_lateral_error_disturbed"] = float(np.max(np.abs(lateral[t >= t_first])))
        out["final_lateral_error"] = float(abs(lateral[-1]))
    elif np.ptp(dpsi) > 1e-6 * np.max(np.abs(dpsi)):  # not a circle: no circle fit
        out["path"] = "general"
    else:
        cx, cy, R = fit_circle(xr, yr)
        radial = np.hypot(x - cx, y - cy) - R
        out["path"] = "circle"
        out["circle_radius"] = R
        out["rms_radial_error"] = float(np.sqrt(np.mean(radial**2)))
        out["max_radial_error"] = float(np.max(np.abs(radial)))
        out["final_radial_error"] = float(abs(radial[-1]))
    if "beta_desired" in ref:
        eb = traj.column("beta") - ref["beta_desired"]
        ez = traj.column("z") - ref["z_desired"]
        out["beta_settle_initial"] = recovery_time(t, eb, 0.0, t1=t_first)
        bounds = [*times, None]
        for i, td in enumerate(times):
            out[f"beta_recovery_{i + 1}"] = recovery_time(t, eb, td, t1=bounds[i + 1])
            win = (t >= td) if bounds[i + 1] is None else (t >= td) & (t < bounds[i + 1])
            out[f"max_z_error_after_{i + 1}"] = float(np.max(np.abs(ez[win])))
            out[f"z_recovery_{i + 1}"] = recovery_time(t, ez, td, Z_RECOVERY_TOL, bounds[i + 1])
        out["beta_recovery"] = max((out[f"beta_recovery_{i + 1}"] for i in range(len(times))),
                                   default=0.0)
        out["max_beta_error_final_quarter"] = float(np.max(np.abs(eb[t >= 0.75 * t[-1]])))
    if traj.residuals_nonholonomic is not None:
        res = np.max(np.abs(traj.residuals_nonholonomic), axis=1)
        out["max_constraint_residual"] = float(np.max(res))
        out["final_constraint_residual"] = float(res[-1])
    # ∫ |u|² dt: the integrator's quadratures (docs/output-format.md, "Integrals")
    out["control_effort"] = float(sum(traj.integral(f"effort_{n}", traj.inputs[:, j] ** 2)
                                      for j, n in enumerate(traj.input_names)))
    return out


ENTRY = register(
    ModelEntry(
        name="simplified_3d",
        build=build,
        description="simplified 3D vehicle: centre of mass, two flexible wheels, lean steering "
        "(5.44–5.57)",
        equations="5.44–5.57",
        default_formulation="lambda_dot",
        default_gains={"alpha": 5.0, "beta": 5.0, "gamma": 5.0},
        scene=scene,
        initial=initial,
        metrics=metrics,
        nominal_coordinates=nominal_coordinates,
        module=sys.modules[__name__],
    )
)

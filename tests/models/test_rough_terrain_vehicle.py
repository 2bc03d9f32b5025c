"""The rough-terrain vehicle (thesis 5.20–5.43): structure, statics, physics, bump rejection."""

from __future__ import annotations

import copy
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from dde.mechanics import derive
from dde.models import rough_terrain_vehicle as rv
from dde.models import sfeir_flat as sf
from dde.paths import WORDS
from dde.run.assemble import build
from dde.simulate import simulate
from dde.simulate.run import initial_vector
from dde.spec import load_spec
from dde.terrain import terrain_from_spec

EXP = Path(__file__).resolve().parents[2] / "experiments"
BUMP = {"type": "gaussian", "center": [15.0, 0.0], "amplitude": 0.8, "sigma": [1.0, 0.8]}
TIGHT = {"method": "cvodes_bdf", "rtol": 1e-10, "atol": 1e-12}
I = {c: i for i, c in enumerate(rv.COORDS)}


def _spec(t_end, dt=0.02, terrain=None, controller=None, q=None, qdot=None, params=None,
          solver=None):
    raw = {"name": "test-rough", "model": {"name": "rough_terrain_vehicle",
                                           "params": dict(params or {})},
           "formulation": {"method": "lambda_dot", "alpha": 12.0, "beta": 12.0, "gamma": 12.0},
           "terrain": terrain or {"type": "flat"}, "horizon": {"t_end": t_end, "dt": dt},
           "initial": {"q": dict(q or {}), "qdot": dict(qdot or {})},
           "solver": solver or {"method": "cvodes_bdf", "rtol": 1e-8, "atol": 1e-10},
           "outputs": {"hdf5": False, "table": False, "rerun": False}}
    if controller is not None:
        raw["controller"] = controller
    return raw


def _run(raw):
    b = build(raw)
    b.experiment.solver.compile = "never"  # the VM (see the errata: Jacobian too big for gcc)
    return simulate(b.experiment), b


def _pd(alpha_rate=0.0, d_desired=0.0):
    return {"type": "pd", "laws": {
        "tau_alpha": {"coordinate": "alpha", "kp": 100.0, "kd": 10.0, "feedforward": 1.0,
                      "desired": {"type": "ramp", "slope": alpha_rate}},
        "tau_d": {"coordinate": "d", "kp": 10000.0, "kd": 100.0, "feedforward": 1.0,
                  "desired": d_desired}}}


def _bump_spec(t_end=14.0, enabled=False, side=1):
    raw = load_spec(EXP / ("fig-5.13-rough-bump-corrected.yaml" if enabled
                           else "fig-5.13-rough-bump-uncorrected.yaml"))
    raw["horizon"] = {"t_end": t_end, "dt": 0.02}
    raw["outputs"] = {"hdf5": False, "table": False, "rerun": False}
    if side == 2:  # the mirror image: the bump under wheel 2 (left)
        raw["terrain"]["center"] = [15.0, 2.5]
    return raw


@pytest.fixture(scope="module")
def flat():
    s = rv.build(terrain_from_spec({"type": "flat"}))
    return s, derive(s)


@pytest.fixture(scope="module")
def bumpy():
    s = rv.build(terrain_from_spec(BUMP))
    return s, derive(s)


@pytest.fixture(scope="module")
def uncorrected():
    return _run(_bump_spec())


# --------------------------------------------------------------------------- structure
def test_six_point_energy_is_the_declared_closed_form(bumpy):
    """5.25–5.27 (with the disk's dot product restored) summed over the six points of each
    wheel and of the disk equal the ring form the model declares."""
    s, _ = bumpy
    f = ca.Function("T", [s.q, s.qd, s.p], [s.kinetic, rv.six_point_kinetic(s)])
    rng = np.random.default_rng(7)
    p = s.parameter_vector()
    for _ in range(5):
        q, qd = rng.normal(size=13), rng.normal(size=13)
        q[[I["r1"], I["r2"]]] += 0.7
        T, T6 = (float(v) for v in f(q, qd, p))
        assert T > 1.0
        assert T == pytest.approx(T6, rel=1e-13)


def test_mass_matrix_rank_11_and_kkt_regular(bumpy, uncorrected):
    """M is singular (rank 11 of 13): a contact point shifted by r_i dδ_i along the rolling
    direction while δ_i turns moves no mass; the KKT matrix [M −Aᵀ; A 0] is regular."""
    s, e = bumpy
    tr, b = uncorrected
    f = ca.Function("MA", [s.q, s.qd, s.p], [e.M, e.A])
    p = b.experiment.system_parameters()
    pv = s.parameter_vector(p)
    t = tr.t
    for tk in (0.0, 5.0, 6.0, 7.0):  # at rest, climbing, on top, descending
        k = int(np.argmin(np.abs(t - tk)))
        q = np.array([tr.column(c)[k] for c in rv.COORDS])
        qd = np.array([tr.column(f"{c}_dot")[k] for c in rv.COORDS])
        M, A = (np.array(v, float) for v in f(q, qd, pv))
        sv = np.linalg.svd(M, compute_uv=False)
        assert sv[10] > 1e-3 * sv[0] and sv[11] < 1e-12 * sv[0]  # rank 11
        # the null directions: δ_i with the contact shifted by r_i along u_i
        R = rv.frame(ca.DM(q[I["theta"]]), ca.DM(q[I["beta"]]))[0]
        for i in (1, 2):
            Rd = np.array(R @ rv.rotation_y(-q[I[f"delta{i}"]]))
            u = Rd[:, 0]  # rolling direction (5.30)
            v = np.zeros(13)
            v[I[f"delta{i}"]] = 1.0
            v[I[f"x{i}"]], v[I[f"y{i}"]] = q[I[f"r{i}"]] * u[0], q[I[f"r{i}"]] * u[1]
            # the horizontal shift r u_h moves the contact by r u along the terrain (up to
            # the constraint residual of δ in the simulated state)
            assert np.linalg.norm(M @ v) < 1e-7 * np.linalg.norm(M)
            v[I[f"delta{i}"]] = 0.0  # the shift alone moves the wheel
            assert np.linalg.norm(M @ v) > 1e-2 * np.linalg.norm(M)
        K = np.block([[M, -A.T], [A, np.zeros((8, 8))]])
        assert np.linalg.matrix_rank(K) == 21
        assert np.linalg.cond(K) < 1e6


def test_lateral_weights_follow_the_disk(flat):
    """Erratum 5.31: with d > 0 (towards wheel 1) wheel 1 gets the larger weight (1 + d/L)/2;
    traction_sign = −1 is the printed (1 ∓ d)/2 sign."""
    s, e = flat
    f = ca.Function("A", [s.q, s.qd, s.p], [e.A_N])
    q = np.zeros(13)
    q[[I["r1"], I["r2"]]] = 0.65
    q[I["y2"]] = 2.5
    q[I["d"]] = 0.5
    for sign, (w1, w2) in ((1.0, (0.7, 0.3)), (-1.0, (0.3, 0.7))):
        A = np.array(f(q, np.zeros(13), s.parameter_vector({"traction_sign": sign})))
        row = A[2]  # no_skid: w1 V_con,1·ℓ1 + w2 V_con,2·ℓ2 with ℓ = e_n at θ = 0
        assert row[I["y1"]] == pytest.approx(w1, abs=1e-14)
        assert row[I["y2"]] == pytest.approx(w2, abs=1e-14)


def test_contact_angle_constraint_is_4_20_when_upright(bumpy):
    """5.33 with δ = atan2(∇f·e_f, cos β − sin β ∇f·e_n) reduces to 4.20 at β = 0."""
    s, e = bumpy
    f = ca.Function("H", [s.q, s.p], [e.H])
    p = s.parameter_defaults()
    terrain = terrain_from_spec(BUMP)
    for x, y, th in ((13.5, 0.3, 0.2), (16.0, -0.5, -0.4)):
        gx, gy = np.ravel(terrain._grad_np(np.array(x), np.array(y), terrain.parameters()))
        q = np.zeros(13)
        q[[I["x1"], I["y1"], I["theta"]]] = x, y, th
        q[I["delta1"]] = np.arctan(gx * np.cos(th) + gy * np.sin(th))
        H = np.array(f(q, s.parameter_vector(p))).ravel()
        assert abs(H[3]) < 1e-14 and abs(np.arctan(gx * np.cos(th) + gy * np.sin(th))) > 0.05


# --------------------------------------------------------------------------- statics
def test_rest_on_flat_ground_is_an_equilibrium_with_static_radii():
    """At rest, disk centred: q̈ = 0 to 1e-12 and r_i = r_ini − (m_i + m_d/2) g / k."""
    tr, b = _run(_spec(2.0, 0.1, controller=_pd(), solver=TIGHT))
    exp = b.experiment
    p = exp.system_parameters()
    share = p["m_1"] + p["m_d"] / 2
    r_static = p["r_ini"] - share * p["g"] / p["k"]
    assert r_static == pytest.approx(0.6519, abs=1e-12)
    assert rv.static_radii(p) == (pytest.approx(r_static, abs=1e-15),) * 2
    x0 = initial_vector(exp)
    xdot = np.array(exp.loop.function("rhs")(0.0, x0, exp.param_vector())).ravel()
    assert np.max(np.abs(xdot[13:26])) < 1e-12  # accelerations
    for c in ("r1", "r2"):
        assert np.max(np.abs(tr.column(c) - r_static)) < 1e-12
    # Newton on the engine's own potential gives the same rest state
    st = rv.static_state(p)
    assert st["r1"] == pytest.approx(r_static, abs=1e-12) and abs(st["beta"]) < 1e-14
    # Table 5.3's k = 25 N/m would put the wheel centres below ground
    assert p["r_ini"] - share * p["g"] / 25.0 < 0


def test_released_uncompressed_settles_at_static_radii():
    raw = _spec(8.0, 0.05, controller=_pd(), q={"r1": 0.75, "r2": 0.75}, solver=TIGHT)
    tr, b = _run(raw)
    r_static = rv.static_radii(b.experiment.system_parameters())[0]
    r = tr.column("r1")
    assert r.min() < r_static - 0.02  # it really fell and bounced
    assert abs(r[-1] - r_static) < 1e-5 and abs(tr.column("r2")[-1] - r_static) < 1e-5
    assert np.max(np.abs(tr.column("beta"))) < 1e-10  # and stayed level


# --------------------------------------------------------------------------- vs sfeir_flat
def _sfeir_params(p):
    return {"m_b": p["m_1"] + p["m_2"], "m_d": p["m_d"], "r_i": p["r_ini"], "k": p["k"],
            "g": p["g"], "L": p["l"] / 2, "mu": p["mu"]}


@pytest.mark.parametrize("d", [0.0, 0.3, -0.6, 1.0])
@pytest.mark.parametrize("kp_d", [0.0, 10000.0])
def test_statics_agree_with_sfeir_flat(d, kp_d):
    """Same potential (5.28 = 5.7 with m_b = m_1 + m_2 at the wheel centres, L = l/2): the
    rest states agree, d here being −d there (5.24 puts d > 0 towards wheel 1, the right
    wheel; sfeir_flat's d > 0 is to the left), r1 = r_r, r2 = r_l."""
    p = rv.build().parameter_defaults()
    ours = rv.static_state(p, d, kp_d)
    theirs = sf.static_state(_sfeir_params(p), -d, kp_d if kp_d else None)
    assert ours["beta"] == pytest.approx(theirs["beta"], abs=1e-12)
    assert ours["r1"] == pytest.approx(theirs["r_r"], abs=1e-12)
    assert ours["r2"] == pytest.approx(theirs["r_l"], abs=1e-12)
    assert ours["d"] == pytest.approx(-theirs["d"], abs=1e-12)
    if d:
        # the path curvature of the axle centre at that tilt is the same too
        assert ours["curvature"] == pytest.approx(theirs["curvature"], rel=1e-10)


def test_rolling_kinematics_agree_with_sfeir_flat(flat):
    """At a static tilt, the velocities the constraints allow give the same path curvature
    of the axle centre, θ̇ = φ̇ sin β, and a centre speed r φ̇ cos²β (sfeir_flat: r φ̇; it
    constrains the wheel centres, this model the contact points)."""
    s, e = flat
    p = s.parameter_defaults()
    st = rv.static_state(p, 0.8, 10000.0)
    q = np.array([st[c] for c in rv.COORDS])
    fV = ca.Function("V", [s.q, s.qd, s.p], [ca.vertcat(e.H_dot, e.N),
                                             ca.jacobian(ca.vertcat(e.H_dot, e.N), s.qd)])
    c, J = (np.array(v, float) for v in fV(q, np.zeros(13), s.parameter_vector(p)))
    free = [I["phi"]]
    dep = [i for i in range(13) if i not in free + [I["r1"], I["r2"], I["d"], I["alpha"]]]
    qd = np.zeros(13)
    qd[I["phi"]] = 1.0
    qd[dep] = np.linalg.solve(J[:, dep], -J[:, free].ravel())
    beta, r = st["beta"], 0.5 * (st["r1"] + st["r2"])
    assert qd[I["theta"]] == pytest.approx(np.sin(beta), rel=1e-12)
    # axle-centre velocity from the model's own point P_c
    vc = np.array(ca.Function("v", [s.q, s.qd, s.p],
                              [ca.jtimes(s.points["centre"], s.q, s.qd)])(
        q, qd, s.parameter_vector(p))).ravel()
    assert vc[2] == pytest.approx(0.0, abs=1e-14)
    v = np.hypot(vc[0], vc[1])
    assert v == pytest.approx(r * np.cos(beta) ** 2, rel=1e-12)
    assert qd[I["theta"]] / v == pytest.approx(np.sin(beta) / (r * np.cos(beta) ** 2), rel=1e-12)


def test_accelerations_from_rest_agree_with_sfeir_flat():
    """From rest, β = d = 0, under the same τ_α the two models accelerate alike once
    sfeir_flat's constant inertias are the six-point rings' (J_b2 = (m_1 + m_2) r², J_d2 =
    m_d r_d²). Under τ_d they do not (docs/errata.md: the rims' radial energy and the
    ring inertias about the forward axis enter the roll β of this model)."""
    p = rv.build().parameter_defaults()
    r = rv.static_radii(p)[0]
    tau = np.array([0.0, 3.0])  # (τ_d, τ_α)
    # this model: the KKT solve of the engine at the rest state
    s = rv.build(terrain_from_spec({"type": "flat"}))
    e = derive(s)
    from dde.mechanics.formulations import solve_accelerations

    u = ca.SX.sym("u", 2)
    c_acc = ca.vertcat(-e.N_dot_bias, -e.H_ddot_bias)
    qdd, _ = solve_accelerations(e, u, c_acc)
    q0 = np.array([rv.initial(p).get(c, 0.0) for c in rv.COORDS])
    ours = np.array(ca.Function("a", [s.q, s.qd, s.p, u], [qdd])(
        q0, np.zeros(13), s.parameter_vector(p), tau)).ravel()
    # sfeir_flat with matching inertias
    s2 = sf.build()
    e2 = derive(s2)
    p2 = {**_sfeir_params(p), "J_b2": (p["m_1"] + p["m_2"]) * r**2,
          "J_d2": p["m_d"] * p["r_d"] ** 2}
    u2 = ca.SX.sym("u", 2)
    qdd2, _ = solve_accelerations(e2, u2, ca.vertcat(-e2.N_dot_bias, -e2.H_ddot_bias))
    q2 = np.zeros(8)
    q2[sf.COORDS.index("r")] = r
    theirs = np.array(ca.Function("a", [s2.q, s2.qd, s2.p, u2], [qdd2])(
        q2, np.zeros(8), s2.parameter_vector(p2), tau)).ravel()
    th = dict(zip(sf.COORDS, theirs, strict=True))
    assert abs(ours[I["phi"]]) > 0.1
    for mine, their in (("phi", "phi"), ("alpha", "alpha"), ("x1", "x"), ("x2", "x")):
        assert ours[I[mine]] == pytest.approx(th[their], rel=1e-12, abs=1e-14)
    for c in ("theta", "beta", "r1", "r2", "d", "y1", "y2"):
        assert abs(ours[I[c]]) < 1e-12
    # under τ_d the two models differ (documented modelling choices)
    ours_d = np.array(ca.Function("a", [s.q, s.qd, s.p, u], [qdd])(
        q0, np.zeros(13), s.parameter_vector(p), [10.0, 0.0])).ravel()
    theirs_d = np.array(ca.Function("a", [s2.q, s2.qd, s2.p, u2], [qdd2])(
        q2, np.zeros(8), s2.parameter_vector(p2), [-10.0, 0.0])).ravel()
    assert -theirs_d[sf.COORDS.index("d")] == pytest.approx(10.0 / p["m_d"], rel=1e-3)
    assert ours_d[I["d"]] > 1.3 * 10.0 / p["m_d"]  # 3.54 against 2.50 m/s² (docs/errata.md)


def test_spinning_rims_expand():
    """Straight rolling: the six-point rims' centrifugal term m_i r φ̇² stretches the springs,
    r_i = (k r_ini − (m_i + m_d/2) g) / (k − m_i φ̇²) (sfeir_flat has constant inertias and no
    such term)."""
    tr, b = _run(_spec(12.0, 0.05, controller=_pd(alpha_rate=-10.0)))
    p = b.experiment.system_parameters()
    phd = tr.column("phi_dot")[-1]
    assert phd > 1.5
    w = (p["m_1"] + p["m_d"] / 2) * p["g"]
    expect = (p["k"] * p["r_ini"] - w) / (p["k"] - p["m_1"] * phd**2)
    assert tr.column("r1")[-1] == pytest.approx(expect, abs=2e-6)
    assert expect - rv.static_radii(p)[0] > 4e-3
    assert abs(tr.column("theta")[-1]) < 1e-9  # and it rolls straight


# --------------------------------------------------------------------------- energy
def test_energy_conserved_without_inputs_and_damping():
    """Inputs and damping off, over the bump: T + U is constant to integration tolerance."""
    raw = _spec(3.0, 0.01, terrain=BUMP, controller={"type": "constant"},
                q={"x1": 13.0, "x2": 13.0, "y1": 0.0, "y2": 2.5},
                qdot={"phi": 5.0, "x1": 3.3, "x2": 3.3, "alpha": 5.0},
                params={"mu": 0.0}, solver=TIGHT)
    tr, _ = _run(raw)
    E = tr.energy
    assert tr.column("x1")[-1] > 15.5  # it went over the top
    assert np.max(np.abs(tr.column("delta1"))) > 0.2
    assert np.max(np.abs(E - E[0])) < 1e-8 * E[0]
    assert np.max(np.abs(tr.work_input)) == 0.0 and np.max(np.abs(tr.work_dissipated)) == 0.0


def test_energy_balance_closes_with_inputs_and_damping(uncorrected):
    tr, _ = uncorrected
    bal = tr.energy_balance()
    scale = np.max(np.abs(tr.work_input)) + np.max(np.abs(tr.work_dissipated))
    assert tr.work_dissipated[-1] > 0.1 and scale > 10.0
    assert np.max(np.abs(bal)) < 1e-6 * scale


def test_constraint_residuals(uncorrected):
    tr, _ = uncorrected
    assert np.max(np.abs(tr.residuals_holonomic)) < 1e-6
    assert np.max(np.abs(tr.residuals_nonholonomic)) < 1e-6
    assert np.max(np.abs(tr.column("delta1"))) > 0.3  # the bump was steep


# --------------------------------------------------------------------------- Section 5.2.3 runs
def test_flat_dubins_run_ends_near_goal():
    """Figs. 5.11–5.12: the planned circle–line–circle run arrives within 1.5 m of (30, 30)."""
    raw = load_spec(EXP / "fig-5.11-rough-dubins-flat.yaml")
    raw["outputs"] = {"hdf5": False, "table": False, "rerun": False}
    # (controller state is read from the experiment's parameters: build() shares one
    # closed loop, and its controller object, between specs of the same structure)
    plan = build(raw).experiment.params
    raw["horizon"] = {"t_end": float(np.ceil(plan["plan_arrival"])) + 1.0, "dt": 0.05}
    tr, b = _run(raw)
    m = rv.metrics(tr, b.experiment.system_parameters())
    assert WORDS[int(plan["plan_word"])] == "LSR"  # circle–line–circle, left first
    assert m["position_error"] < 1.5 and m["orientation_error"] < 0.05
    # off its own planned path (up to the planned arrival, metrics for the Monte-Carlo
    # study): cross-track to the plan stays within the distance to the plan's pose scale
    at_arrival = np.interp(plan["plan_arrival"], tr.t, np.hypot(
        *(np.array(rv.trajectory_centre(tr, b.experiment.system_parameters()))
          - np.array([tr.reference["plan_x"], tr.reference["plan_y"]]))))
    assert 0.0 < m["max_cross_track_error"] < 1.5 and at_arrival < 1.5
    d = tr.column("d")
    assert d.min() < -0.9 and d.max() > 0.9  # disk to wheel 2 (left arc), then to wheel 1
    assert plan["plan_v_turn"] > plan["plan_v_straight"]  # faster in the turns (thesis 5.2.3)


def test_bump_turns_vehicle_towards_bump(uncorrected):
    """Fig. 5.13a: the added terrain under wheel 1 (right) turns the vehicle to the right."""
    tr, b = uncorrected
    m = rv.metrics(tr, b.experiment.system_parameters())
    assert m["mean_heading_change_after_bump"] < -0.02
    assert m["lateral_offset_final"] < 0
    assert np.all(np.abs(tr.column("d")) < 1e-2)  # the disk stayed centred


def test_mirrored_bump_mirrors_heading(uncorrected):
    tr1, b1 = uncorrected
    tr2, b2 = _run(_bump_spec(side=2))
    th1, th2 = tr1.column("theta"), tr2.column("theta")
    assert np.max(np.abs(th1 + th2)) < 1e-6 * np.max(np.abs(th1))
    assert np.max(np.abs(tr1.column("r1") - tr2.column("r2"))) < 1e-6
    m1 = rv.metrics(tr1, b1.experiment.system_parameters())
    m2 = rv.metrics(tr2, b2.experiment.system_parameters())
    key = "mean_heading_change_after_bump"
    assert m2[key] == pytest.approx(-m1[key], rel=1e-5)


def test_open_loop_correction_cancels_heading_change(uncorrected):
    """Fig. 5.13: the d correction computed at build time leaves at most 20 % of the
    uncorrected heading change after the bump."""
    tr0, b0 = uncorrected
    tr, b = _run(_bump_spec(enabled=True))
    rep = b.experiment.params
    assert rep["corr_iterations"] >= 1 and rep["corr_cost"] < 0.1 * rep["corr_cost_uncorrected"]
    p = b.experiment.system_parameters()
    m0, m = rv.metrics(tr0, p), rv.metrics(tr, p)
    key = "mean_heading_change_after_bump"
    assert abs(m[key]) <= 0.2 * abs(m0[key])
    assert abs(m["lateral_offset_final"]) < 0.5 * abs(m0["lateral_offset_final"])
    d = tr.reference["d_desired"]
    on = (tr.t > rep["corr_t_in"]) & (tr.t < rep["corr_t_out"])
    # net towards the wheel on even ground (thesis 5.2.3): ∫ d dt < 0 over the bump
    assert np.trapezoid(d[on], tr.t[on]) < 0
    assert np.max(np.abs(d)) < 0.2 * p["l"]  # a small move, well inside the axle


def test_correction_disabled_is_the_plain_pd_law(uncorrected):
    """bump_correction with enabled: false is exactly 5.43 with d_d = 0."""
    tr0, _ = uncorrected
    raw = _bump_spec()
    raw["controller"] = _pd(alpha_rate=-20.0)
    tr, _ = _run(copy.deepcopy(raw))
    assert np.max(np.abs(tr.column("theta") - tr0.column("theta"))) < 1e-9

"""Simplified 3D vehicle (thesis 5.44–5.57) and its LQR tracking (5.3.2, Figs. 5.14–5.20)."""

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from dde.analysis import simplified_3d as study
from dde.mechanics import derive
from dde.models import simplified_3d as S
from dde.run.assemble import build
from dde.simulate import simulate
from dde.spec import load_spec

EXP = Path(__file__).resolve().parents[2] / "experiments"
PARAMS = S.build().parameter_defaults()
NAMES = ["x", "y", "z", "theta", "beta", "phi", "x_dot", "y_dot", "z_dot", "theta_dot",
         "beta_dot", "phi_dot", "lambda_1", "lambda_2", "lambda_3"]
LINE = {"type": "line", "speed": 2.0}
CIRCLE = {"type": "circle", "radius": 5.0, "speed": 2.0}


def _random_states(n=20, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-2, 2, (n, 6))
    q[:, 2] = rng.uniform(0.2, 0.5, n)  # height
    q[:, 4] = rng.uniform(-0.6, 0.6, n)  # lean
    return q, rng.uniform(-3, 3, (n, 6))


# --------------------------------------------------------------------------- geometry, inertia
def test_mass_matrix_is_spd_and_the_printed_axle_makes_it_singular():
    pv = list(PARAMS.values())
    for axle, singular in ((S.CORRECTED_AXLE, False), (S.PRINTED_AXLE, True)):
        s = S.build(axle=axle)
        fM = ca.Function("M", [s.q, s.p], [derive(s).M])
        for q in _random_states()[0]:
            M = np.array(fM(q, pv))
            assert np.allclose(M, M.T, atol=1e-14)
            ev = np.linalg.eigvalsh(M)
            if singular:  # (l, 0, 0) is the forward axis: R_x(−β) leaves it, β moves no mass
                assert np.linalg.matrix_rank(M, tol=1e-10) == 5
                assert abs(M[4, 4]) < 1e-14
            else:
                assert ev.min() > 0.05, ev


def test_5_48_puts_the_contact_points_on_the_ground():
    pv = list(PARAMS.values())
    for axle, on_ground in ((S.CORRECTED_AXLE, True), (S.PRINTED_AXLE, False)):
        s = S.build(axle=axle)
        f = ca.Function("c", [s.q, s.p], [s.points["contact_1"][2], s.points["contact_2"][2]])
        heights = np.array([np.array(f(q, pv), float).ravel() for q in _random_states()[0]])
        if on_ground:
            assert np.max(np.abs(heights)) < 1e-14
        else:
            assert np.max(np.abs(heights)) > 0.05
    # the numeric drawing geometry agrees
    q, _ = _random_states(5)
    *_, c1, c2, r1, r2, _ = S.geometry(*q[:, :5].T, PARAMS["l"])
    assert np.max(np.abs(c1[:, 2])) < 1e-14 and np.max(np.abs(c2[:, 2])) < 1e-14
    np.testing.assert_allclose((r1, r2), S.radii(q[:, 2], q[:, 4], PARAMS["l"]))


def test_the_constraints_steer_by_lean():
    """N1–N3 give θ̇ = sin β φ̇, v_forward = z cos β φ̇, v_lateral = d/dt(z tan β)."""
    s = S.build()
    eom = derive(s)
    fN = ca.Function("N", [s.q, s.qd, s.p], [eom.N, eom.A_N])
    pv = list(PARAMS.values())
    for q, qd in zip(*_random_states(), strict=True):
        _, A = (np.array(v) for v in fN(q, qd, pv))
        # N is linear in q̇: solve A[:, (x, y, θ)] v = −A[:, (z, β, φ)] (ż, β̇, φ̇)
        dep, free = [0, 1, 3], [2, 4, 5]
        v = np.linalg.solve(A[:, dep], -A[:, free] @ qd[free])
        z, th, be = q[2], q[3], q[4]
        zd, bd, pd = qd[free]
        assert v[2] == pytest.approx(np.sin(be) * pd, abs=1e-12)
        assert v[0] * np.cos(th) + v[1] * np.sin(th) == pytest.approx(z * np.cos(be) * pd,
                                                                        abs=1e-12)
        lateral = -v[0] * np.sin(th) + v[1] * np.cos(th)
        assert lateral == pytest.approx(zd * np.tan(be) + z * bd / np.cos(be) ** 2, abs=1e-12)


# --------------------------------------------------------------------------- nominal
def test_steady_states_balance_the_forces():
    M, m, k, g, ri = (PARAMS[n] for n in ("M", "m", "k", "g", "r_i"))
    assert S.static_height(PARAMS) == pytest.approx(ri - (M + 2 * m) * g / (2 * k))
    for v in (1.0, 2.0, 4.0):
        s = S.steady_state(v, 0.0, PARAMS)
        z, phid = s["z"], s["phi_dot"]
        # springs + weight against the spin term of ½ m (r1² + r2²) φ̇²
        assert 2 * k * (z - ri) + (M + 2 * m) * g == pytest.approx(2 * m * z * phid**2, rel=1e-9)
        assert phid == pytest.approx(v / z) and s["beta"] == 0.0
        assert s["residual"] < 1e-10 and abs(s["tau_phi"]) < 1e-10
    for kappa in (0.2, -0.1):
        s = S.steady_state(2.0, kappa, PARAMS)
        assert np.tan(s["beta"]) == pytest.approx(s["z"] * kappa)  # R = z cot β
        # the lateral multiplier carries the centripetal force (N3 counts both contacts)
        assert s["lambda_dot"][2] == pytest.approx((M + 2 * m) * 4.0 * kappa / 2, rel=1e-9)
        assert s["residual"] < 1e-10


@pytest.mark.parametrize("reference", [LINE, CIRCLE])
def test_nominal_is_dynamically_feasible(reference):
    _, nom, _, _ = study.linearization(reference, t_end=4.0)
    assert np.max(nom.residual) < 1e-9  # inputs + λ̇ reproduce M q̈ + bias: no z residual
    assert np.max(nom.constraint_residual) < 1e-12


# --------------------------------------------------------------------------- controllability
def test_controllable_dimension_along_the_line():
    """8 of 15 by the staircase (tol 15·15·eps) and PBH (tol √eps); numpy's default
    rank of the raw controllability matrix gives the thesis' four."""
    rep = study.controllability_report(LINE)
    assert rep["methods"]["staircase"]["rank"] == 8
    assert rep["methods"]["pbh"]["rank"] == 8
    assert rep["methods"]["scaled"]["rank"] == 8
    assert rep["naive"] == 4
    assert rep["decades"] > 20  # the raw Krylov matrix is hopelessly scaled
    st = rep["methods"]["staircase"]
    assert st["accepted"] > 1e-4 > 1e-13 > st["rejected"]  # a clean gap of > 9 decades
    dims = {name: study.controllability_report(LINE, ex)["methods"]["staircase"]["rank"]
            for name, ex in study.DECOMPOSITIONS.items() if name != "full"}
    assert dims == {"no-lambda": 8, "no-lambda-phi": 8, "no-lambda-phi-x": 7}


@pytest.mark.parametrize("gamma", [5.0, 8.0])
def test_uncontrollable_directions_are_constraints_momenta_and_rolling(gamma):
    names, nom, A_seq, B_seq = study.linearization(LINE, gamma=gamma)
    A, B = A_seq[0], B_seq[0]
    # Baumgarte modes: δN evolves as −γ δN whatever the input (left eigenvectors ∂N/∂x)
    s = S.build()
    eom = derive(s)
    dN = ca.Function("dN", [s.q, s.qd, s.p], [ca.jacobian(eom.N, ca.vertcat(s.q, s.qd))])
    W = np.hstack([np.array(dN(nom.X[0, :6], nom.X[0, 6:12], list(PARAMS.values()))),
                   np.zeros((3, 3))])
    np.testing.assert_allclose(W @ A, -gamma * W, atol=1e-9)
    np.testing.assert_allclose(W @ B, 0, atol=1e-12)
    # λ integrators: momentum minus constraint impulse is conserved (x, y, yaw)
    M, m, l = PARAMS["M"], PARAMS["m"], PARAMS["l"]
    idx = {n: i for i, n in enumerate(names)}
    moments = []
    for terms in ({"x_dot": M + 2 * m, "lambda_1": -1, "lambda_2": -1},
                  {"y_dot": M + 2 * m, "lambda_3": -2},
                  {"theta_dot": 2 * m * l**2, "lambda_1": l, "lambda_2": -l}):
        w = np.zeros(15)
        for n, c in terms.items():
            w[idx[n]] = c
        moments.append(w)
    Wm = np.array(moments)
    np.testing.assert_allclose(Wm @ A, 0, atol=1e-9)
    np.testing.assert_allclose(Wm @ B, 0, atol=1e-12)
    # one more conserved functional without λ: the rolling relation of x, φ, z (φ excluded
    # → it is gone)
    keep = [i for i, n in enumerate(names) if not n.startswith("lambda")]
    E = study.conserved_functionals(A[np.ix_(keep, keep)], B[keep], 0.0)
    assert E.shape[0] == 1
    row = dict(zip([names[i] for i in keep], E[0], strict=True))
    assert abs(row["x"]) > 0.1 and abs(row["phi"]) > 0.1 and abs(row["z"]) > 0.1
    keep2 = [i for i in keep if names[i] != "phi"]
    assert study.conserved_functionals(A[np.ix_(keep2, keep2)], B[keep2], 0.0).shape[0] == 0
    total = sum(study.conserved_functionals(A, B, mu).shape[0] for mu in (0.0, -gamma))
    assert total == 15 - 8  # 3 Baumgarte + 3 momenta + 1 rolling relation


# --------------------------------------------------------------------------- closed loop
def _run(name: str, *over: str):
    b = build(load_spec(EXP / f"{name}.yaml", list(over)))
    tr = simulate(b.experiment)
    assert tr.complete, tr.failure
    return tr, S.metrics(tr, b.experiment.system_parameters()), b


@pytest.mark.parametrize("flavour", ["frozen", "riccati"])
def test_line_rejects_the_beta_impulse(flavour):
    # the line is time-invariant: a coarser gain grid gives the same gains, faster
    tr, m, _ = _run("fig-5.15-simplified3d-line-beta", "horizon.t_end=20",
                    "controller.gain_dt=0.1", f"controller.flavour={flavour}")
    assert m["disturbance_times"] == "15"
    assert 0 < m["beta_recovery_1"] < 4.0  # |β − β̄| < 0.01 rad for good
    assert np.max(np.abs(tr.column("beta") - tr.reference["beta_desired"])[-50:]) < 0.01
    assert m["max_lateral_error"] < 0.6  # the raw jump yaws and shifts the vehicle
    assert m["final_lateral_error"] < 0.02
    N = np.max(np.abs(tr.residuals_nonholonomic), axis=1)
    assert np.max(N[tr.t < 15.0]) < 1e-6  # until the raw jump the constraints hold
    assert N[-1] < 1e-6  # and Baumgarte has pulled them back afterwards
    assert N[np.searchsorted(tr.t, 15.0)] > 0.5  # the raw jump did violate them


def test_line_consistent_impulses_keep_the_constraints():
    tr, m, _ = _run("fig-5.17-simplified3d-line-z-beta-consistent", "horizon.t_end=20",
                    "controller.gain_dt=0.1")
    assert m["disturbance_times"] == "5, 15"
    assert np.max(np.abs(tr.residuals_nonholonomic)) < 1e-6
    assert m["beta_recovery_2"] < 4.0 and m["beta_recovery_1"] < 4.0
    assert m["z_recovery_1"] < 4.0  # the z impulse is counteracted too
    assert m["max_lateral_error_disturbed"] < 0.25
    assert m["final_position_error"] < 0.01


@pytest.mark.parametrize("flavour", ["frozen", "riccati"])
def test_circle_tracks_and_recovers(flavour):
    tr, m, _ = _run("fig-5.20-simplified3d-circle-beta", "controller.gain_dt=0.1",
                    f"controller.flavour={flavour}")
    assert m["path"] == "circle" and m["circle_radius"] == pytest.approx(5.0, abs=1e-3)
    assert m["rms_radial_error"] < 0.15
    assert m["max_radial_error"] < 0.5
    assert m["beta_recovery_1"] < 4.0
    assert m["final_radial_error"] < 0.02  # 15 s after the impulse
    assert m["final_position_error"] < 0.02
    assert m["final_constraint_residual"] < 1e-6


def test_feeding_back_lambda_leaves_a_tracking_offset():
    short = ("horizon.t_end=12", "controller.gain_dt=0.1")
    _, fed, _ = _run("fig-5.14-simplified3d-line", *short, "controller.exclude=[]")
    _, ok, b = _run("fig-5.14-simplified3d-line", *short)
    assert fed["final_position_error"] > 0.5  # λ error is permanent → steady input offset
    assert ok["final_position_error"] < 1e-4
    assert ok["max_constraint_residual"] < 1e-6
    assert set(np.asarray(b.experiment.controller.controllable_dim).tolist()) == {8}


# --------------------------------------------------------------------------- metrics
def test_recovery_time_and_disturbance_detection():
    t = np.linspace(0, 10, 1001)
    err = np.where(t >= 2, 0.4 * np.exp(-(t - 2)) * np.cos(5 * (t - 2)), 0.0)
    rec = S.recovery_time(t, err, 2.0)
    assert 3.0 < rec < 4.0  # 0.4 e^{−τ} < 0.01 from τ ≈ 3.7 on
    assert S.recovery_time(t, err, 2.0, t1=3.0) == float("inf")  # not settled by t1
    assert S.recovery_time(t, np.zeros_like(t), 0.0) == 0.0
    cx, cy, R = S.fit_circle(1 + 2 * np.cos(t), -3 + 2 * np.sin(t))
    assert (cx, cy, R) == pytest.approx((1.0, -3.0, 2.0))

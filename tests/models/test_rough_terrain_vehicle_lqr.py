"""The 13-coordinate rough-terrain vehicle in closed loop (issue 19, docs/extensions.md):
steady rolling from the model, the linearization of its λ̇ system, what τ_d, τ_α can
control, and LQR over the Fig. 5.13 bump."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from dde.control.linearize import Linearizer
from dde.control.lqr import lqr
from dde.models import rough_terrain_vehicle as RV
from dde.run.assemble import build
from dde.simulate import simulate
from dde.spec import load_spec

EXP = Path(__file__).resolve().parents[2] / "experiments"
SPEC = yaml.safe_load((EXP / "ext-rough-bump-lqr.yaml").read_text())
PARAMS = SPEC["model"]["params"]


def test_steady_roll_balances_springs_weight_and_rim_centrifugal_force():
    s0 = RV.steady_roll(1e-9, PARAMS)
    assert s0["r"] == pytest.approx(RV.static_radii(PARAMS)[0], abs=1e-9)  # at rest: static
    s = RV.steady_roll(2.6, PARAMS)
    assert s["residual"] < 1e-8 and np.all(s["tau"] == 0)  # nothing to hold on a line
    # six rim points m/6 at radius r spinning at φ̇ pull the wheel out by m r φ̇² (the
    # whole rim's centrifugal force, in the radial equation): k (r − r_ini) + (m + m_d/2) g
    # = m r φ̇² (each wheel carries half the disk)
    k, r_ini, g, m, md = (PARAMS[n] for n in ("k", "r_ini", "g", "m_1", "m_d"))
    r, phid = s["r"], s["phi_dot"]
    assert k * (r - r_ini) + (m + md / 2) * g == pytest.approx(m * r * phid**2, rel=1e-9)
    assert phid == pytest.approx(2.6 / r)


@pytest.fixture(scope="module")
def flat_line():
    spec = {**SPEC, "terrain": {"type": "flat"}, "horizon": {"t_end": 3.0, "dt": 0.05}}
    s = RV.steady_roll(2.6, PARAMS)
    spec["initial"] = {"q": {"x1": 0.0, "y1": 0.0, "x2": 0.0, "y2": 2.5, "theta": 0.0,
                             "r1": s["r"], "r2": s["r"]},
                       "qdot": {"x1": 2.6, "x2": 2.6, "phi": s["phi_dot"]}}
    spec["solver"] = {"method": "cvodes_bdf", "rtol": 1e-10, "atol": 1e-12}
    return build(spec).experiment


def test_the_nominal_solves_the_34_state_lambda_dot_system(flat_line):
    ctl, fos = flat_line.controller, flat_line.fos
    assert np.max(ctl.nominal.residual) < 1e-8  # KKT residual of 2.21 along the nominal
    assert np.max(ctl.nominal.constraint_residual) < 1e-12
    p = np.array([flat_line.params[n] for n in fos.parameter_names], float)
    f = np.array(Linearizer(fos)._f(ctl.nominal.X[0], ctl.nominal.U[0], p)[0]).ravel()
    np.testing.assert_allclose(f[:26], ctl.nominal.X[0, 13:26].tolist() + [0.0] * 13,
                               atol=1e-10)  # q̈ = 0, and q̇ as the nominal's


def test_linearization_matches_finite_differences_of_the_closed_loop(flat_line):
    """A − B K of the 34-state KKT/λ̇ system against central differences of the
    nonlinear closed loop f(x, ū − K (x − x̄))."""
    ctl, fos = flat_line.controller, flat_line.fos
    p = np.array([flat_line.params[n] for n in fos.parameter_names], float)
    lin = Linearizer(fos)
    xb, ub, K = ctl.nominal.X[5], ctl.nominal.U[5], ctl.K[5]

    def f(x):
        return np.array(lin._f(x, ub - K @ (x - xb), p)[0]).ravel()

    h = 1e-6
    J = np.column_stack([(f(xb + h * e) - f(xb - h * e)) / (2 * h) for e in np.eye(fos.nx)])
    A, B = lin.at(xb, ub, p)
    np.testing.assert_allclose(A - B @ K, J, atol=1e-6 * np.max(np.abs(J)))
    assert np.max(np.abs(K)) > 1.0  # a real feedback, not a zero gain


def test_what_the_disk_can_control(flat_line):
    """Open loop: a slowly growing lateral oscillation (Re 2.9e-4 s⁻¹, 0.11 rad/s) besides
    the integrators. With the multiplier states out, the angular momentum about the
    contact line is a conserved integrator that τ_α (internal) cannot change: no
    stabilizing LQR until α̇, the state it pins, is out too; then LQR stabilizes every
    designed state and leaves only the integrators at 0 (λ1–λ8, φ, α and the momentum)."""
    ctl, fos = flat_line.controller, flat_line.fos
    A, B = ctl.A_seq[0], ctl.B_seq[0]
    names = list(fos.state_names)
    ev = np.linalg.eigvals(A)
    grow = ev[ev.real > 1e-6]
    assert len(grow) == 2 and np.all(grow.real < 1e-3)
    assert np.abs(grow.imag) == pytest.approx([0.1105, 0.1105], abs=1e-3)
    lam = [n for n in names if n.startswith("lambda")]
    for exclude, ok in ((lam + ["phi", "alpha"], False), (lam + ["phi", "alpha", "alpha_dot"],
                                                           True)):
        keep = [i for i, n in enumerate(names) if n not in exclude]
        As, Bs = A[np.ix_(keep, keep)], B[keep]
        if ok:
            K = lqr(As, Bs, np.eye(len(keep)), 0.01 * np.eye(2)).K
            assert np.max(np.linalg.eigvals(As - Bs @ K).real) < -1e-3
        else:
            with pytest.raises(ValueError, match="not stabiliz|no stabilizing"):
                lqr(As, Bs, np.eye(len(keep)), 0.01 * np.eye(2))
    cl = np.linalg.eigvals(A - B @ ctl.K[0])
    assert np.max(cl.real) < 1e-9  # the experiment's gain: nothing unstable left
    assert np.sum(np.abs(cl) < 1e-9) == 8 + 2 + 1  # λ1–λ8, φ, α, the momentum
    assert np.max(cl.real[np.abs(cl) > 1e-9]) < -0.3  # the rest decays


def test_zero_error_straight_line_stays_on_the_nominal(flat_line):
    tr = simulate(flat_line)
    assert tr.complete
    for c in RV.COORDS:
        dev = np.max(np.abs(tr.column(c) - tr.reference[f"{c}_desired"]))
        assert dev < 1e-9, (c, dev)


def test_lqr_cancels_the_heading_change_of_the_fig_5_13_bump():
    exp = build(load_spec(EXP / "ext-rough-bump-lqr.yaml")).experiment
    tr = simulate(exp)
    assert tr.complete, tr.failure
    m = RV.metrics(tr, exp.system_parameters())
    assert m["bump_t_in"] < 6.0 < m["bump_t_out"]  # wheel 1 did cross the bump
    assert abs(m["mean_heading_change_after_bump"]) <= 0.005  # uncorrected: 0.044 rad
    assert abs(m["lateral_offset_final"]) < 0.01
    assert np.max(np.abs(tr.column("d"))) < 1.25  # the disk stays on the axle
    assert np.max(np.abs(tr.residuals_nonholonomic)) < 1e-6


# --------------------------------------------------------------------------- steady turns
def test_steady_turn_is_mirror_symmetric_and_meets_the_static_turn_at_low_speed():
    left, right = RV.steady_turn(1.3, 1 / 15, PARAMS), RV.steady_turn(1.3, -1 / 15, PARAMS)
    assert left["residual"] < 1e-8 and right["residual"] < 1e-8 and left["feasible"]
    assert right["beta"] == pytest.approx(-left["beta"], abs=1e-12)
    assert right["d"] == pytest.approx(-left["d"], abs=1e-9)
    assert left["d"] < 0  # a left turn moves the disk towards wheel 2 (the inner, left one)
    # slowly, the turn is the static equilibrium of the same disk offset (static_state: a
    # Newton solve on the potential alone, another code path): same lean and curvature
    slow = RV.steady_turn(1e-3, 1 / 15, PARAMS)
    st = RV.static_state(PARAMS, d_desired=slow["d"])
    assert st["curvature"] == pytest.approx(1 / 15, rel=1e-5)
    assert st["beta"] == pytest.approx(slow["beta"], rel=1e-5)
    # rolling faster needs more offset for the same curve (the rim's centrifugal load)
    assert abs(left["d"]) > abs(slow["d"])
    assert not RV.steady_turn(1.3, 1 / 6, PARAMS)["feasible"]  # |d| > l/2 for ρ = 6 m


def test_circle_nominal_solves_the_dae_and_the_arc_gain_stabilizes():
    spec = {**SPEC, "terrain": {"type": "flat"}, "horizon": {"t_end": 1.0, "dt": 0.05}}
    spec["controller"] = {**SPEC["controller"], "flavour": "frozen", "feedforward": True,
                          "reference": {"type": "circle", "radius": 15.0, "speed": 1.3}}
    exp = build(spec).experiment
    ctl = exp.controller
    assert np.max(ctl.nominal.residual) < 1e-8
    assert np.max(ctl.nominal.constraint_residual) < 1e-12
    assert ctl.nominal.U[0, 0] == pytest.approx(RV.steady_turn(1.3, 1 / 15, PARAMS)["tau"][0])
    cl = np.linalg.eigvals(ctl.A_seq[0] - ctl.B_seq[0] @ ctl.K[0])
    assert np.max(cl.real) < 1e-9
    assert np.max(cl.real[np.abs(cl) > 1e-9]) < -0.1


def test_lqr_turns_into_the_first_dubins_arc():
    """ext-dubins-rough-flat through its first (blended) join and 6 s of the left arc:
    the axle centre stays on the path, the disk goes to the steady turn's offset."""
    exp = build(load_spec(EXP / "ext-dubins-rough-flat.yaml", ["horizon.t_end=8"])).experiment
    tr = simulate(exp)
    assert tr.complete, tr.failure
    m = RV.metrics(tr, exp.system_parameters())
    assert m["max_cross_track_error"] < 0.1
    assert m["max_heading_error"] < 0.05
    d_turn = RV.steady_turn(1.3, 1 / 15, PARAMS)["d"]
    assert tr.column("d")[-1] == pytest.approx(d_turn, abs=0.05)
    assert np.max(np.abs(tr.residuals_nonholonomic)) < 1e-6

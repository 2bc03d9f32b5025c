"""Every formulation: conservation, agreement, and the thesis' drift argument."""

import numpy as np
import pytest

from tests.helpers import run, spec

THETA0 = 0.3
PEND_Q = {"x": float(np.sin(THETA0)), "y": float(-np.cos(THETA0))}
GAINS = {"alpha": 5.0, "beta": 5.0}  # the pendulum has no nonholonomic constraint: no gamma


def pendulum(method, t_end, rtol, **kw):
    solver = "idas" if method == "gear" else kw.pop("solver", "cvodes_bdf")
    form = {"method": method, **({} if method in ("differentiated", "gear") else
                                 {"sigma": 5.0, "gamma": 0.0} if method == "yun_sarkar" else GAINS)}
    return run(spec("pendulum", t_end, kw.pop("dt", 0.01), initial={"q": PEND_Q},
                    formulation=form,
                    solver={"method": solver, "rtol": rtol, "atol": rtol * 1e-2}))[0]


@pytest.mark.parametrize("method", ["baumgarte", "lambda_dot"])
def test_pendulum_energy_conserved_over_100_s(method):
    tr = pendulum(method, 100.0, 1e-10)
    E = tr.energy
    assert np.max(np.abs(E - E[0])) / abs(E[0]) < 1e-6
    assert np.max(np.abs(tr.residuals_holonomic)) < 1e-7


def test_small_angle_period():
    theta0 = 0.01
    tr = run(spec("pendulum", 20.0, 0.001,
                  initial={"q": {"x": float(np.sin(theta0)), "y": float(-np.cos(theta0))}},
                  formulation={"method": "lambda_dot", **GAINS},
                  solver={"rtol": 1e-11, "atol": 1e-13}))[0]
    x, t = tr.column("x"), tr.t
    i = np.where((x[:-1] > 0) & (x[1:] <= 0))[0]  # downward zero crossings
    tc = t[i] + x[i] / (x[i] - x[i + 1]) * (t[i + 1] - t[i])
    period = np.mean(np.diff(tc))
    assert period == pytest.approx(2 * np.pi * np.sqrt(1.0 / 9.81), rel=1e-3)


def test_differentiated_drifts_more_than_stabilized():
    """Thesis 2.2 and 3.1: unstabilized index reduction drifts off the constraint."""
    drift = {m: np.max(np.abs(pendulum(m, 100.0, 1e-6).residuals_holonomic))
             for m in ("differentiated", "baumgarte", "lambda_dot")}
    assert drift["differentiated"] > 20 * drift["baumgarte"]
    assert drift["differentiated"] > 20 * drift["lambda_dot"]


def test_all_formulations_agree_on_10_s():
    ref = pendulum("lambda_dot", 10.0, 1e-11)
    for method in ("differentiated", "baumgarte", "yun_sarkar", "gear"):
        tr = pendulum(method, 10.0, 1e-10)
        np.testing.assert_allclose(tr.state[:, :4], ref.state[:, :4], atol=2e-6,
                                   err_msg=method)


def test_scipy_and_sundials_agree():
    a = pendulum("baumgarte", 5.0, 1e-9, solver="dop853")
    b = pendulum("baumgarte", 5.0, 1e-9, solver="cvodes_bdf")
    np.testing.assert_allclose(a.state, b.state, atol=1e-6)


def test_lambda_dot_state_integrates_the_multiplier():
    tr = pendulum("lambda_dot", 2.0, 1e-10)
    lam = tr.column("lambda_1")
    lam_dot = tr.column("lambda_1_dot")
    integral = np.concatenate([[0], np.cumsum(0.5 * (lam_dot[1:] + lam_dot[:-1]) * np.diff(tr.t))])
    np.testing.assert_allclose(lam, integral, atol=1e-4)
    # physical check: the rod tension at the bottom balances gravity and centripetal force
    # λ(2x, 2y) is the constraint force; at rest-like small swings |force| ≈ m g
    force = 2 * np.abs(lam_dot) * 1.0
    assert np.all(np.abs(force - 9.81) < 9.81 * 0.2)


def test_energy_balance_closes_with_inputs_and_damping():
    """W_in and W_diss are exact quadratures: E − E0 − W_in + W_diss ≈ 0 (ideal constraints)."""
    raw = spec("flexible_wheel_2d", 10.0, 0.01, terrain={"type": "flat"},
               initial={"q": {"r": 1.0}},
               controller={"type": "pd", "laws": {"tau_theta": {
                   "coordinate": "theta", "kp": 100.0, "kd": 10.0,
                   "desired": {"type": "ramp", "slope": 0.5}}}},
               solver={"rtol": 1e-10, "atol": 1e-12})
    tr = run(raw)[0]
    assert tr.work_input[-1] > 0.01 and tr.work_dissipated[-1] > 0.01
    assert np.max(np.abs(tr.energy_balance())) < 1e-6 * tr.work_input[-1] + 1e-8

"""Differential drive (3.50–3.53): free rolling and the rigidity constraints."""

import numpy as np

from tests.helpers import run, spec

INIT = {"q": {"x1": 0.0, "y1": -0.5, "x2": 0.0, "y2": 0.5},
        "qdot": {"x1": 1.0, "x2": 1.0, "phi1": 1.0, "phi2": 1.0, "theta": 0.2}}


def test_free_motion_is_a_circle_with_conserved_energy():
    tr = run(spec("diff_drive", 10.0, 0.01, initial=INIT,
                  solver={"rtol": 1e-10, "atol": 1e-12}))[0]
    th = tr.column("theta")
    thd = tr.column("theta_dot")
    np.testing.assert_allclose(thd, thd[0], atol=1e-7)  # no torque: constant yaw rate
    xc = 0.5 * (tr.column("x1") + tr.column("x2"))
    yc = 0.5 * (tr.column("y1") + tr.column("y2"))
    v = np.hypot(np.gradient(xc, tr.t), np.gradient(yc, tr.t))
    R = v.mean() / thd[0]
    cx, cy = xc[0] - R * np.sin(th[0]), yc[0] + R * np.cos(th[0])
    np.testing.assert_allclose(np.hypot(xc - cx, yc - cy), R, rtol=1e-4)
    E = tr.energy
    assert np.max(np.abs(E - E[0])) < 1e-7 * E[0]
    assert np.max(np.abs(tr.residuals_holonomic)) < 1e-8
    assert np.max(np.abs(tr.residuals_nonholonomic)) < 1e-8


def test_wheel_rates_follow_the_turn():
    tr = run(spec("diff_drive", 1.0, 0.01, initial=INIT))[0]
    w1, w2, thd = tr.column("phi1_dot"), tr.column("phi2_dot"), tr.column("theta_dot")
    # wheel 1 is on the right (3.53): it turns faster in a left turn, by axle * theta_dot
    np.testing.assert_allclose(w1 - w2, 1.0 * thd, atol=1e-8)

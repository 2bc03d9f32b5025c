"""2D flexible wheel (4.1–4.18): static radius, Fig. 4.2 and Fig. 4.4 behaviour."""

import numpy as np
import pytest

from tests.helpers import run, spec

PD = {"type": "pd", "laws": {"tau_theta": {"coordinate": "theta", "kp": 100.0, "kd": 10.0,
                                           "desired": {"type": "ramp", "slope": 0.5}}}}
BUMP = {"type": "gaussian", "center": [10.0, 0.0], "amplitude": 1.0, "sigma": [1.0, 1.0]}


def test_settles_at_static_radius_of_4_12():
    tr = run(spec("flexible_wheel_2d", 8.0, 0.01, terrain={"type": "flat"},
                  initial={"q": {"r": 1.0}}))[0]
    assert tr.column("r")[-1] == pytest.approx(1.0 - 9.81 / 100.0, abs=1e-8)
    assert abs(tr.column("r")[0] - 1.0) < 1e-12


def test_fig_4_2_speed_reached_and_radius_grows():
    tr = run(spec("flexible_wheel_2d", 5.0, 0.005, terrain={"type": "flat"}, controller=PD,
                  formulation={"method": "lambda_dot", "gamma": 1.0}))[0]
    t, thd, r = tr.t, tr.column("theta_dot"), tr.column("r")
    assert abs(thd[-1] - 0.5) < 1e-3
    # centrifugal growth of 4.12: 2m r'' + m g + k r = m r thd^2 + k r0 at steady state
    r_ss = (100.0 * 1.0 - 9.81) / (100.0 - 0.25)
    assert r[-1] == pytest.approx(r_ss, rel=1e-4)
    assert r[-1] > r[0]
    assert np.max(np.abs(tr.residuals_nonholonomic)) < 1e-6
    # the PD law is not scaled by the inertia (erratum): theta_dot overshoots
    assert thd.max() > 0.55
    assert t[np.argmax(thd > 0.45)] < 0.5


def test_fig_4_4_radius_rises_on_slopes_and_returns():
    tr = run(spec("flexible_wheel_2d", 40.0, 0.01, terrain=BUMP, controller=PD,
                  formulation={"method": "lambda_dot", "gamma": 1.0}))[0]
    x, r = tr.column("x"), tr.column("r")
    before = r[(x > 4) & (x < 6)].mean()
    after = r[x > x[-1] - 1.0].mean()
    assert after == pytest.approx(before, abs=2e-3)
    up = r[(x > 8) & (x < 9.5)].max()
    top = r[np.argmin(np.abs(x - 10.0))]
    down = r[(x > 10.5) & (x < 12)].max()
    assert up > before + 2e-3 and down > before + 2e-3
    assert top < up and top < down
    assert np.max(np.abs(tr.residuals_nonholonomic)) < 1e-6


def test_scene_spoke_turns_with_the_wheel():
    """The replay's spoke is rim point 0 of 4.4 and turns the way the wheel rolls."""
    from dde.io.recording import _ring_geometry
    from dde.models.flexible_wheel_2d import scene

    tr, b = run(spec("flexible_wheel_2d", 2.0, 0.01, terrain={"type": "flat"}, controller=PD))
    (ring,) = scene(tr, b.experiment.params).rings
    _rim, spoke = _ring_geometry(ring.center, ring.axis, ring.radius, ring.spoke_angle)
    tip = spoke[:, 1] - ring.center
    th, r = tr.column("theta"), tr.column("r")
    rim_0 = r[:, None] * np.stack([np.cos(th), np.zeros_like(th), -np.sin(th)], axis=1)
    np.testing.assert_allclose(tip, rim_0, atol=1e-12)
    # rolling towards +x: the spoke turns about the axle +y at θ̇ > 0, so the centre moves
    # as ω × (centre − contact) (no slip on flat ground)
    x_dot = tr.column("x_dot")
    assert x_dot[-1] > 0.1
    turn = np.cross(tip[:-1], tip[1:]) @ ring.axis[0]
    assert np.all(np.sign(turn[x_dot[1:] > 1e-3]) == 1.0)
    omega = np.gradient(np.unwrap(ring.spoke_angle), tr.t)
    v_center = np.cross(omega[:, None] * ring.axis, ring.center - np.c_[tr.column("x"), 0 * th,
                                                                         0 * th])
    np.testing.assert_allclose(v_center[5:-5, 0], x_dot[5:-5], rtol=1e-2, atol=1e-3)

"""Path tracking errors (dde.control.tracking) against analytic cases."""

import numpy as np
import pytest

from dde.control.tracking import curvature_change_mask, project_onto_path, tracking_metrics

T = np.linspace(0.0, 10.0, 1001)
R, V = 5.0, 2.0


def _circle(radius, t, delay=0.0):
    a = -np.pi / 2 + V * (t - delay) / R
    return radius * np.cos(a), radius * np.sin(a), a + np.pi / 2


def test_a_concentric_circle_has_constant_cross_track_and_no_lag():
    xr, yr, psr = _circle(R, T)
    x, y, ps = _circle(R - 0.1, T)  # 0.1 m inside (left of a counter-clockwise path)
    e = project_onto_path(T, x, y, ps, xr, yr, psr)
    np.testing.assert_allclose(e.cross_track, 0.1, atol=1e-5)  # chord error v²dt²/(8R)
    # the same angle: on schedule (to the chord geometry, 1 % of a 2 cm sample spacing)
    np.testing.assert_allclose(e.along_track_lag, 0.0, atol=3e-4)
    np.testing.assert_allclose(e.heading, 0.0, atol=1e-3)


def test_a_delayed_vehicle_lags_by_speed_times_delay_with_zero_cross_track():
    xr, yr, psr = _circle(R, T)
    x, y, ps = _circle(R, T, delay=0.5)
    e = project_onto_path(T, x, y, ps, xr, yr, psr)
    on = T > 1.0
    np.testing.assert_allclose(e.along_track_lag[on], V * 0.5, rtol=1e-6)
    assert np.max(np.abs(e.cross_track[on])) < 1e-5
    # the state-minus-desired error of the thesis' plots mixes the two: 1 m chord
    chord = np.hypot(x - xr, y - yr)[on]
    np.testing.assert_allclose(chord, 2 * R * np.sin(V * 0.5 / (2 * R)), rtol=1e-9)


def test_metrics_settled_window_and_endpoint():
    t = np.linspace(0.0, 10.0, 1001)
    kappa = np.where(t < 4.0, 0.0, 0.2)
    busy = curvature_change_mask(t, kappa, settle=1.0)
    assert busy[np.searchsorted(t, 4.5)] and not busy[np.searchsorted(t, 5.2)]
    assert not busy[np.searchsorted(t, 3.0)]
    xr, yr = V * t, 0 * t
    y = np.where((t > 4.0) & (t < 4.8), 0.1, 0.01)  # a bump right after the change
    m = tracking_metrics(t, xr, y, 0 * t, xr, yr, 0 * t, kappa, arrival=5.0, goal=[10, 0, 0])
    assert m["max_cross_track_error"] == pytest.approx(0.1)
    assert m["max_cross_track_error_settled"] == pytest.approx(0.01)
    assert m["endpoint_error"] == pytest.approx(0.01, abs=1e-12)
    assert m["curvature_changes"] == 1
    late = tracking_metrics(t, xr, y, 0 * t, xr, yr, 0 * t, arrival=12.0, goal=[24, 0, 0])
    assert np.isnan(late["endpoint_error"])  # not arrived: no endpoint error


def test_ahead_of_the_last_reference_point_is_along_track_not_cross_track():
    t = np.linspace(0.0, 5.0, 501)
    xr, yr = V * t, 0 * t
    x, y = V * t + 0.3, 0 * t + 0.02  # 0.3 m ahead, 2 cm to the left
    e = project_onto_path(t, x, y, 0 * t, xr, yr, 0 * t)
    np.testing.assert_allclose(e.cross_track, 0.02, atol=1e-12)
    np.testing.assert_allclose(e.along_track_lag, -0.3, atol=1e-12)

"""Planar references: the blended (C² curvature) Dubins path (docs/extensions.md)."""

import numpy as np
import pytest

from dde.control.reference import reference_from_spec
from dde.errors import SpecError
from dde.paths import dubins_path

DUBINS = {"type": "dubins", "start": [0.0, 0.0, 0.0], "goal": [30.0, 30.0, 0.0], "radius": 6.0,
          "speed": 2.0, "hold": 2.0}


def _ref(t, **over):
    return reference_from_spec({**DUBINS, **over}, t, "controller.reference")


def test_without_blend_the_reference_is_the_exact_dubins_path():
    t = np.linspace(0.0, 24.0, 481)
    r = _ref(t)
    dp = dubins_path((0, 0, 0), (30, 30, 0), 6.0)
    on = t >= 2.0
    s = dp.sample_time(t[on] - 2.0, 2.0)
    np.testing.assert_array_equal(r.x[on], s.x)
    np.testing.assert_array_equal(r.kappa[on][:-1], np.where(s.s < dp.length, s.curvature,
                                                             0.0)[:-1])
    assert r.profile is None and not r.smooth and r.point == "com"


def test_blended_curvature_is_twice_differentiable_and_the_path_integrates_it():
    t = np.linspace(0.0, 26.0, 26001)
    r = _ref(t, blend=1.0)
    k, kd, kdd = r.profile(t)
    np.testing.assert_array_equal(k, r.kappa)
    assert np.max(np.abs(np.diff(k))) < 2e-3  # no jump at the joins
    # the derivatives are those of the curvature: they integrate back to it (trapezoid,
    # dt = 1 ms; the third derivative jumps at the blend ends, so no finite differences)
    def integral(f):
        return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])
    np.testing.assert_allclose(k[0] + integral(kd), k, atol=1e-6)  # O(dt²)
    np.testing.assert_allclose(kd[0] + integral(kdd), kd, atol=1e-5)
    assert np.max(np.abs(kdd)) > 1.0  # not trivially zero
    # ψ̇ = v κ, (ẋ, ẏ) = v (cos ψ, sin ψ): position and heading integrate the curvature
    np.testing.assert_allclose(np.gradient(r.psi, t), r.psid, atol=1e-5)
    np.testing.assert_allclose(np.gradient(r.x, t)[1:-1], r.xd[1:-1], atol=1e-6)
    np.testing.assert_allclose(np.gradient(r.y, t)[1:-1], r.yd[1:-1], atol=1e-6)
    # |κ| never exceeds 1/ρ, and the blend changes κ only within ±0.5 m of the joins
    assert np.max(np.abs(k)) <= 1 / 6.0 + 1e-15
    dp = dubins_path((0, 0, 0), (30, 30, 0), 6.0)
    joins = 2.0 + np.array([0.0, dp.segment_lengths[0],
                            dp.segment_lengths[0] + dp.segment_lengths[1]]) / 2.0
    changing = t[np.abs(kd) > 0]
    assert np.all(np.min(np.abs(changing[:, None] - joins[None, :]), axis=1) <= 0.25 + 1e-9)


def test_blend_keeps_every_heading_change_and_nearly_reaches_the_goal():
    t = np.linspace(0.0, 30.0, 3001)
    r = _ref(t, blend=1.0)
    dp = dubins_path((0, 0, 0), (30, 30, 0), 6.0)
    assert r.arrival == pytest.approx(2.0 + dp.length / 2.0)
    # after the last join the heading is exactly the Dubins one (odd blend about the join)
    P2, P3, P4 = dp.segment_end_poses()
    i = np.searchsorted(t, 2.0 + (dp.segment_lengths[0] + 0.5 * dp.segment_lengths[1]) / 2)
    assert r.psi[i] == pytest.approx(P2[2], abs=1e-12)
    assert 0.0 < r.goal_miss < 0.01  # millimetres: the path is offset only near the joins
    # after the goal it goes on along the last (right) arc instead of stopping
    assert np.all(r.v == 2.0) and r.kappa[-1] == pytest.approx(-1 / 6.0)


@pytest.mark.parametrize("over, field", [({"blend": 30.0}, "blend"), ({"blend": -1.0}, "blend"),
                                         ({"point": "axle"}, "point"),
                                         ({"point": "contact_midpoint"}, "point")])
def test_bad_blend_and_point_name_the_field(over, field):
    with pytest.raises(SpecError) as err:
        _ref(np.linspace(0, 1, 11), **over)
    assert err.value.path == f"controller.reference.{field}"


def test_blend_longer_than_a_short_segment_overlaps_and_keeps_every_heading_change():
    """A random Dubins problem (the Monte-Carlo study's first) with a last arc of 0.72 m,
    blended over 2 m: the transitions overlap, κ stays continuous and within its jumps'
    range, and past the last transition the heading is the Dubins one continued along
    the last arc (the sum of every segment's heading change is kept)."""
    spec = {"type": "dubins", "start": [0.0, 0.0, 0.0], "goal": [-3.344, -18.478, 1.765],
            "radius": 19.58, "speed": 1.3, "hold": 2.0, "blend": 2.0}
    dp = dubins_path((0, 0, 0), spec["goal"], spec["radius"])
    assert min(dp.segment_lengths) < 1.0  # shorter than b/2: refused before
    t = np.linspace(0.0, 2.0 + dp.length / 1.3 + 10.0, 20001)
    r = reference_from_spec(spec, t, "controller.reference")
    assert np.max(np.abs(np.diff(r.kappa))) < 1e-3 and np.max(np.abs(r.kappa)) <= 1 / 19.58
    s_end = 1.3 * (t[-1] - 2.0)  # arc length past the goal, after every transition
    k_last = dp.segment_curvatures[-1] if dp.segment_lengths[-1] > 0 else \
        dp.segment_curvatures[1]
    expected = dp.goal[2] + k_last * (s_end - dp.length)
    assert np.angle(np.exp(1j * (r.psi[-1] - expected))) == pytest.approx(0.0, abs=1e-9)
    assert 0.0 < r.goal_miss < 0.05


def test_blend_still_needs_the_first_segment():
    with pytest.raises(SpecError) as err:  # b/2 = 3 m > the 2 m hold straight (1 s at 2 m/s)
        _ref(np.linspace(0, 1, 11), hold=1.0, blend=6.0)
    assert err.value.path == "controller.reference.blend" and "first segment" in str(err.value)

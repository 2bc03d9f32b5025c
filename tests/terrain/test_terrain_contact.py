"""Contact angles (thesis 4.1, 4.20, 5.2.1) against independent geometric computations."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

from dde.terrain import (
    contact_angle,
    contact_angle_2d,
    contact_frame,
    gradient,
    symbolic_parameters,
    terrain_from_spec,
    wheel_plane_angles,
)

from .cases import GAUSS, SAMPLE_SPECS, random_points


def Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def Ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


class _Plane:
    """z = a x + b y as an independent oracle (not a Terrain)."""

    def __init__(self, a, b):
        self.a, self.b = a, b

    def height(self, x, y):
        return self.a * x + self.b * y


def _inclined(a, b):
    """z = a x + b y as a Terrain (a test-only type: the catalogue has no linear terrain)."""
    from dde.terrain.base import Field, Terrain

    class Inclined(Terrain):
        type_name = "inclined_test_only"
        FIELDS = (Field("a", 0.0, "-", ""), Field("b", 0.0, "-", ""))

        def parameters(self):
            return {"a": a, "b": b}

        def _height(self, x, y, p, m):
            return p["a"] * x + p["b"] * y

        def _grad_np(self, x, y, p):
            z = np.zeros(np.broadcast(x, y).shape)
            return z + p["a"], z + p["b"]

        def _hess_np(self, x, y, p):
            z = np.zeros(np.broadcast(x, y).shape)
            return z, z, z

        def to_spec(self):
            return {"type": self.type_name, "a": a, "b": b}

    return Inclined()


def _curve_slope(f, p0, d1, d2, s=1e-4):
    """Slope dt/ds at 0 of the curve p0 + s d1 + t d2 lying on z = f(x, y) (central)."""

    def t_of(si):
        def F(t):
            q = p0 + si * d1 + t * d2
            return q[2] - f(q[0], q[1])

        return brentq(F, -100 * abs(si), 100 * abs(si), xtol=1e-16, rtol=1e-15)

    return (t_of(s) - t_of(-s)) / (2 * s)


def _geometric_angles(f, x, y, theta, beta, s=1e-4):
    """δ and η by intersecting the terrain with the wheel plane and with the plane P2."""
    R = Rz(theta) @ Rx(-beta)
    e_f, axle, w = R[:, 0], R[:, 1], R[:, 2]
    p0 = np.array([x, y, f(x, y)])
    delta = np.arctan(_curve_slope(f, p0, e_f, w, s))  # in the wheel plane span(e_f, w)
    v = -np.sin(delta) * e_f + np.cos(delta) * w  # P2 = span(axle, v) is normal to u
    eta = np.arctan(_curve_slope(f, p0, axle, v, s))
    return delta, eta


# ------------------------------------------------------------------ 4.1 and 4.20
def test_contact_angle_is_thesis_4_20(sample):
    name, t = sample
    x, y = random_points(n=20, seed=11)
    theta = np.random.default_rng(12).uniform(-np.pi, np.pi, x.size)
    g = gradient(t, x, y)
    expected = np.arctan(g[0] * np.cos(theta) + g[1] * np.sin(theta))
    np.testing.assert_allclose(contact_angle(t, x, y, theta), expected, atol=1e-14)
    # and against finite differences of the height along the heading
    h = 1e-6
    fd = (
        t.height(x + h * np.cos(theta), y + h * np.sin(theta))
        - t.height(x - h * np.cos(theta), y - h * np.sin(theta))
    ) / (2 * h)
    np.testing.assert_allclose(contact_angle(t, x, y, theta), np.arctan(fd), atol=1e-7)


def test_contact_angle_2d_is_thesis_4_1_on_bump_4_18():
    t = terrain_from_spec({"type": "gaussian", "center": [10, 0], "sigma": 1, "amplitude": 1})
    x = np.linspace(6, 14, 33)
    fprime = -(x - 10) * np.exp(-((x - 10) ** 2) / 2)
    np.testing.assert_allclose(contact_angle_2d(t, x), np.arctan(fprime), atol=1e-15)
    assert contact_angle_2d(t, 9.0) > 0 > contact_angle_2d(t, 11.0)


def test_contact_angle_symbolic_matches_numeric():
    t = terrain_from_spec(SAMPLE_SPECS["sum"])
    x, y, th = ca.SX.sym("x"), ca.SX.sym("y"), ca.SX.sym("th")
    p, pv, _ = symbolic_parameters(t)
    F = ca.Function("eps", [x, y, th, pv], [contact_angle(t, x, y, th, p)])
    for xi, yi in zip(*random_points(n=5, seed=13), strict=True):
        assert float(F(xi, yi, 0.7, t.parameters().values())) == pytest.approx(
            contact_angle(t, xi, yi, 0.7), abs=1e-12
        )


# ------------------------------------------------------------------ δ, η of section 5.2
def test_wheel_plane_angles_reduce_to_contact_angle_at_beta_zero(sample):
    _, t = sample
    x, y = random_points(n=20, seed=14)
    theta = np.random.default_rng(15).uniform(-np.pi, np.pi, x.size)
    delta, _ = wheel_plane_angles(t, x, y, theta, 0.0)
    np.testing.assert_allclose(delta, contact_angle(t, x, y, theta), atol=1e-14)


@pytest.mark.parametrize(
    "a,b,theta,beta",
    [
        (0.3, 0.0, 0.0, 0.0),
        (0.3, -0.2, 0.4, 0.25),
        (-0.5, 0.4, 2.0, -0.3),
        (0.1, 0.6, -1.2, 0.5),
        (0.0, 0.7, 0.0, 0.35),  # lateral slope only: δ comes from the tilt alone
        (0.8, 0.8, 3.0, -0.6),
    ],
)
def test_wheel_plane_angles_on_inclined_plane(a, b, theta, beta):
    t = _inclined(a, b)
    oracle = _Plane(a, b)
    x0, y0 = 1.3, -0.7
    d_geo, e_geo = _geometric_angles(oracle.height, x0, y0, theta, beta, s=1.0)
    delta, eta = wheel_plane_angles(t, x0, y0, theta, beta)
    assert delta == pytest.approx(d_geo, abs=1e-12)
    assert eta == pytest.approx(e_geo, abs=1e-12)
    # the plane's own closed form of the wheel-plane slope
    ef = np.array([np.cos(theta), np.sin(theta)])
    en = np.array([-np.sin(theta), np.cos(theta)])
    gf, gn = np.dot([a, b], ef), np.dot([a, b], en)
    assert np.tan(delta) == pytest.approx(gf / (np.cos(beta) - np.sin(beta) * gn))


def test_wheel_plane_angles_on_curved_terrain_match_geometry():
    t = terrain_from_spec(SAMPLE_SPECS["sum"])
    rng = np.random.default_rng(16)
    for x0, y0 in zip(*random_points(n=8, seed=17), strict=True):
        theta, beta = rng.uniform(-np.pi, np.pi), rng.uniform(-0.5, 0.5)
        d_geo, e_geo = _geometric_angles(t.height, x0, y0, theta, beta)
        delta, eta = wheel_plane_angles(t, x0, y0, theta, beta)
        assert delta == pytest.approx(d_geo, abs=1e-7)
        assert eta == pytest.approx(e_geo, abs=1e-7)


def test_eta_at_beta_zero_is_the_lateral_tilt_of_the_tangent_plane():
    t = terrain_from_spec(SAMPLE_SPECS["sum"])
    x, y = random_points(n=20, seed=18)
    theta = np.random.default_rng(19).uniform(-np.pi, np.pi, x.size)
    _, eta = wheel_plane_angles(t, x, y, theta, 0.0)
    g = gradient(t, x, y)
    n = np.column_stack([-g.T, np.ones_like(x)]) / np.sqrt(1 + (g**2).sum(0))[:, None]
    axle = np.column_stack([-np.sin(theta), np.cos(theta), np.zeros_like(x)])  # horizontal
    # signed angle between the horizontal axle and the terrain tangent plane
    np.testing.assert_allclose(eta, np.arcsin(-(axle * n).sum(1)), atol=1e-13)
    # heading along a contour line (zero forward slope): η = arctan(∇f·e_n)
    th_c = np.arctan2(g[1], g[0]) + np.pi / 2
    delta_c, eta_c = wheel_plane_angles(t, x, y, th_c, 0.0)
    np.testing.assert_allclose(delta_c, 0.0, atol=1e-13)
    gn = -g[0] * np.sin(th_c) + g[1] * np.cos(th_c)
    np.testing.assert_allclose(eta_c, np.arctan(gn), atol=1e-13)


def test_angles_on_flat_ground():
    t = terrain_from_spec(None)
    delta, eta = wheel_plane_angles(t, 1.0, 2.0, 0.3, 0.2)
    assert delta == 0.0
    assert eta == pytest.approx(0.2)  # the tilted axle makes angle β with the ground


def test_contact_frame_is_the_terrain_frame():
    t = terrain_from_spec(SAMPLE_SPECS["sum"])
    rng = np.random.default_rng(20)
    x, y = random_points(n=10, seed=21)
    theta, beta = rng.uniform(-np.pi, np.pi, x.size), rng.uniform(-0.6, 0.6, x.size)
    u, lat, n = contact_frame(t, x, y, theta, beta)
    delta, eta = wheel_plane_angles(t, x, y, theta, beta)
    g = gradient(t, x, y)
    assert u.shape == lat.shape == n.shape == (3, x.size)
    n_true = np.vstack([-g, np.ones_like(x)]) / np.sqrt(1 + (g**2).sum(0))
    np.testing.assert_allclose(n, n_true, atol=1e-13)
    for i in range(x.size):
        R = np.column_stack([u[:, i], lat[:, i], n[:, i]])
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-13)
        assert np.linalg.det(R) == pytest.approx(1.0)
        chain = Rz(theta[i]) @ Rx(-beta[i]) @ Ry(-delta[i]) @ Rx(eta[i])
        np.testing.assert_allclose(R, chain, atol=1e-13)
        axle = (Rz(theta[i]) @ Rx(-beta[i]))[:, 1]
        assert np.dot(u[:, i], axle) == pytest.approx(0.0, abs=1e-13)  # rolls in the wheel plane
        # the wheel-centre direction of thesis 5.22 is perpendicular to the rolling direction
        centre_dir = Rz(theta[i]) @ Rx(-beta[i]) @ Ry(-delta[i]) @ np.array([0, 0, 1.0])
        assert np.dot(centre_dir, u[:, i]) == pytest.approx(0.0, abs=1e-13)


def test_contact_frame_and_angles_symbolic():
    t = terrain_from_spec(GAUSS)
    x, y, th, be = (ca.SX.sym(s) for s in ("x", "y", "th", "be"))
    delta, eta = wheel_plane_angles(t, x, y, th, be)
    u, lat, n = contact_frame(t, x, y, th, be)
    F = ca.Function("ang", [x, y, th, be], [delta, eta, u, lat, n])
    # δ is differentiable (the engine differentiates the holonomic constraint 5.33 twice)
    J = ca.Function("J", [x, y, th, be], [ca.jacobian(delta, ca.vertcat(x, y, th, be))])
    args = (9.4, 0.9, 0.6, 0.2)
    out = [np.asarray(v).ravel() for v in F(*args)]
    d_np, e_np = wheel_plane_angles(t, *args)
    u_np, l_np, n_np = contact_frame(t, *args)
    np.testing.assert_allclose(out[0], d_np, atol=1e-13)
    np.testing.assert_allclose(out[1], e_np, atol=1e-13)
    np.testing.assert_allclose(out[2], u_np, atol=1e-13)
    np.testing.assert_allclose(out[3], l_np, atol=1e-13)
    np.testing.assert_allclose(out[4], n_np, atol=1e-13)
    h = 1e-6
    fd = [
        (
            wheel_plane_angles(t, *(np.add(args, h * e)))[0]
            - wheel_plane_angles(t, *(np.subtract(args, h * e)))[0]
        )
        / (2 * h)
        for e in np.eye(4)
    ]
    np.testing.assert_allclose(np.asarray(J(*args)).ravel(), fd, atol=1e-8)


def test_heightmap_angles_on_mx():
    t = terrain_from_spec(SAMPLE_SPECS["heightmap"])
    x, y, th, be = (ca.MX.sym(s) for s in ("x", "y", "th", "be"))
    F = ca.Function("ang", [x, y, th, be], list(wheel_plane_angles(t, x, y, th, be)))
    d, e = F(9.4, 0.9, 0.6, 0.2)
    d_np, e_np = wheel_plane_angles(t, 9.4, 0.9, 0.6, 0.2)
    assert float(d) == pytest.approx(d_np, abs=1e-10)
    assert float(e) == pytest.approx(e_np, abs=1e-10)

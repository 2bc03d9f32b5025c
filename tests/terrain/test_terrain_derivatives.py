"""Height, gradient and Hessian of every terrain type against central finite differences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from dde.terrain import gradient, hessian, parameter_values

from .cases import compiled, random_points

H1 = 1e-5  # step for first differences
H2 = 1e-4  # step for second differences of the height


def _fd_grad(f, x, y, h=H1):
    return np.stack(
        [(f(x + h, y) - f(x - h, y)) / (2 * h), (f(x, y + h) - f(x, y - h)) / (2 * h)], axis=0
    )


def _fd_hess_from_height(f, x, y, h=H2):
    fxx = (f(x + h, y) - 2 * f(x, y) + f(x - h, y)) / h**2
    fyy = (f(x, y + h) - 2 * f(x, y) + f(x, y - h)) / h**2
    fxy = (f(x + h, y + h) - f(x + h, y - h) - f(x - h, y + h) + f(x - h, y - h)) / (4 * h * h)
    return np.array([[fxx, fxy], [fxy, fyy]])


def _fd_hess_from_grad(g, x, y, h=H1):
    gx = (g(x + h, y) - g(x - h, y)) / (2 * h)  # d/dx of (fx, fy): row 0
    gy = (g(x, y + h) - g(x, y - h)) / (2 * h)
    return np.stack([gx, gy], axis=0)


def test_numpy_path_matches_finite_differences(sample):
    name, t = sample
    x, y = random_points(seed=1)

    def f(a, b):
        return t.height(a, b)

    g = gradient(t, x, y)
    H = hessian(t, x, y)
    assert g.shape == (2, x.size)
    assert H.shape == (2, 2, x.size)
    np.testing.assert_allclose(g, _fd_grad(f, x, y), atol=1e-8, rtol=1e-6, err_msg=name)
    np.testing.assert_allclose(
        H,
        _fd_hess_from_grad(lambda a, b: gradient(t, a, b), x, y),
        atol=1e-7,
        rtol=1e-6,
        err_msg=name,
    )
    np.testing.assert_allclose(H, _fd_hess_from_height(f, x, y), atol=1e-5, err_msg=name)
    np.testing.assert_allclose(H, np.swapaxes(H, 0, 1), err_msg=name)


@pytest.mark.parametrize("sym", ["SX", "MX"])
def test_symbolic_path_matches_finite_differences(sample, sym):
    name, t = sample
    if t.requires_mx and sym == "SX":
        pytest.skip("heightmap is built on MX (requires_mx)")
    F = compiled(t, getattr(ca, sym))
    pv = parameter_values(t)

    def f(a, b):
        return float(F(a, b, pv)[0])

    def g(a, b):
        return np.asarray(F(a, b, pv)[1]).ravel()

    for x, y in zip(*random_points(n=12, seed=2), strict=True):
        h, gs, Hs = (np.asarray(v, dtype=float) for v in F(x, y, pv))
        gs, Hs = gs.ravel(), Hs.reshape(2, 2)
        fd_g = np.array(
            [(f(x + H1, y) - f(x - H1, y)) / (2 * H1), (f(x, y + H1) - f(x, y - H1)) / (2 * H1)]
        )
        np.testing.assert_allclose(gs, fd_g, atol=1e-8, rtol=1e-6, err_msg=name)
        fd_H = np.stack(
            [(g(x + H1, y) - g(x - H1, y)) / (2 * H1), (g(x, y + H1) - g(x, y - H1)) / (2 * H1)]
        )
        np.testing.assert_allclose(Hs, fd_H, atol=1e-7, rtol=1e-6, err_msg=name)
        # and the symbolic path agrees with the numpy path
        np.testing.assert_allclose(h.item(), t.height(x, y), atol=1e-12, err_msg=name)
        np.testing.assert_allclose(gs, gradient(t, x, y), atol=1e-9, err_msg=name)
        np.testing.assert_allclose(Hs, hessian(t, x, y), atol=1e-7, err_msg=name)


def test_symbolic_derivatives_at_expressions(sample):
    """gradient/hessian accept expressions of other symbols, not only pure symbols."""
    name, t = sample
    Sym = ca.MX if t.requires_mx else ca.SX
    q = Sym.sym("q", 2)
    xe, ye = q[0] + 2 * q[1], q[1] ** 2 - 1  # (x, y) as functions of q
    G = ca.Function("G", [q], [gradient(t, xe, ye), t.height(xe, ye)])
    q0 = np.array([8.0, 1.3])
    g, _ = G(q0)
    x0, y0 = q0[0] + 2 * q0[1], q0[1] ** 2 - 1
    np.testing.assert_allclose(np.asarray(g).ravel(), gradient(t, x0, y0), atol=1e-9)


def test_numeric_gradient_broadcasts(sample):
    _, t = sample
    x = np.linspace(8, 12, 5)[:, None]
    y = np.linspace(-1, 2, 3)[None, :]
    assert np.shape(t.height(x, y)) == (5, 3)
    assert gradient(t, x, y).shape == (2, 5, 3)
    assert hessian(t, x, y).shape == (2, 2, 5, 3)
    np.testing.assert_array_equal(gradient(t, x, y)[0][2, 1], gradient(t, x[2, 0], y[0, 1])[0])
    np.testing.assert_array_equal(hessian(t, x, y)[0, 1][4, 2], hessian(t, x[4, 0], y[0, 2])[0, 1])
    assert gradient(t, 9.0, 0.5).shape == (2,)
    assert hessian(t, 9.0, 0.5).shape == (2, 2)

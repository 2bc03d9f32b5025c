"""Matrix form (2.29–2.30) against the Euler–Lagrange equations (2.21)."""

import casadi as ca
import numpy as np
import pytest

from dde.mechanics import derive
from dde.models import get_model
from dde.terrain import terrain_from_spec

BUMP = {"type": "gaussian", "center": [10.0, 0.0], "amplitude": 1.0, "sigma": [1.0, 1.0]}


def systems():
    yield get_model("pendulum").build(None)
    yield get_model("rolling_disk").build(None)
    yield get_model("flexible_wheel_2d").build(terrain_from_spec(BUMP))


@pytest.mark.parametrize("system", list(systems()), ids=lambda s: s.name)
def test_matrix_form_reproduces_euler_lagrange(system):
    e = derive(system)
    n, m = system.n, e.n_multipliers
    qdd, tau, lam = ca.SX.sym("qdd", n), ca.SX.sym("tau", e.Bu.shape[1]), ca.SX.sym("lam", m)
    C, g, b = e.christoffel_C(), e.gravity(), e.damping_matrix()
    lhs = e.M @ qdd + C @ system.qd + g + b @ system.qd - e.Bu @ tau
    if m:
        lhs = lhs - e.A.T @ lam
    el = e.el_residual(qdd, tau, lam)
    f = ca.Function("f", [system.q, system.qd, qdd, tau, lam, system.p], [lhs, el, e.M])
    rng = np.random.default_rng(0)
    p = system.parameter_vector()
    for _ in range(20):
        args = [rng.normal(size=k) for k in (n, n, n, e.Bu.shape[1], m)]
        if system.name == "flexible_wheel_2d":
            args[0][2] = 0.5 + abs(args[0][2])  # positive radius
        a, b_, M = (np.array(v) for v in f(*args, p))
        np.testing.assert_allclose(a, b_, atol=1e-10, rtol=1e-10)
        np.testing.assert_allclose(M, M.T, atol=1e-12)
        assert np.min(np.linalg.eigvalsh(M)) > 0


def test_flexible_wheel_flat_equations_match_thesis_4_10_to_4_12():
    """On flat ground the engine's equations are 4.10–4.12 (with positive damping)."""
    s = get_model("flexible_wheel_2d").build(terrain_from_spec({"type": "flat"}))
    e = derive(s)
    m, r0, k, g, mu = 1.3, 1.1, 120.0, 9.81, 7.0
    pvals = dict(s.parameter_defaults(), m=m, r0=r0, k=k, g=g, mu=mu)
    p = [pvals[n] for n in s.parameter_names]
    f = ca.Function("f", [s.q, s.qd, s.p], [e.M, e.bias, e.A])
    x, th, r, xd, thd, rd = 0.3, 0.7, 0.9, 0.2, -1.1, 0.4
    M, bias, A = (np.array(v) for v in f([x, th, r], [xd, thd, rd], p))
    np.testing.assert_allclose(np.diag(M), [m, m * r**2, 2 * m], rtol=1e-12)
    np.testing.assert_allclose(M - np.diag(np.diag(M)), 0, atol=1e-12)
    expected = [0.0, 2 * m * r * rd * thd, m * g + k * (r - r0) + mu * rd - m * r * thd**2]
    np.testing.assert_allclose(bias.ravel(), expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(A.ravel(), [1.0, -r, 0.0], atol=1e-12)  # 4.7

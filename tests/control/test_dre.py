"""The Riccati differential equation on sampled A(t), B(t) with a CasADi right-hand side
(dde.control.dre): analytic scalar solution, the numpy implementation, the Jacobian."""

from __future__ import annotations

import numpy as np

from dde.control.dre import riccati_functions, riccati_ode_sampled
from dde.control.lqr import _riccati_residual, lqr, riccati_ode
from dde.control.tvlqr import _interp


def test_scalar_riccati_matches_the_closed_form():
    """-s' = q + 2 a s - b^2 s^2 / r, s(T) = 0: s(t) = s1 s2 (1 - e) / (s2 - s1 e) with
    the roots s1 > 0 > s2 of q + 2 a s - b^2 s^2 / r and e = exp(-b^2 (s1 - s2) (T - t) / r)."""
    a, b, q, r, T = 0.7, 1.3, 2.0, 0.5, 3.0
    t = np.linspace(0.0, T, 61)
    A = np.full((t.size, 1, 1), a)
    B = np.full((t.size, 1, 1), b)
    sol = riccati_ode_sampled(t, A, B, np.array([[q]]), np.array([[r]]), np.zeros((1, 1)),
                              rtol=1e-11, atol=1e-13)
    c = b * b / r
    s1, s2 = (a + np.sqrt(a * a + c * q)) / c, (a - np.sqrt(a * a + c * q)) / c
    e = np.exp(-c * (s1 - s2) * (T - t))
    exact = s1 * s2 * (1 - e) / (s2 - s1 * e)
    np.testing.assert_allclose(sol.S[:, 0, 0], exact, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(sol.K[:, 0, 0], b * exact / r, rtol=1e-8, atol=1e-12)
    assert sol.nfev > 0


def test_time_varying_system_agrees_with_the_numpy_right_hand_side():
    rng = np.random.default_rng(3)
    n, m, n_t = 4, 2, 41
    t = np.linspace(0.0, 4.0, n_t)
    A0, A1 = rng.normal(size=(n, n)), rng.normal(size=(n, n))
    A = np.stack([A0 + np.sin(tk) * A1 for tk in t])
    B = np.stack([np.eye(n, m) * (1 + 0.3 * np.cos(tk))
                  for tk in t])
    Q, R = np.diag([3.0, 1.0, 2.0, 0.5]), np.diag([1.0, 2.0])
    Sf = np.eye(n)
    new = riccati_ode_sampled(t, A, B, Q, R, Sf, rtol=1e-11, atol=1e-13)
    ref = riccati_ode(lambda tt: _interp(t, A, tt), lambda tt: _interp(t, B, tt), Q, R, t, Sf,
                      rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(new.S, ref.S, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(new.K, ref.K, rtol=1e-8, atol=1e-10)
    assert np.array_equal(new.S, new.S.transpose(0, 2, 1))  # symmetric by construction
    assert np.array_equal(new.S[-1], Sf)


def test_a_time_invariant_system_reaches_the_algebraic_gain():
    A = np.array([[0.0, 1.0], [2.0, -0.1]])  # unstable
    B = np.array([[0.0], [1.0]])
    Q, R = np.diag([10.0, 1.0]), np.array([[0.5]])
    t = np.linspace(0.0, 20.0, 201)
    sol = riccati_ode_sampled(t, np.repeat(A[None], t.size, 0), np.repeat(B[None], t.size, 0),
                              Q, R, np.zeros((2, 2)), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(sol.K[0], lqr(A, B, Q, R).K, rtol=1e-7)


def test_the_casadi_jacobian_is_the_derivative_of_the_right_hand_side():
    rng = np.random.default_rng(7)
    n, m = 3, 2
    A, B = rng.normal(size=(n, n)), rng.normal(size=(n, m))
    Q, R = np.eye(n), np.diag([1.0, 3.0])
    rhs, jac = riccati_functions(n, m, Q, R)
    iu = np.triu_indices(n)
    M = rng.normal(size=(n, n))
    S = M @ M.T
    a, b = A.flatten(order="F"), B.flatten(order="F")
    v = S[iu]
    K = np.linalg.solve(R, B.T @ S)
    np.testing.assert_allclose(rhs(v, a, b), -_riccati_residual(S, A, B, Q, K, None)[iu],
                               rtol=1e-13, atol=1e-12)
    J = jac(v, a, b).reshape(v.size, v.size, order="F")
    h = 1e-6
    fd = np.column_stack([(rhs(v + h * e, a, b) - rhs(v - h * e, a, b)) / (2 * h)
                          for e in np.eye(v.size)])
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-7)

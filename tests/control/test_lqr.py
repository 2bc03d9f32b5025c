"""Tests of dde.control.lqr: algebraic and differential Riccati equations (3.45-3.49)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import quad_vec

from dde.control.lqr import _riccati_jacobian, _riccati_residual, lqr, riccati_ode


def _random_system(rng: np.random.Generator, n: int, m: int):
    A = rng.normal(size=(n, n))
    B = rng.normal(size=(n, m))
    L = rng.normal(size=(n, n))
    Q = L @ L.T + 0.1 * np.eye(n)
    Lr = rng.normal(size=(m, m))
    R = Lr @ Lr.T + 0.5 * np.eye(m)
    return A, B, Q, R


# ----------------------------------------------------------------------------------------
# algebraic Riccati equation
# ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(6))
def test_lqr_matches_scipy_are_on_random_systems(seed):
    rng = np.random.default_rng(seed)
    n, m = 2 + seed % 5, 1 + seed % 3
    A, B, Q, R = _random_system(rng, n, m)  # generic random pairs are controllable
    K, S, E = lqr(A, B, Q, R)
    S_ref = sla.solve_continuous_are(A, B, Q, R)
    np.testing.assert_allclose(S, S_ref, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(K, np.linalg.solve(R, B.T @ S_ref), rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(np.sort_complex(E), np.sort_complex(np.linalg.eigvals(A - B @ K)))
    assert np.all(E.real < 0)
    # residual of the algebraic equation (3.47 with S' = 0)
    res = Q - S @ B @ np.linalg.solve(R, B.T @ S) + S @ A + A.T @ S
    assert np.max(np.abs(res)) < 1e-8 * max(1.0, np.max(np.abs(S)))
    np.testing.assert_array_equal(S, S.T)


def test_lqr_cross_weight_matches_scipy():
    rng = np.random.default_rng(11)
    A, B, Q, R = _random_system(rng, 4, 2)
    N = 0.1 * rng.normal(size=(4, 2))
    K, S, _ = lqr(A, B, Q, R, N)
    S_ref = sla.solve_continuous_are(A, B, Q, R, s=N)
    np.testing.assert_allclose(S, S_ref, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(K, np.linalg.solve(R, B.T @ S_ref + N.T), rtol=1e-9)


@pytest.mark.parametrize(("q", "r"), [(1.0, 1.0), (4.0, 1.0), (2.0, 0.5), (1e-3, 7.0)])
def test_scalar_integrator_closed_form(q, r):
    # x' = u: 0 = q - s^2 / r  =>  s = sqrt(q r), K = sqrt(q / r), pole -sqrt(q / r)
    K, S, E = lqr(0.0, 1.0, q, r)
    np.testing.assert_allclose(K, [[np.sqrt(q / r)]], rtol=1e-12)
    np.testing.assert_allclose(S, [[np.sqrt(q * r)]], rtol=1e-12)
    np.testing.assert_allclose(E, [-np.sqrt(q / r)], rtol=1e-12)


@pytest.mark.parametrize(("q1", "q2", "r"), [(1.0, 1.0, 1.0), (9.0, 0.0, 1.0), (3.0, 2.0, 0.2)])
def test_double_integrator_closed_form(q1, q2, r):
    # x1' = x2, x2' = u, Q = diag(q1, q2), R = r. The algebraic equation entrywise:
    #   (1,1)  q1 - s12^2 / r = 0                => s12 = sqrt(q1 r)
    #   (2,2)  q2 + 2 s12 - s22^2 / r = 0         => s22 = sqrt(r (q2 + 2 s12))
    #   (1,2)  s11 - s12 s22 / r = 0              => s11 = s12 s22 / r
    # so K = [s12, s22] / r = [sqrt(q1/r), sqrt(q2/r + 2 sqrt(q1/r))].
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    K, S, E = lqr(A, B, np.diag([q1, q2]), r)
    s12 = np.sqrt(q1 * r)
    s22 = np.sqrt(r * (q2 + 2 * s12))
    S_exact = np.array([[s12 * s22 / r, s12], [s12, s22]])
    K_exact = np.array([[np.sqrt(q1 / r), np.sqrt(q2 / r + 2 * np.sqrt(q1 / r))]])
    np.testing.assert_allclose(S, S_exact, rtol=1e-11)
    np.testing.assert_allclose(K, K_exact, rtol=1e-11)
    # closed loop s^2 + K2 s + K1
    np.testing.assert_allclose(
        np.sort_complex(E),
        np.sort_complex(np.roots([1.0, K_exact[0, 1], K_exact[0, 0]])),
        rtol=1e-9,
    )


def test_lqr_accepts_one_dimensional_b():
    K, _, _ = lqr([[0.0, 1.0], [0.0, 0.0]], [0.0, 1.0], np.eye(2), 1.0)
    np.testing.assert_allclose(K, [[1.0, np.sqrt(3.0)]], rtol=1e-12)


@pytest.mark.parametrize(
    ("A", "B", "Q", "R", "match"),
    [
        (np.ones((2, 3)), np.ones((2, 1)), np.eye(2), np.eye(1), "square"),
        (np.eye(2), np.ones((3, 1)), np.eye(2), np.eye(1), "rows"),
        (np.eye(2), np.ones((2, 1)), np.eye(3), np.eye(1), "Q must be 2x2"),
        (np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(2), "R must be 1x1"),
        (np.eye(2), np.ones((2, 1)), [[1.0, 0.5], [0.0, 1.0]], np.eye(1), "symmetric"),
        (np.eye(2), np.ones((2, 1)), np.diag([1.0, -1.0]), np.eye(1), "semidefinite"),
        (np.eye(2), np.ones((2, 1)), np.eye(2), [[0.0]], "positive definite"),
        (np.eye(2), np.ones((2, 1)), np.eye(2), [[-1.0]], "positive definite"),
        ([[np.nan, 0], [0, 1]], np.ones((2, 1)), np.eye(2), np.eye(1), "non-finite"),
        (np.eye(2), np.ones((2, 1)), np.eye(2), np.ones((1, 1, 1)), "2-D"),
    ],
)
def test_lqr_validation_errors(A, B, Q, R, match):
    with pytest.raises(ValueError, match=match):
        lqr(A, B, Q, R)


@pytest.mark.parametrize("a22", [0.0, 1.0])
def test_lqr_rejects_unstabilizable(a22):
    # second state is an uncontrollable integrator (a22 = 0) or unstable mode (a22 = 1)
    A = np.array([[0.0, 0.0], [0.0, a22]])
    B = np.array([[1.0], [0.0]])
    with pytest.raises(ValueError, match="stabiliz"):
        lqr(A, B, np.eye(2), np.eye(1))


def test_lqr_uncontrollable_but_stable_is_fine():
    A = np.array([[0.0, 1.0], [0.0, -1.0]])  # x2' = -x2 uncontrollable, stable
    B = np.array([[1.0], [0.0]])
    K, S, E = lqr(A, B, np.eye(2), np.eye(1))
    assert np.all(E.real < 0)
    assert np.any(np.isclose(E, -1.0))  # the uncontrollable pole stays


# ----------------------------------------------------------------------------------------
# Riccati differential equation
# ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("s_f", [0.0, 0.5, 3.0])
def test_riccati_ode_scalar_integrator_closed_form(s_f):
    # x' = u, -s' = q - s^2 / r, s(T) = s_f:
    #   s(t) = sqrt(q r) tanh(sqrt(q/r) (T - t) + atanh(s_f / sqrt(q r)))  (s_f < sqrt(q r))
    #   s(t) = sqrt(q r) coth(sqrt(q/r) (T - t) + acoth(s_f / sqrt(q r)))  (s_f > sqrt(q r))
    q, r, T = 2.0, 0.5, 4.0
    t = np.linspace(0.0, T, 41)
    sol = riccati_ode(0.0, 1.0, q, r, t, s_f, rtol=1e-10, atol=1e-12)
    rho, w = np.sqrt(q * r), np.sqrt(q / r)
    x = s_f / rho
    if x < 1:
        exact = rho * np.tanh(w * (T - t) + np.arctanh(x))
    else:
        exact = rho / np.tanh(w * (T - t) + np.arctanh(1 / x))
    np.testing.assert_allclose(sol.S[:, 0, 0], exact, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(sol.K[:, 0, 0], exact / r, rtol=1e-7, atol=1e-10)
    assert sol.S[-1, 0, 0] == s_f
    assert sol.S.shape == (41, 1, 1) and sol.K.shape == (41, 1, 1)


@pytest.mark.parametrize("method", ["LSODA", "RK45", "Radau", "BDF"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_riccati_ode_long_horizon_converges_to_are(seed, method):
    rng = np.random.default_rng(100 + seed)
    n, m = 4, 2
    A, B, Q, R = _random_system(rng, n, m)
    K_are, S_are, E = lqr(A, B, Q, R)
    T = 40.0 / np.min(-E.real)  # many closed-loop time constants
    t = np.linspace(0.0, T, 201)
    sol = riccati_ode(A, B, Q, R, t, np.zeros((n, n)), rtol=1e-10, atol=1e-12, method=method)
    np.testing.assert_allclose(sol.S[0], S_are, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(sol.K[0], K_are, rtol=1e-6, atol=1e-8)
    np.testing.assert_array_equal(sol.S, np.swapaxes(sol.S, 1, 2))  # symmetric by design
    np.testing.assert_array_equal(sol.S[-1], 0.0)


def test_riccati_ode_are_is_a_fixed_point():
    rng = np.random.default_rng(7)
    A, B, Q, R = _random_system(rng, 3, 1)
    K_are, S_are, _ = lqr(A, B, Q, R)
    sol = riccati_ode(A, B, Q, R, np.linspace(0, 5, 11), S_are, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(sol.S, np.broadcast_to(S_are, sol.S.shape), rtol=1e-7, atol=1e-9)


def test_riccati_ode_time_varying_closed_form():
    # With Q = 0 and A = 0, S' = S G S (G = B R^-1 B^T), so d(S^-1)/dt = -G(t) and
    # S(t)^-1 = S_f^-1 + int_t^T G(tau) dtau, for any B(t).
    R = np.array([[2.0, 0.3], [0.3, 1.0]])
    R_inv = np.linalg.inv(R)

    def B_fn(t):
        return np.array([[1.0 + 0.5 * np.sin(t), 0.2 * t], [0.3 * np.cos(2 * t), 1.0]])

    def G(t):
        Bt = B_fn(t)
        return Bt @ R_inv @ Bt.T

    T = 3.0
    S_f = np.array([[2.0, 0.5], [0.5, 1.0]])
    t = np.linspace(0.0, T, 7)
    sol = riccati_ode(np.zeros((2, 2)), B_fn, np.zeros((2, 2)), R, t, S_f, rtol=1e-11, atol=1e-13)
    for k, tk in enumerate(t):
        integral = quad_vec(G, tk, T, epsabs=1e-13, epsrel=1e-13)[0] if tk < T else 0.0
        S_exact = np.linalg.inv(np.linalg.inv(S_f) + integral)
        np.testing.assert_allclose(sol.S[k], S_exact, rtol=1e-7, atol=1e-10)
        np.testing.assert_allclose(sol.K[k], R_inv @ B_fn(tk).T @ S_exact, rtol=1e-7, atol=1e-10)


def test_riccati_ode_callable_constant_equals_array():
    rng = np.random.default_rng(3)
    A, B, Q, R = _random_system(rng, 3, 2)
    t = np.linspace(0.0, 2.0, 9)
    a = riccati_ode(A, B, Q, R, t, np.eye(3), rtol=1e-10, atol=1e-12)
    b = riccati_ode(lambda _t: A, lambda _t: B, Q, R, t, np.eye(3), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(a.S, b.S, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(a.K, b.K, rtol=1e-12, atol=1e-14)


def test_riccati_jacobian_matches_finite_differences():
    rng = np.random.default_rng(5)
    n, m = 4, 2
    A, B, Q, R = _random_system(rng, n, m)
    M = rng.normal(size=(n, n))
    S = M @ M.T
    iu = np.triu_indices(n)

    def F(v):
        Sv = np.zeros((n, n))
        Sv[iu] = v
        Sv = Sv + np.triu(Sv, 1).T
        K = np.linalg.solve(R, B.T @ Sv)
        return _riccati_residual(Sv, A, B, Q, K, None)[iu]

    v0 = S[iu]
    h = 1e-6
    J_fd = np.column_stack([(F(v0 + h * e) - F(v0 - h * e)) / (2 * h) for e in np.eye(v0.size)])
    K = np.linalg.solve(R, B.T @ S)
    np.testing.assert_allclose(_riccati_jacobian(A - B @ K), J_fd, rtol=1e-6, atol=1e-6)


def test_riccati_ode_uncontrollable_integrator_grows_linearly():
    # x2' = 0 uncontrollable and decoupled, weight q2: -s22' = q2 => s22 = q2 (T - t) + s22(T)
    A = np.array([[0.0, 0.0], [0.0, 0.0]])
    B = np.array([[1.0], [0.0]])
    q2, T = 3.0, 10.0
    t = np.linspace(0.0, T, 11)
    sol = riccati_ode(A, B, np.diag([1.0, q2]), 1.0, t, np.diag([0.0, 1.0]), rtol=1e-10)
    np.testing.assert_allclose(sol.S[:, 1, 1], 1.0 + q2 * (T - t), rtol=1e-8)
    np.testing.assert_allclose(sol.K[:, 0, 1], 0.0, atol=1e-12)


@pytest.mark.parametrize(
    ("t_grid", "S_final", "match"),
    [
        (np.array([0.0, 1.0, 1.0]), np.eye(2), "strictly increasing"),
        (np.array([1.0, 0.0]), np.eye(2), "strictly increasing"),
        (np.zeros((2, 2)), np.eye(2), "1-D"),
        (np.linspace(0, 1, 3), np.eye(3), "S_final must be 2x2"),
        (np.linspace(0, 1, 3), -np.eye(2), "semidefinite"),
    ],
)
def test_riccati_ode_validation(t_grid, S_final, match):
    with pytest.raises(ValueError, match=match):
        riccati_ode(np.eye(2), np.ones((2, 1)), np.eye(2), 1.0, t_grid, S_final)


def test_designs_are_cached_by_content_bit_for_bit(tmp_path, monkeypatch):
    """dde.control.design_cache: the second design of the same inputs is read back (the
    same bytes); another input is another design; DDE_NO_DESIGN_CACHE computes."""
    from dde.control.design_cache import cached

    monkeypatch.setenv("DDE_CACHE_DIR", str(tmp_path))
    calls = []

    def compute():
        calls.append(1)
        return {"K": np.linalg.solve(np.eye(3) * 3.0 + 1e-3, np.arange(9.0).reshape(3, 3))}

    a, hit_a = cached("test", {"A": np.eye(3)}, compute, ("dde.control.tvlqr",))
    b, hit_b = cached("test", {"A": np.eye(3)}, compute, ("dde.control.tvlqr",))
    assert (hit_a, hit_b) == (False, True) and len(calls) == 1
    assert a["K"].tobytes() == b["K"].tobytes()
    cached("test", {"A": 2 * np.eye(3)}, compute, ("dde.control.tvlqr",))
    assert len(calls) == 2
    monkeypatch.setenv("DDE_NO_DESIGN_CACHE", "1")
    _, hit = cached("test", {"A": np.eye(3)}, compute, ("dde.control.tvlqr",))
    assert not hit and len(calls) == 3

"""Tests of dde.control.controllability: ctrb (3.37), ranks, Kalman decomposition
(3.38-3.42)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from dde.control.controllability import (
    controllability_rank,
    ctrb,
    kalman_decomposition,
    uncontrollable_directions,
)
from dde.control.lqr import lqr

METHODS = ["staircase", "pbh", "scaled", "svd"]


def _random_orthogonal(rng: np.random.Generator, n: int) -> np.ndarray:
    Qm, Rm = np.linalg.qr(rng.normal(size=(n, n)))
    return Qm * np.sign(np.diag(Rm))


def _known_uncontrollable(rng, n, c, m, stable_uncontrollable=False):
    """``A = T [[A11, A12], [0, A22]] T^T``, ``B = T [B1; 0]`` with (A11, B1) controllable
    (generic) and a random orthogonal T; returns A, B, T, A11, B1, A22."""
    A11 = rng.normal(size=(c, c))
    A12 = rng.normal(size=(c, n - c))
    A22 = rng.normal(size=(n - c, n - c))
    if stable_uncontrollable:
        A22 = A22 - (np.max(np.linalg.eigvals(A22).real) + 0.5) * np.eye(n - c)
    B1 = rng.normal(size=(c, m))
    Abar = np.block([[A11, A12], [np.zeros((n - c, c)), A22]])
    Bbar = np.vstack([B1, np.zeros((n - c, m))])
    T = _random_orthogonal(rng, n)
    return T @ Abar @ T.T, T @ Bbar, T, A11, B1, A22


def _match(a, b):
    """Max distance between two eigenvalue sets after optimal matching."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    if a.size == 0:
        return 0.0
    d = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(d)
    return float(d[r, c].max())


def _chain(d):
    """Integrator chain x_i' = x_{i+1}, x_n' = u, in scaled coordinates z = diag(d) x."""
    n = len(d)
    A0 = np.diag(np.ones(n - 1), 1)
    B0 = np.zeros((n, 1))
    B0[-1] = 1.0
    D = np.diag(d)
    return D @ A0 @ np.diag(1.0 / np.asarray(d)), D @ B0


# ----------------------------------------------------------------------------------------
# ctrb and rank reports
# ----------------------------------------------------------------------------------------


def test_ctrb_is_the_krylov_matrix():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(4, 4))
    B = rng.normal(size=(4, 2))
    C = ctrb(A, B)
    expected = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(4)])
    assert C.shape == (4, 8)
    np.testing.assert_allclose(C, expected, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(ctrb(A, B[:, 0]), expected[:, ::2], rtol=1e-13, atol=1e-13)


def test_rank_report_fields():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(5, 5))
    B = rng.normal(size=(5, 1))
    rep = controllability_rank(A, B)
    C = ctrb(A, B)
    s = np.linalg.svd(C, compute_uv=False)
    np.testing.assert_allclose(rep.singular_values, s)
    assert rep.naive_rank == np.linalg.matrix_rank(C) == 5
    assert rep.naive_threshold == pytest.approx(s[0] * 5 * np.finfo(float).eps)
    assert rep.rank == 5 and rep.controllable and rep.n == 5
    assert rep.block_sizes == (1, 1, 1, 1, 1)
    assert rep.smallest_accepted > rep.tol >= rep.largest_rejected
    assert "rank 5/5" in str(rep) and "naive matrix_rank 5" in str(rep)


@pytest.mark.parametrize("method", METHODS)
def test_zero_input_matrix_has_rank_zero(method):
    rep = controllability_rank(np.eye(3), np.zeros((3, 1)), method=method)
    assert rep.rank == 0


def test_unknown_method_and_bad_tol():
    with pytest.raises(ValueError, match="unknown method"):
        controllability_rank(np.eye(2), np.ones((2, 1)), method="magic")
    with pytest.raises(ValueError, match="tol must be positive"):
        controllability_rank(np.eye(2), np.ones((2, 1)), tol=0.0)


@pytest.mark.parametrize("n", [5, 9, 13])
def test_badly_scaled_chain_naive_rank_wrong_staircase_right(n):
    # a controllable chain of integrators with state scaling spanning 1e-8 .. 1e8: the raw
    # controllability matrix has singular values from 1e8 down to 1e-8 (16 decades), so
    # numpy's default-tolerance rank misses the smallest ones.
    A, B = _chain(np.logspace(-8, 8, n))
    rep = controllability_rank(A, B, method="staircase")
    assert rep.naive_rank < n
    assert rep.rank == n
    assert rep.block_sizes == (1,) * n
    assert rep.dynamic_range > 1e15
    assert controllability_rank(A, B, method="scaled").rank == n
    assert controllability_rank(A, B, method="pbh").rank == n
    assert controllability_rank(A, B, method="svd").rank == rep.naive_rank  # same default
    dec = kalman_decomposition(A, B)
    assert dec.c == n


def test_badly_scaled_chain_with_uncontrollable_state():
    # the same chain plus a stable state w' = -w that feeds x1 but is not driven by u,
    # scaled by 1e6: controllable dimension n - 1 whatever the scaling.
    n = 7
    A0, B0 = _chain(np.ones(n - 1))
    A = np.zeros((n, n))
    A[: n - 1, : n - 1] = A0
    A[0, n - 1] = 1.0
    A[n - 1, n - 1] = -1.0
    B = np.vstack([B0, [[0.0]]])
    d = np.concatenate([np.logspace(-6, 6, n - 1), [1e6]])
    As = np.diag(d) @ A @ np.diag(1 / d)
    Bs = np.diag(d) @ B
    rep = controllability_rank(As, Bs)
    assert rep.rank == n - 1
    np.testing.assert_allclose(rep.uncontrollable_eigenvalues, [-1.0], atol=1e-9)
    assert controllability_rank(As, Bs, method="pbh").rank == n - 1
    assert controllability_rank(As, Bs, method="staircase", balance=True).rank == n - 1
    dec = kalman_decomposition(As, Bs)
    assert dec.c == n - 1
    assert dec.uncontrollable_directions()[0].name == f"x{n - 1}"


def test_fifteen_state_system_like_the_thesis():
    # 15 states, 2 inputs, 4 controllable (thesis 5.3.2), the uncontrollable part with a
    # triple integrator (like the multiplier states) and the state scaled over 1e-3..1e3:
    # the raw controllability matrix spans more than twenty decades.
    rng = np.random.default_rng(1)
    n, c, m = 15, 4, 2
    A22 = 0.3 * rng.normal(size=(n - c, n - c)) - 0.5 * np.eye(n - c)
    A22[:3] = 0.0
    A22[:, :3] = 0.0
    Abar = np.block(
        [[rng.normal(size=(c, c)), rng.normal(size=(c, n - c))], [np.zeros((n - c, c)), A22]]
    )
    Bbar = np.vstack([rng.normal(size=(c, m)), np.zeros((n - c, m))])
    T = _random_orthogonal(rng, n)
    D = np.diag(np.logspace(-3, 3, n))
    A = D @ T @ Abar @ T.T @ np.linalg.inv(D)
    B = D @ T @ Bbar
    rep = controllability_rank(A, B)
    assert rep.dynamic_range > 1e20
    assert rep.rank == c
    assert rep.smallest_accepted > 1e3 * rep.tol and rep.largest_rejected < 1e-2 * rep.tol
    assert controllability_rank(A, B, "pbh").rank == c  # balanced by default
    assert controllability_rank(A, B, "scaled").rank == c
    dec = kalman_decomposition(A, B)
    assert dec.c == c
    assert _match(dec.uncontrollable_eigenvalues, np.linalg.eigvals(A22)) < 1e-6


def test_staircase_rank_invariant_to_scaling_of_b():
    A, B = _chain(np.ones(6))
    for s in (1e-16, 1.0, 1e16):
        assert controllability_rank(A, s * B).rank == 6


def test_pbh_counts_geometric_deficiency_only():
    # an uncontrollable Jordan block (double integrator w1' = w2, w2' = 0) next to a
    # controllable integrator: c = 1, the staircase finds it, PBH sees one deficient
    # eigenvector only and reports an upper bound (documented limitation)
    A = np.zeros((3, 3))
    A[1, 2] = 1.0
    B = np.array([[1.0], [0.0], [0.0]])
    assert controllability_rank(A, B, "staircase").rank == 1
    assert controllability_rank(A, B, "pbh").rank == 2


# ----------------------------------------------------------------------------------------
# Kalman decomposition on random systems with a known uncontrollable part
# ----------------------------------------------------------------------------------------

CASES = [(6, 3, 1, 0), (7, 4, 2, 1), (9, 5, 2, 2), (10, 2, 1, 3), (8, 7, 3, 4), (15, 4, 2, 5)]


@pytest.mark.parametrize(("n", "c", "m", "seed"), CASES)
def test_kalman_decomposition_block_structure(n, c, m, seed):
    rng = np.random.default_rng(seed)
    A, B, _, A11, _, A22 = _known_uncontrollable(rng, n, c, m)
    dec = kalman_decomposition(A, B)
    assert dec.c == c
    P = dec.P
    np.testing.assert_allclose(P.T @ P, np.eye(n), atol=1e-12)  # orthonormal: P^-1 = P^T
    np.testing.assert_allclose(dec.Pinv, np.vstack([dec.M, dec.N]))  # 3.39
    np.testing.assert_allclose(dec.Abar, P.T @ A @ P, atol=1e-12)  # 3.40
    np.testing.assert_allclose(dec.Bbar, P.T @ B, atol=1e-12)  # 3.40 with Bbar = P^-1 B
    # block structure of 3.40
    assert np.max(np.abs(dec.Abar[c:, :c])) < 1e-10
    assert np.max(np.abs(dec.Bbar[c:])) < 1e-10
    assert max(dec.residual) < 1e-10
    # controllable subsystem 3.41
    np.testing.assert_allclose(dec.Atilde, dec.M @ A @ dec.X, atol=1e-12)
    np.testing.assert_allclose(dec.Btilde, dec.M @ B, atol=1e-12)
    assert controllability_rank(dec.Atilde, dec.Btilde).rank == c
    # the spectra split as constructed
    assert _match(dec.controllable_eigenvalues, np.linalg.eigvals(A11)) < 1e-8
    assert _match(dec.uncontrollable_eigenvalues, np.linalg.eigvals(A22)) < 1e-8
    # the robust ranks agree
    assert controllability_rank(A, B, "staircase").rank == c
    assert controllability_rank(A, B, "pbh").rank == c


@pytest.mark.parametrize(("n", "c", "m", "seed"), CASES)
def test_lift_gain_moves_only_controllable_eigenvalues(n, c, m, seed):
    rng = np.random.default_rng(seed)
    A, B, _, _, _, A22 = _known_uncontrollable(rng, n, c, m)
    dec = kalman_decomposition(A, B)
    Kt, _, Et = lqr(dec.Atilde, dec.Btilde, np.eye(c), np.eye(m))
    K = dec.lift_gain(Kt)  # 3.42
    assert K.shape == (m, n)
    np.testing.assert_allclose(K, np.hstack([Kt, np.zeros((m, n - c))]) @ dec.Pinv, atol=1e-12)
    np.testing.assert_allclose(K @ dec.Y, 0.0, atol=1e-12)
    closed = np.linalg.eigvals(A - B @ K)
    expected = np.concatenate([Et, np.linalg.eigvals(A22)])
    assert _match(closed, expected) < 1e-7
    assert np.all(Et.real < 0)
    # the uncontrollable eigenvalues are unchanged by the feedback
    assert (
        _match(
            dec.uncontrollable_eigenvalues,
            np.linalg.eigvals((dec.Pinv @ (A - B @ K) @ dec.P)[c:, c:]),
        )
        < 1e-8
    )


def test_decomposition_lqr_agrees_with_full_lqr_on_controllable_subspace():
    # with a stable uncontrollable part the full ARE is solvable; its gain coincides with
    # the decomposed design on X (the controllable block of S solves its own ARE) but also
    # feeds back the uncontrollable directions Y, which the thesis' design does not.
    rng = np.random.default_rng(42)
    n, c, m = 8, 5, 2
    A, B, *_ = _known_uncontrollable(rng, n, c, m, stable_uncontrollable=True)
    Lq = rng.normal(size=(n, n))
    Q = Lq @ Lq.T + np.eye(n)
    R = np.diag([1.0, 2.0])
    K_full, S_full, _ = lqr(A, B, Q, R)
    dec = kalman_decomposition(A, B)
    K_dec, S_dec, E_dec = dec.lqr(Q, R)
    np.testing.assert_allclose(K_dec @ dec.X, K_full @ dec.X, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(K_dec @ dec.Y, 0.0, atol=1e-12)
    assert np.max(np.abs(K_full @ dec.Y)) > 1e-3
    np.testing.assert_allclose(dec.X.T @ S_dec @ dec.X, dec.X.T @ S_full @ dec.X, rtol=1e-8)
    assert np.all(E_dec.real < 0)


def test_lifted_gain_is_basis_independent():
    rng = np.random.default_rng(9)
    A, B, *_ = _known_uncontrollable(rng, 7, 4, 2)
    dec = kalman_decomposition(A, B)
    K1 = dec.lqr(np.eye(7), np.eye(2)).K
    # another orthonormal basis of the controllable subspace: X W
    W = _random_orthogonal(rng, 4)
    X2 = dec.X @ W
    Kt2, _, _ = lqr(X2.T @ A @ X2, X2.T @ B, X2.T @ X2, np.eye(2))
    np.testing.assert_allclose(Kt2 @ X2.T, K1, rtol=1e-8, atol=1e-10)


def test_fully_controllable_and_fully_uncontrollable_edge_cases():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(4, 4))
    dec = kalman_decomposition(A, rng.normal(size=(4, 1)))
    assert dec.c == 4 and dec.Y.shape == (4, 0)
    assert dec.uncontrollable_directions() == []
    dec0 = kalman_decomposition(A, np.zeros((4, 2)))
    assert dec0.c == 0 and dec0.Atilde.shape == (0, 0)
    np.testing.assert_array_equal(dec0.lift_gain(np.zeros((2, 0))), np.zeros((2, 4)))
    np.testing.assert_array_equal(dec0.lqr(np.eye(4), np.eye(2)).K, np.zeros((2, 4)))
    with pytest.raises(ValueError, match="Ktilde must be 1x4"):
        dec.lift_gain(np.zeros((1, 3)))


# ----------------------------------------------------------------------------------------
# subsets of states and naming
# ----------------------------------------------------------------------------------------

NAMES = ["p", "v", "theta", "lam1", "lam2"]


def _with_multipliers():
    """p' = v, v' = u1 + 0.3 lam1, theta' = u2, lam1' = p + theta, lam2' = v.

    lam1, lam2 are integrators driven by the state (like the lambda states of the
    thesis' models) that we want to leave out of the design."""
    A = np.zeros((5, 5))
    A[0, 1] = 1.0
    A[1, 3] = 0.3
    A[3, 0] = A[3, 2] = 1.0
    A[4, 1] = 1.0
    B = np.zeros((5, 2))
    B[1, 0] = 1.0
    B[2, 1] = 1.0
    return A, B


def test_excluding_states_designs_on_the_sub_block():
    A, B = _with_multipliers()
    Q = np.diag([10.0, 1.0, 5.0, 2.0, 2.0])
    R = np.eye(2)
    dec = kalman_decomposition(A, B, exclude=["lam1", "lam2"], state_names=NAMES)
    np.testing.assert_array_equal(dec.states, [0, 1, 2])
    np.testing.assert_array_equal(dec.excluded, [3, 4])
    assert dec.n == 3 and dec.n_full == 5 and dec.c == 3
    K = dec.lqr(Q, R).K
    assert K.shape == (2, 5)
    np.testing.assert_array_equal(K[:, 3:], 0.0)  # no lambda feedback
    K_sub = lqr(A[:3, :3], B[:3], Q[:3, :3], R).K
    np.testing.assert_allclose(K[:, :3], K_sub, rtol=1e-9, atol=1e-12)
    # the same selection by indices, by a mask and by `states`
    for kw in ({"exclude": [3, 4]}, {"states": [0, 1, 2]}, {"states": np.arange(5) < 3}):
        np.testing.assert_allclose(kalman_decomposition(A, B, **kw).lqr(Q, R).K, K)
    # with lambda the system is not controllable: (lam2 - p)' = v - v = 0, a conserved
    # combination like the rolling relations of the thesis' models
    full = kalman_decomposition(A, B, state_names=NAMES)
    assert full.c == 4
    assert controllability_rank(A, B).naive_rank == 4  # small and well scaled: naive is fine
    (d,) = full.uncontrollable_directions()
    assert {nm for nm, _ in d.components} == {"p", "lam2"}
    np.testing.assert_allclose(
        np.abs(full.Y[:, 0]), np.array([1, 0, 0, 0, 1]) / np.sqrt(2), atol=1e-12
    )


def test_state_selection_errors():
    A, B = _with_multipliers()
    with pytest.raises(ValueError, match="unknown state"):
        kalman_decomposition(A, B, exclude=["mu"], state_names=NAMES)
    with pytest.raises(ValueError, match="no state_names"):
        kalman_decomposition(A, B, exclude=["lam1"])
    with pytest.raises(ValueError, match="out of range"):
        kalman_decomposition(A, B, exclude=[7])
    with pytest.raises(ValueError, match="no states left"):
        kalman_decomposition(A, B, exclude=range(5))


def test_uncontrollable_directions_named_by_state():
    # lam1' = 0 and lam2' = -lam2 are not driven by anything, but feed the rest
    A, B = _with_multipliers()
    A[3, :] = 0.0
    A[4, :] = 0.0
    A[4, 4] = -1.0
    A[0, 4] = 0.5
    # shuffle the states so the uncontrollable ones are not last
    perm = np.array([3, 0, 4, 1, 2])
    Ap, Bp = A[np.ix_(perm, perm)], B[perm]
    names = [NAMES[i] for i in perm]
    dec = kalman_decomposition(Ap, Bp, state_names=names)
    assert dec.c == 3
    dirs = dec.uncontrollable_directions()
    assert sorted(d.name for d in dirs) == ["lam1", "lam2"]
    for d in dirs:
        assert len(d.components) == 1 and abs(d.components[0][1]) == pytest.approx(1.0)
    w = dec.uncontrollability_weights()
    for nm in ("lam1", "lam2"):
        assert w[nm] == pytest.approx(1.0)
    for nm in ("p", "v", "theta"):
        assert w[nm] == pytest.approx(0.0, abs=1e-12)
    rep = controllability_rank(Ap, Bp)
    assert rep.rank == 3
    np.testing.assert_allclose(
        np.sort(rep.uncontrollable_eigenvalues.real), [-1.0, 0.0], atol=1e-12
    )


@pytest.mark.parametrize("seed", range(4))
def test_uncontrollable_state_axes_are_recovered_in_a_dense_system(seed):
    # states 0..4 controllable (dense), states 5..7 dense among themselves and feeding the
    # rest, never driven; scattered by a permutation. The complement from the SVDs is an
    # arbitrary basis of span(e_5, e_6, e_7); the decomposition must rotate it onto axes.
    rng = np.random.default_rng(seed)
    n, c, m = 8, 5, 2
    A = rng.normal(size=(n, n))
    A[c:, :c] = 0.0
    B = np.vstack([rng.normal(size=(c, m)), np.zeros((n - c, m))])
    perm = rng.permutation(n)
    names = [f"s{i}" for i in range(n)]
    Ap, Bp = A[np.ix_(perm, perm)], B[perm]
    names_p = [names[i] for i in perm]
    dec = kalman_decomposition(Ap, Bp, state_names=names_p)
    assert dec.c == c
    dirs = dec.uncontrollable_directions()
    assert sorted(d.name for d in dirs) == ["s5", "s6", "s7"]
    for d in dirs:
        assert len(d.components) == 1
        assert abs(d.components[0][1]) == pytest.approx(1.0, abs=1e-10)
    np.testing.assert_allclose(dec.P.T @ dec.P, np.eye(n), atol=1e-12)
    assert max(dec.residual) < 1e-10


def test_uncontrollable_direction_mixing_two_states():
    # x1 - x2 is unreachable when u drives x1 and x2 identically (A = -I)
    A = -np.eye(3)
    B = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    dec = kalman_decomposition(A, B)
    assert dec.c == 2
    (d,) = uncontrollable_directions(dec, ["a", "b", "c"])
    assert {nm for nm, _ in d.components} == {"a", "b"}
    assert abs(d.components[0][1]) == pytest.approx(1 / np.sqrt(2))
    assert d.components[0][1] * d.components[1][1] < 0
    assert "a" in d.label and "b" in d.label

"""Tests of dde.control.tvlqr: frozen-time and Riccati-differential TVLQR, schedules."""

from __future__ import annotations

import numpy as np
import pytest

from dde.control.controllability import kalman_decomposition
from dde.control.lqr import lqr, riccati_ode
from dde.control.tvlqr import GainSchedule, frozen_lqr_gains, riccati_tvlqr_gains


def _random_orthogonal(rng, n):
    Qm, Rm = np.linalg.qr(rng.normal(size=(n, n)))
    return Qm * np.sign(np.diag(Rm))


def _constant(t, A, B):
    n_t = t.size
    return np.broadcast_to(A, (n_t, *A.shape)).copy(), np.broadcast_to(B, (n_t, *B.shape)).copy()


def _controllable(seed, n=4, m=2):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    B = rng.normal(size=(n, m))
    L = rng.normal(size=(n, n))
    return A, B, L @ L.T + np.eye(n), np.diag(rng.uniform(0.5, 2.0, size=m))


def _with_uncontrollable_integrator(seed, coupled):
    """Rotated [p, v, w]: p' = v, v' = u + (w if coupled), w' = 0 (uncontrollable integrator).

    Returns A, B, Q (= T diag(1, 1, q_w) T^T), q_w, T."""
    A0 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0 if coupled else 0.0], [0.0, 0.0, 0.0]])
    B0 = np.array([[0.0], [1.0], [0.0]])
    q_w = 3.0
    T = _random_orthogonal(np.random.default_rng(seed), 3)
    return T @ A0 @ T.T, T @ B0, T @ np.diag([1.0, 1.0, q_w]) @ T.T, q_w, T


# ----------------------------------------------------------------------------------------
# GainSchedule
# ----------------------------------------------------------------------------------------


def test_gain_schedule_exact_at_grid_points_and_linear_between():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.1, 1.0, size=12))
    K = rng.normal(size=(12, 2, 5))
    sched = GainSchedule(t, K)
    assert (sched.m, sched.n) == (2, 5)
    for k in range(t.size):
        np.testing.assert_array_equal(sched(t[k]), K[k])  # bit-exact
    np.testing.assert_array_equal(sched(t), K)
    for k in range(t.size - 1):
        w = 0.3
        tm = (1 - w) * t[k] + w * t[k + 1]
        np.testing.assert_allclose(sched(tm), (1 - w) * K[k] + w * K[k + 1], rtol=1e-12, atol=1e-14)
    # clamped outside the grid
    np.testing.assert_array_equal(sched(t[0] - 5.0), K[0])
    np.testing.assert_array_equal(sched(t[-1] + 5.0), K[-1])
    assert sched(np.array([t[0], t[3]])).shape == (2, 2, 5)
    dx = rng.normal(size=5)
    np.testing.assert_allclose(sched.feedback(t[2], dx), -K[2] @ dx)


def test_gain_schedule_zero_order_hold():
    t = np.array([0.0, 1.0, 2.0])
    K = np.arange(3.0).reshape(3, 1, 1)
    sched = GainSchedule(t, K, kind="previous")
    assert sched(0.99)[0, 0] == 0.0
    assert sched(1.0)[0, 0] == 1.0
    assert sched(1.5)[0, 0] == 1.0
    assert sched(2.0)[0, 0] == 2.0
    assert sched(9.0)[0, 0] == 2.0


def test_gain_schedule_single_sample_and_validation():
    K = np.ones((1, 1, 2))
    np.testing.assert_array_equal(GainSchedule([0.0], K)(3.0), K[0])
    with pytest.raises(ValueError, match="strictly increasing"):
        GainSchedule([0.0, 0.0], np.ones((2, 1, 2)))
    with pytest.raises(ValueError, match="shape"):
        GainSchedule([0.0, 1.0], np.ones((3, 1, 2)))
    with pytest.raises(ValueError, match="kind"):
        GainSchedule([0.0, 1.0], np.ones((2, 1, 2)), kind="cubic")


# ----------------------------------------------------------------------------------------
# time-invariant systems: both schedules reduce to the algebraic LQR
# ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("decompose", [True, False])
@pytest.mark.parametrize("seed", [0, 1])
def test_frozen_gains_on_constant_system_equal_lqr(seed, decompose):
    A, B, Q, R = _controllable(seed)
    t = np.linspace(0.0, 5.0, 11)
    A_seq, B_seq = _constant(t, A, B)
    res = frozen_lqr_gains(t, A_seq, B_seq, Q, R, decompose=decompose)
    K_are = lqr(A, B, Q, R).K
    assert res.K.shape == (11, 2, 4)
    np.testing.assert_array_equal(res.c, 4)
    for k in range(t.size):
        np.testing.assert_allclose(res.K[k], K_are, rtol=1e-8, atol=1e-10)
    assert np.all(res.closed_loop_abscissa < 0)
    np.testing.assert_array_equal(res.schedule(t[3]), res.K[3])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_riccati_tvlqr_with_are_terminal_is_stationary(seed):
    A, B, Q, R = _controllable(seed)
    t = np.linspace(0.0, 5.0, 26)
    res = riccati_tvlqr_gains(t, *_constant(t, A, B), Q, R, rtol=1e-10, atol=1e-12)
    K_are, S_are, _ = lqr(A, B, Q, R)
    assert res.terminal == "are"
    np.testing.assert_allclose(res.Qf, S_are)
    np.testing.assert_allclose(res.K, np.broadcast_to(K_are, res.K.shape), rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_riccati_tvlqr_converges_to_lqr_away_from_final_time(seed):
    A, B, Q, R = _controllable(seed)
    K_are, _, E = lqr(A, B, Q, R)
    tau = 1.0 / np.min(-E.real)  # slowest closed-loop time constant
    T = 40.0 * tau
    t = np.linspace(0.0, T, 401)
    A_seq, B_seq = _constant(t, A, B)
    res = riccati_tvlqr_gains(t, A_seq, B_seq, Q, R, Qf=np.zeros((4, 4)), rtol=1e-10, atol=1e-12)
    assert res.terminal == "given"
    away = t <= T - 20.0 * tau
    assert away.sum() > 100
    for k in np.flatnonzero(away):
        np.testing.assert_allclose(res.K[k], K_are, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(res.K[-1], 0.0, atol=1e-14)  # K(t_f) = R^-1 B^T Qf = 0
    frozen = frozen_lqr_gains(t, A_seq, B_seq, Q, R)
    np.testing.assert_allclose(res.K[away], frozen.K[away], rtol=1e-6, atol=1e-8)


def test_riccati_tvlqr_interpolation_exact_for_affine_a():
    # A(t) = A0 + t A1 is reproduced exactly by linear interpolation between samples, so
    # the tabulated TVLQR must equal the Riccati ODE with the callable A(t)
    rng = np.random.default_rng(4)
    A0, A1 = rng.normal(size=(3, 3)), 0.2 * rng.normal(size=(3, 3))
    B0, B1 = rng.normal(size=(3, 1)), 0.1 * rng.normal(size=(3, 1))
    Q, R, Qf = np.eye(3), np.array([[0.5]]), 2.0 * np.eye(3)
    t = np.linspace(0.0, 3.0, 7)
    A_seq = A0[None] + t[:, None, None] * A1[None]
    B_seq = B0[None] + t[:, None, None] * B1[None]
    tab = riccati_tvlqr_gains(t, A_seq, B_seq, Q, R, Qf=Qf, rtol=1e-11, atol=1e-13)
    fine = np.linspace(0.0, 3.0, 61)
    ref = riccati_ode(
        lambda s: A0 + s * A1, lambda s: B0 + s * B1, Q, R, fine, Qf, rtol=1e-11, atol=1e-13
    )
    np.testing.assert_allclose(tab.S, ref.S[::10], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(tab.K, ref.K[::10], rtol=1e-7, atol=1e-9)


# ----------------------------------------------------------------------------------------
# uncontrollable modes
# ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("coupled", [False, True])
def test_uncontrollable_integrator_frozen_and_riccati(coupled):
    A, B, Q, q_w, T = _with_uncontrollable_integrator(5, coupled)
    t = np.linspace(0.0, 30.0, 61)
    A_seq, B_seq = _constant(t, A, B)
    with pytest.raises(ValueError, match=r"t\[0\]"):
        frozen_lqr_gains(t, A_seq, B_seq, Q, 1.0, decompose=False)  # not stabilizable
    frozen = frozen_lqr_gains(t, A_seq, B_seq, Q, 1.0)
    np.testing.assert_array_equal(frozen.c, 2)
    dec = kalman_decomposition(A, B)
    K_dec = dec.lqr(Q, 1.0).K
    np.testing.assert_allclose(frozen.K, np.broadcast_to(K_dec, frozen.K.shape), atol=1e-10)
    # the lifted gain is the double-integrator gain on (p, v) in the rotated coordinates
    np.testing.assert_allclose(K_dec @ T, [[1.0, np.sqrt(3.0), 0.0]], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(frozen.closed_loop_abscissa, 0.0, atol=1e-8)  # w stays

    res = riccati_tvlqr_gains(t, A_seq, B_seq, Q, 1.0, rtol=1e-10, atol=1e-12)
    assert res.terminal == "are-controllable"
    assert np.all(np.isfinite(res.K)) and np.all(np.isfinite(res.S))
    Xc, Y = dec.X, dec.Y
    away = t <= 15.0
    for k in np.flatnonzero(away):  # controllable part: the algebraic gain
        np.testing.assert_allclose(res.K[k] @ Xc, K_dec @ Xc, rtol=1e-6, atol=1e-8)
    w_axis = T[:, 2]
    if not coupled:
        # decoupled integrator weighted q_w, terminal weight q_w: s_ww = q_w (1 + t_f - t)
        s_ww = np.einsum("i,kij,j->k", w_axis, res.S, w_axis)
        np.testing.assert_allclose(s_ww, q_w * (1.0 + t[-1] - t), rtol=1e-7)
        np.testing.assert_allclose(res.K @ Y, 0.0, atol=1e-8)
    else:
        # w pushes v: the optimal finite-horizon gain compensates it, the frozen one cannot
        assert np.max(np.abs(res.K[away] @ Y)) > 0.1
        np.testing.assert_allclose(frozen.K @ Y, 0.0, atol=1e-10)


def test_excluded_states_get_zero_gain_in_both_schedules():
    # p' = v, v' = u + 0.3 lam, lam' = p: design without lam
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.3], [1.0, 0.0, 0.0]])
    B = np.array([[0.0], [1.0], [0.0]])
    names = ["p", "v", "lam"]
    t = np.linspace(0.0, 20.0, 41)
    A_seq, B_seq = _constant(t, A, B)
    Q = np.diag([1.0, 1.0, 5.0])
    fr = frozen_lqr_gains(t, A_seq, B_seq, Q, 1.0, exclude=["lam"], state_names=names)
    tv = riccati_tvlqr_gains(t, A_seq, B_seq, Q, 1.0, exclude=[2], rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(fr.K[:, :, 2], 0.0)
    np.testing.assert_array_equal(tv.K[:, :, 2], 0.0)
    np.testing.assert_array_equal(tv.S[:, 2, :], 0.0)
    K_sub = np.array([[1.0, np.sqrt(3.0)]])  # double integrator, Q = I, R = 1
    np.testing.assert_allclose(fr.K[:, :, :2], np.broadcast_to(K_sub, (41, 1, 2)), rtol=1e-9)
    np.testing.assert_allclose(tv.K[:, :, :2], np.broadcast_to(K_sub, (41, 1, 2)), rtol=1e-6)
    np.testing.assert_array_equal(fr.states, [0, 1])
    np.testing.assert_array_equal(fr.c, 2)


def test_frozen_gains_follow_a_time_varying_system():
    # frozen-time LQR is pointwise: at every sample it is the algebraic gain of (A_k, B_k)
    rng = np.random.default_rng(8)
    A0, A1 = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    B = rng.normal(size=(3, 1))
    t = np.linspace(0.0, 2.0, 9)
    A_seq = np.stack([A0 + np.sin(tk) * A1 for tk in t])
    B_seq = np.stack([B] * t.size)
    res = frozen_lqr_gains(t, A_seq, B_seq, np.eye(3), 1.0)
    for k in range(t.size):
        np.testing.assert_allclose(res.K[k], lqr(A_seq[k], B, np.eye(3), 1.0).K, rtol=1e-8)


@pytest.mark.parametrize(
    ("t", "A_seq", "B_seq", "match"),
    [
        (np.array([0.0, 1.0]), np.zeros((3, 2, 2)), np.zeros((2, 2, 1)), "A_seq"),
        (np.array([0.0, 1.0]), np.zeros((2, 2, 2)), np.zeros((2, 3, 1)), "B_seq"),
        (np.array([1.0, 0.0]), np.zeros((2, 2, 2)), np.zeros((2, 2, 1)), "increasing"),
    ],
)
def test_sequence_validation(t, A_seq, B_seq, match):
    with pytest.raises(ValueError, match=match):
        frozen_lqr_gains(t, A_seq, B_seq, np.eye(2), 1.0)
    with pytest.raises(ValueError, match=match):
        riccati_tvlqr_gains(t, A_seq, B_seq, np.eye(2), 1.0)

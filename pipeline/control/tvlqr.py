"""Time-varying LQR along a trajectory: frozen-time and Riccati-differential gains.

The linearization of the thesis' models along an equilibrium trajectory (3.28-3.31)
gives samples ``A_k = A(t_k)``, ``B_k = B(t_k)`` on a time grid. Two gain schedules:

* :func:`frozen_lqr_gains` is the thesis' method (Section 5.3.2): at every grid time
  the system is frozen, decomposed (3.38-3.41), the *algebraic* Riccati equation is
  solved on its controllable subsystem and the gain lifted back (3.42). That is
  frozen-time LQR; it is not a solution of the Riccati differential equation 3.47.
* :func:`riccati_tvlqr_gains` is true finite-horizon time-varying LQR: the Riccati
  differential equation (3.47) integrated backwards with ``A(t)``, ``B(t)``
  interpolated linearly between the samples (as Drake's
  ``FiniteHorizonLinearQuadraticRegulator`` does with a first-order-hold trajectory).

docs/errata.md asks for both, to be compared. :class:`GainSchedule` interpolates
either result during simulation, ``u = u_ref(t) - K(t) (x - x_ref(t))`` (3.43, 3.49).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from dde.control.controllability import _select_states, kalman_decomposition
from dde.control.lqr import _as_matrix, _check_weights, lqr

__all__ = [
    "FrozenLQRGains",
    "GainSchedule",
    "TVLQRGains",
    "frozen_lqr_gains",
    "riccati_tvlqr_gains",
]


def _interp(t_grid: np.ndarray, Y: np.ndarray, t: Any, kind: str = "linear") -> np.ndarray:
    """Piecewise-linear (or previous-value) interpolation of ``Y[k]`` at ``t``, clamped.

    Exact at the grid points: there the weight is exactly 0 or 1.
    """
    tq = np.asarray(t, dtype=float)
    scalar = tq.ndim == 0
    tq = np.atleast_1d(tq)
    n_t = t_grid.size
    if n_t == 1:
        out = np.broadcast_to(Y[0], tq.shape + Y.shape[1:]).copy()
        return out[0] if scalar else out
    tc = np.clip(tq, t_grid[0], t_grid[-1])
    i = np.clip(np.searchsorted(t_grid, tc, side="right") - 1, 0, n_t - 2)
    if kind == "previous":
        j = np.where(tc >= t_grid[i + 1], i + 1, i)
        out = Y[j]
    else:
        w = (tc - t_grid[i]) / (t_grid[i + 1] - t_grid[i])
        w = w.reshape(w.shape + (1,) * (Y.ndim - 1))
        out = (1.0 - w) * Y[i] + w * Y[i + 1]
    return out[0] if scalar else out


@dataclass(frozen=True, eq=False)
class GainSchedule:
    """A gain ``K(t)`` sampled on a time grid, interpolated in time.

    Attributes
    ----------
    t : ndarray, shape (n_t,)
        Strictly increasing sample times.
    K : ndarray, shape (n_t, m, n)
        Gains at the sample times.
    kind : {"linear", "previous"}
        ``"linear"`` (default): linear interpolation between samples;
        ``"previous"``: zero-order hold of the last sample at or before ``t``.
        Outside ``[t[0], t[-1]]`` the end values are held (clamped).

    Examples
    --------
    >>> sched = frozen_lqr_gains(t, A_seq, B_seq, Q, R).schedule  # doctest: +SKIP
    >>> u = u_ref - sched(t_now) @ (x - x_ref)                     # doctest: +SKIP
    """

    t: np.ndarray
    K: np.ndarray
    kind: Literal["linear", "previous"] = "linear"

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        K = np.asarray(self.K, dtype=float)
        if t.ndim != 1 or t.size == 0:
            raise ValueError(f"t must be a non-empty 1-D array, got shape {t.shape}")
        if np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)):
            raise ValueError("t must be finite and strictly increasing")
        if K.ndim != 3 or K.shape[0] != t.size:
            raise ValueError(f"K must have shape (n_t={t.size}, m, n), got {K.shape}")
        if self.kind not in ("linear", "previous"):
            raise ValueError(f"kind must be 'linear' or 'previous', got {self.kind!r}")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "K", K)

    @property
    def m(self) -> int:
        """Number of inputs."""
        return self.K.shape[1]

    @property
    def n(self) -> int:
        """Number of states."""
        return self.K.shape[2]

    def __call__(self, t: Any) -> np.ndarray:
        """``K(t)``: shape (m, n) for a scalar ``t``, (len(t), m, n) for an array."""
        return _interp(self.t, self.K, t, self.kind)

    def feedback(self, t: float, dx: Any) -> np.ndarray:
        """The feedback ``-K(t) dx`` (3.43/3.49) for a state deviation ``dx``."""
        return -(self(t) @ np.asarray(dx, dtype=float))


def _check_sequences(t: Any, A_seq: Any, B_seq: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    A_seq = np.asarray(A_seq, dtype=float)
    B_seq = np.asarray(B_seq, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"t must be a non-empty 1-D array, got shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("t must be finite and strictly increasing")
    n_t = t.size
    if A_seq.ndim != 3 or A_seq.shape[0] != n_t or A_seq.shape[1] != A_seq.shape[2]:
        raise ValueError(f"A_seq must have shape (n_t={n_t}, n, n), got {A_seq.shape}")
    n = A_seq.shape[1]
    if B_seq.ndim == 2 and B_seq.shape == (n_t, n):
        B_seq = B_seq[:, :, None]
    if B_seq.ndim != 3 or B_seq.shape[:2] != (n_t, n):
        raise ValueError(f"B_seq must have shape (n_t={n_t}, n={n}, m), got {B_seq.shape}")
    if not (np.all(np.isfinite(A_seq)) and np.all(np.isfinite(B_seq))):
        raise ValueError("A_seq and B_seq must be finite")
    return t, A_seq, B_seq


def _sub_weight(name: str, W: Any, n_full: int, keep: np.ndarray) -> np.ndarray:
    W = _as_matrix(name, W)
    if W.shape == (n_full, n_full):
        return W[np.ix_(keep, keep)]
    if W.shape == (keep.size, keep.size):
        return W
    raise ValueError(
        f"{name} must be {n_full}x{n_full} (full state) or {keep.size}x{keep.size} "
        f"(designed states), got shape {W.shape}"
    )


@dataclass(frozen=True, eq=False)
class FrozenLQRGains:
    """Result of :func:`frozen_lqr_gains`.

    Attributes
    ----------
    t : ndarray, shape (n_t,)
    K : ndarray, shape (n_t, m, n)
        Gains of the full state (zero columns for excluded states).
    c : ndarray of int, shape (n_t,)
        Controllable dimension at each time (n of the designed states when
        ``decompose=False``).
    closed_loop_abscissa : ndarray, shape (n_t,)
        ``max Re eig(A_k - B_k K_k)`` of the frozen full system (uncontrollable and
        excluded modes included), a diagnostic only: frozen-time stability does not
        imply stability of the time-varying closed loop.
    states : ndarray of int
        The designed states.
    """

    t: np.ndarray
    K: np.ndarray
    c: np.ndarray
    closed_loop_abscissa: np.ndarray
    states: np.ndarray

    @property
    def schedule(self) -> GainSchedule:
        """The gains as a :class:`GainSchedule` (linear interpolation)."""
        return GainSchedule(self.t, self.K)


def frozen_lqr_gains(
    t: Any,
    A_seq: Any,
    B_seq: Any,
    Q: Any,
    R: Any,
    decompose: bool = True,
    tol: float | None = None,
    *,
    states: Sequence[int | str] | np.ndarray | None = None,
    exclude: Sequence[int | str] | np.ndarray | None = None,
    state_names: Sequence[str] | None = None,
) -> FrozenLQRGains:
    """Frozen-time LQR gains along a trajectory, the thesis' method (Section 5.3.2).

    At every grid time ``t_k``: the Kalman decomposition of ``(A_k, B_k)``
    (3.38-3.41), the algebraic Riccati equation on the controllable subsystem
    ``(Atilde, Btilde)`` with ``Qtilde = X^T Q X``, and the gain lifted back,
    ``K_k = [Ktilde, 0] P^{-1}`` (3.42).

    Parameters
    ----------
    t : array_like, shape (n_t,)
        Strictly increasing times.
    A_seq : array_like, shape (n_t, n, n)
    B_seq : array_like, shape (n_t, n, m)
    Q : array_like
        State weight, full (n x n) or on the designed states.
    R : array_like, shape (m, m)
        Input weight, symmetric positive definite.
    decompose : bool
        True (thesis): design on the controllable subsystem at each time. False: plain
        :func:`~dde.control.lqr.lqr` on the (designed) system, which fails unless
        it is stabilizable at every time.
    tol : float, optional
        Staircase rank tolerance (see
        :func:`~dde.control.controllability.controllability_rank`).
    states, exclude, state_names
        Design on a subset of the states (for instance without the multiplier
        integrators ``lambda_i``); the excluded states get zero gain. See
        :func:`~dde.control.controllability.kalman_decomposition`.

    Returns
    -------
    FrozenLQRGains
        ``K`` (n_t, m, n), ``c`` (n_t,), diagnostics and ``.schedule``. A linearization
        equal (bit for bit) to an earlier one reuses its decomposition and gain, so a
        steady nominal (a line) costs one solve.

    Notes
    -----
    The lifted gain is invariant to the choice of orthonormal basis ``X`` of the
    controllable subspace, so the schedule is continuous in time wherever ``A_k``,
    ``B_k`` are and ``c`` does not change (no sign flips from SVDs). It is zero on the
    uncontrollable directions; the infinite-horizon optimum of a stabilizable system
    also feeds those back (compensating their effect on the controllable part), so
    with ``decompose=True`` the gain differs from :func:`lqr` on the ``Y`` directions
    while agreeing on ``X``.
    """
    t, A_seq, B_seq = _check_sequences(t, A_seq, B_seq)
    n_t, n_full, m = B_seq.shape
    keep = _select_states(n_full, states, exclude, state_names)
    Qs = _sub_weight("Q", Q, n_full, keep)
    Qs, R, _ = _check_weights(keep.size, m, Qs, R)
    K = np.zeros((n_t, m, n_full))
    c = np.zeros(n_t, dtype=int)
    abscissa = np.zeros(n_t)
    solved: dict[bytes, tuple[np.ndarray, int, float]] = {}
    for k in range(n_t):
        As = A_seq[k][np.ix_(keep, keep)]
        Bs = B_seq[k][keep]
        # a linearization met before (a line or any steady nominal: every grid point) is
        # solved once: the same inputs give the same gain bit for bit
        key = A_seq[k].tobytes() + B_seq[k].tobytes()
        if key in solved:
            K[k], c[k], abscissa[k] = solved[key]
            continue
        try:
            if decompose:
                dec = kalman_decomposition(As, Bs, tol)
                Kk = np.zeros((m, n_full))
                Kk[:, keep] = dec.lqr(Qs, R).K
                c[k] = dec.c
            else:
                Kk = np.zeros((m, n_full))
                Kk[:, keep] = lqr(As, Bs, Qs, R).K
                c[k] = keep.size
        except ValueError as exc:
            raise ValueError(f"frozen LQR failed at t[{k}] = {t[k]:.6g}: {exc}") from exc
        K[k] = Kk
        abscissa[k] = float(np.max(np.linalg.eigvals(A_seq[k] - B_seq[k] @ Kk).real))
        solved[key] = (Kk, c[k], abscissa[k])
    return FrozenLQRGains(t=t, K=K, c=c, closed_loop_abscissa=abscissa, states=keep)


@dataclass(frozen=True, eq=False)
class TVLQRGains:
    """Result of :func:`riccati_tvlqr_gains`.

    Attributes
    ----------
    t : ndarray, shape (n_t,)
    K : ndarray, shape (n_t, m, n)
        Gains of the full state (zero columns for excluded states).
    S : ndarray, shape (n_t, n, n)
        Cost-to-go matrices on the full state (zero rows/columns for excluded states).
    Qf : ndarray
        Terminal weight used, on the designed states.
    terminal : str
        How ``Qf`` was chosen: ``"given"``, ``"are"`` (algebraic solution at the final
        time), ``"are-controllable"`` (algebraic solution on the controllable subspace
        plus ``Q`` on its complement) or ``"Q"``.
    states : ndarray of int
        The designed states.
    nfev : int
        Right-hand-side evaluations of the integrator.
    """

    t: np.ndarray
    K: np.ndarray
    S: np.ndarray
    Qf: np.ndarray
    terminal: str
    states: np.ndarray
    nfev: int

    @property
    def schedule(self) -> GainSchedule:
        """The gains as a :class:`GainSchedule` (linear interpolation)."""
        return GainSchedule(self.t, self.K)


def _terminal_weight(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, tol: float | None
) -> tuple[np.ndarray, str]:
    """Default terminal weight: the algebraic Riccati solution on the stabilizable part."""
    try:
        return lqr(A, B, Q, R).S, "are"
    except ValueError:
        pass
    try:
        dec = kalman_decomposition(A, B, tol)
        Y = dec.Y
        Sf = dec.lqr(Q, R).S + Y @ (Y.T @ Q @ Y) @ Y.T
        return 0.5 * (Sf + Sf.T), "are-controllable"
    except ValueError:
        return Q.copy(), "Q"


def riccati_tvlqr_gains(
    t: Any,
    A_seq: Any,
    B_seq: Any,
    Q: Any,
    R: Any,
    Qf: Any = None,
    *,
    states: Sequence[int | str] | np.ndarray | None = None,
    exclude: Sequence[int | str] | np.ndarray | None = None,
    state_names: Sequence[str] | None = None,
    tol: float | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    method: str = "LSODA",
) -> TVLQRGains:
    """True time-varying LQR from the Riccati differential equation (3.47).

    ``A(t)``, ``B(t)`` are interpolated linearly between the samples, the Riccati
    differential equation is integrated backwards from ``S(t[-1]) = Qf`` with
    :func:`~dde.control.dre.riccati_ode_sampled` (LSODA on a CasADi right-hand
    side; :func:`~dde.control.lqr.riccati_ode` is the same for callables), and
    ``K(t) = R^{-1} B(t)^T S(t)`` (3.48) is returned on the grid. This minimizes
    ``x(t_f)^T Qf x(t_f) + int_{t_0}^{t_f} x^T Q x + u^T R u dt`` for the linearized
    time-varying system (3.31).

    Parameters
    ----------
    t : array_like, shape (n_t,)
    A_seq : array_like, shape (n_t, n, n)
    B_seq : array_like, shape (n_t, n, m)
    Q : array_like
        State weight, full (n x n) or on the designed states.
    R : array_like, shape (m, m)
    Qf : array_like, optional
        Terminal weight (full or designed states). Default: the algebraic Riccati
        solution at the final time if ``(A(t_f), B(t_f))`` is stabilizable; else that
        of its controllable subsystem plus ``Y Y^T Q Y Y^T`` on the uncontrollable
        complement (:attr:`TVLQRGains.terminal` tells which); pass ``Q`` to use ``Q``.
        With the algebraic default, a time-invariant system gives the algebraic gain
        on the whole horizon.
    states, exclude, state_names
        Design on a subset of the states (zero gain on the others), as in
        :func:`frozen_lqr_gains`.
    tol : float, optional
        Staircase tolerance for the default terminal weight.
    rtol, atol, method
        Passed to :func:`~dde.control.dre.riccati_ode_sampled`.

    Returns
    -------
    TVLQRGains

    Notes
    -----
    The differential equation needs neither controllability nor stabilizability: on a
    finite horizon its solution exists for ``Q >= 0``, ``R > 0``, ``Qf >= 0``. An
    uncontrollable but stable mode contributes a bounded block to ``S``; an
    uncontrollable integrator (marginally stable, e.g. a multiplier state) makes its
    block grow linearly towards ``t_0`` (``q (t_f - t)`` for a decoupled integrator
    weighted ``q``); an uncontrollable unstable mode makes it grow exponentially (so
    long horizons overflow; exclude such states). The block of ``S`` on the
    controllable subspace obeys its own Riccati equation and converges to the
    algebraic solution of the controllable subsystem away from ``t_f``; unlike the
    frozen gains, ``K`` may feed back uncontrollable directions (through the cross
    block of ``S``), which is optimal for the linear model but includes the
    multiplier integrators unless they are excluded.
    """
    t, A_seq, B_seq = _check_sequences(t, A_seq, B_seq)
    n_t, n_full, m = B_seq.shape
    keep = _select_states(n_full, states, exclude, state_names)
    Qs = _sub_weight("Q", Q, n_full, keep)
    Qs, R, _ = _check_weights(keep.size, m, Qs, R)
    As_seq = A_seq[:, keep][:, :, keep]
    Bs_seq = B_seq[:, keep]
    if Qf is None:
        Qf_s, terminal = _terminal_weight(As_seq[-1], Bs_seq[-1], Qs, R, tol)
    else:
        Qf_s, terminal = _sub_weight("Qf", Qf, n_full, keep), "given"

    from dde.control.dre import riccati_ode_sampled

    # the right-hand side and its Jacobian are CasADi functions (pipeline/control/dre.py)
    sol = riccati_ode_sampled(t, As_seq, Bs_seq, Qs, R, Qf_s, rtol=rtol, atol=atol,
                              method=method)
    K = np.zeros((n_t, m, n_full))
    K[:, :, keep] = sol.K
    S = np.zeros((n_t, n_full, n_full))
    S[:, keep[:, None], keep[None, :]] = sol.S
    return TVLQRGains(t=t, K=K, S=S, Qf=Qf_s, terminal=terminal, states=keep, nfev=sol.nfev)

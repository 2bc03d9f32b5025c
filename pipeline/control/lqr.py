"""Linear quadratic regulator from the algebraic and the differential Riccati equation.

Thesis Section 3.2.3. For ``x' = A x + B u`` and the cost (3.45)

.. math:: J = \\int x^T Q x + u^T R u \\, dt

the optimal cost is ``x^T S x`` (3.46), ``S`` solves the Riccati equation (3.47)

.. math:: -\\dot S = Q - S B R^{-1} B^T S + S A + A^T S,

the gain is ``K = R^{-1} B^T S`` (3.48) and the optimal feedback ``u = -K x`` (3.49).

* :func:`lqr` solves the *algebraic* equation (``S' = 0``, infinite horizon) with
  :func:`scipy.linalg.solve_continuous_are`.
* :func:`riccati_ode` integrates the *differential* equation backwards in time from a
  terminal condition ``S(t_f)`` (finite horizon; ``A`` and ``B`` may depend on time).

Both accept an optional cross weight ``N`` (cost term ``2 x^T N u``), in which case
``K = R^{-1} (B^T S + N^T)``; the thesis uses ``N = 0``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from dde.errors import SimulationFailure

__all__ = ["LQRResult", "RiccatiSolution", "lqr", "riccati_ode"]

_EPS = np.finfo(float).eps


# ----------------------------------------------------------------------------------------
# validation helpers (shared with controllability.py and tvlqr.py)
# ----------------------------------------------------------------------------------------


def _as_matrix(name: str, X: Any) -> np.ndarray:
    """``X`` as a finite 2-D float array (scalars become 1x1)."""
    arr = np.asarray(X, dtype=float)
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains non-finite entries (nan or inf)")
    return arr


def _check_AB(A: Any, B: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validate a state matrix ``A`` (n x n) and an input matrix ``B`` (n x m).

    A 1-D ``B`` of length n is read as a single input column.
    """
    A = _as_matrix("A", A)
    if A.shape[0] != A.shape[1]:
        raise ValueError(f"A must be square, got shape {A.shape}")
    n = A.shape[0]
    B = np.asarray(B, dtype=float)
    if B.ndim == 1 and B.shape[0] == n:
        B = B.reshape(n, 1)
    B = _as_matrix("B", B)
    if B.shape[0] != n:
        raise ValueError(f"B must have n = {n} rows (A is {n}x{n}), got shape {B.shape}")
    return A, B


def _check_symmetric(name: str, X: np.ndarray, rtol: float = 1e-10) -> np.ndarray:
    """Check ``X`` is symmetric to a relative tolerance and return ``(X + X^T) / 2``."""
    scale = max(float(np.max(np.abs(X), initial=0.0)), np.finfo(float).tiny)
    asym = float(np.max(np.abs(X - X.T), initial=0.0))
    if asym > rtol * scale:
        raise ValueError(
            f"{name} must be symmetric: max |{name} - {name}^T| = {asym:.3g} "
            f"(relative {asym / scale:.3g} > {rtol:g})"
        )
    return 0.5 * (X + X.T)


def _check_definite(name: str, X: np.ndarray, strict: bool) -> None:
    """Check a symmetric ``X`` is positive definite (``strict``) or semidefinite.

    Eigenvalues are compared with ``n * eps * max|eig|`` (semidefinite: ``>= -that``;
    definite: ``> that``).
    """
    if X.size == 0:
        return
    w = np.linalg.eigvalsh(X)
    scale = max(float(np.max(np.abs(w))), np.finfo(float).tiny)
    thr = 10.0 * X.shape[0] * _EPS * scale
    if strict and not w[0] > thr:
        raise ValueError(
            f"{name} must be symmetric positive definite; smallest eigenvalue {w[0]:.3g}"
        )
    if not strict and w[0] < -thr:
        raise ValueError(
            f"{name} must be symmetric positive semidefinite; smallest eigenvalue {w[0]:.3g}"
        )


def _check_weights(
    n: int, m: int, Q: Any, R: Any, N: Any = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Validate LQR weights: ``Q`` (n x n, symmetric PSD), ``R`` (m x m, symmetric PD),
    ``N`` (n x m, optional, with ``[[Q, N], [N^T, R]]`` PSD)."""
    Q = _as_matrix("Q", Q)
    R = _as_matrix("R", R)
    if Q.shape != (n, n):
        raise ValueError(f"Q must be {n}x{n} (n states), got shape {Q.shape}")
    if R.shape != (m, m):
        raise ValueError(f"R must be {m}x{m} (m inputs), got shape {R.shape}")
    Q = _check_symmetric("Q", Q)
    R = _check_symmetric("R", R)
    _check_definite("R", R, strict=True)
    if N is None:
        _check_definite("Q", Q, strict=False)
        return Q, R, None
    N = _as_matrix("N", N)
    if N.shape != (n, m):
        raise ValueError(f"N must be {n}x{m}, got shape {N.shape}")
    _check_definite("[[Q, N], [N^T, R]]", np.block([[Q, N], [N.T, R]]), strict=False)
    return Q, R, N


# ----------------------------------------------------------------------------------------
# algebraic Riccati equation
# ----------------------------------------------------------------------------------------


class LQRResult(NamedTuple):
    """Result of :func:`lqr`; unpacks as ``K, S, E`` (python-control order).

    Attributes
    ----------
    K : ndarray, shape (m, n)
        State-feedback gain, ``u = -K x`` (3.48-3.49).
    S : ndarray, shape (n, n)
        Stabilizing solution of the algebraic Riccati equation (3.47 with ``S' = 0``).
    E : ndarray, shape (n,)
        Closed-loop eigenvalues, eigenvalues of ``A - B K``.
    """

    K: np.ndarray
    S: np.ndarray
    E: np.ndarray


def lqr(A: Any, B: Any, Q: Any, R: Any, N: Any = None) -> LQRResult:
    """Infinite-horizon linear quadratic regulator (thesis 3.44-3.49).

    Solves the algebraic Riccati equation (3.47 with ``S' = 0``)

    ``0 = Q - (S B + N) R^{-1} (B^T S + N^T) + S A + A^T S``

    for its stabilizing solution ``S = S^T >= 0`` and returns the gain
    ``K = R^{-1} (B^T S + N^T)`` (3.48; ``N = 0`` in the thesis) of the optimal feedback
    ``u = -K x`` (3.49).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix (a 1-D array of length n is one input).
    Q : array_like, shape (n, n)
        State weight, symmetric positive semidefinite (3.45).
    R : array_like, shape (m, m)
        Input weight, symmetric positive definite (3.45).
    N : array_like, shape (n, m), optional
        Cross weight of the cost term ``2 x^T N u``.

    Returns
    -------
    LQRResult
        ``(K, S, E)``: gain (m x n), Riccati solution (n x n), closed-loop eigenvalues.

    Raises
    ------
    ValueError
        On wrong shapes, non-symmetric or non-definite weights, or when no stabilizing
        solution exists: ``(A, B)`` not stabilizable (for instance an uncontrollable
        integrator, such as the multiplier states of the thesis' 15-state model), or
        ``(Q, A)`` with unobservable modes on the imaginary axis. Design on the
        controllable subsystem instead (:func:`~dde.control.controllability.
        kalman_decomposition`, thesis 3.38-3.42).

    Notes
    -----
    The weights are symmetrized after the symmetry check (relative tolerance 1e-10).
    The solution is accepted only if every closed-loop eigenvalue has a negative real
    part.
    """
    import scipy.linalg as sla  # lazy: scipy costs 0.3 s of every CLI start

    A, B = _check_AB(A, B)
    n, m = B.shape
    Q, R, N = _check_weights(n, m, Q, R, N)
    if n == 0:
        return LQRResult(np.zeros((m, 0)), np.zeros((0, 0)), np.zeros(0, dtype=complex))
    hint = (
        "(A, B) is probably not stabilizable (an uncontrollable mode with Re >= 0, "
        "e.g. an uncontrollable integrator) or (Q, A) has an unobservable mode on the "
        "imaginary axis; design on the controllable subsystem (kalman_decomposition)"
    )
    try:
        S = sla.solve_continuous_are(A, B, Q, R, s=N)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(
            f"algebraic Riccati equation has no stabilizing solution: {hint} [scipy: {exc}]"
        ) from exc
    S = 0.5 * (S + S.T)
    K = _gain(B, R, S, N)
    E = np.linalg.eigvals(A - B @ K)
    scale = max(1.0, float(np.max(np.abs(E), initial=0.0)))
    if not np.all(np.isfinite(S)) or np.max(E.real) >= -1e3 * _EPS * scale:
        raise ValueError(
            f"algebraic Riccati solution is not stabilizing (max Re eig(A - BK) = "
            f"{np.max(E.real):.3g}): {hint}"
        )
    return LQRResult(K, S, E)


def _gain(B: np.ndarray, R: np.ndarray, S: np.ndarray, N: np.ndarray | None) -> np.ndarray:
    """``K = R^{-1} (B^T S + N^T)`` (3.48) by a Cholesky solve."""
    import scipy.linalg as sla  # lazy: scipy costs 0.3 s of every CLI start

    rhs = B.T @ S if N is None else B.T @ S + N.T
    return sla.cho_solve(sla.cho_factor(R), rhs)


# ----------------------------------------------------------------------------------------
# differential Riccati equation
# ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RiccatiSolution:
    """Solution of the Riccati differential equation (3.47) on a time grid.

    Attributes
    ----------
    t : ndarray, shape (n_t,)
        The (increasing) time grid.
    S : ndarray, shape (n_t, n, n)
        Symmetric cost-to-go matrices ``S(t_k)``; ``S[-1]`` is the terminal condition.
    K : ndarray, shape (n_t, m, n)
        Gains ``K(t_k) = R^{-1} (B(t_k)^T S(t_k) + N^T)`` (3.48).
    nfev : int
        Right-hand-side evaluations used by the integrator.
    """

    t: np.ndarray
    S: np.ndarray
    K: np.ndarray
    nfev: int


def _unpack_sym(v: np.ndarray, n: int, iu: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Symmetric matrix from its upper triangle ``v = S[triu_indices(n)]``."""
    S = np.zeros((n, n))
    S[iu] = v
    return S + np.triu(S, 1).T


def _riccati_residual(
    S: np.ndarray,
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    K: np.ndarray,
    N: np.ndarray | None,
) -> np.ndarray:
    """``F(S) = Q + S A + A^T S - (S B + N) K`` with ``K = R^{-1}(B^T S + N^T)``;
    the Riccati equation (3.47) reads ``-S' = F(S)``."""
    SB_N = S @ B if N is None else S @ B + N
    return Q + S @ A + A.T @ S - SB_N @ K


def _riccati_jacobian(L: np.ndarray) -> np.ndarray:
    """Jacobian of ``F`` (see :func:`_riccati_residual`) in upper-triangle coordinates.

    ``F(S + dS) - F(S) = dS L + L^T dS + O(dS^2)`` with ``L = A - B K``; row and column
    ``p`` stand for the entry ``triu_indices(n)[p]``, an off-diagonal unknown moving
    both ``S_ij`` and ``S_ji``.
    """
    n = L.shape[0]
    iu = np.triu_indices(n)
    off = iu[0] != iu[1]
    eye = np.eye(n)
    # J4[a, b, i, j] = dF_ab / dS_ij for independent entries
    J4 = np.einsum("ai,jb->abij", eye, L) + np.einsum("ia,jb->abij", L, eye)
    rows = J4[iu[0], iu[1]]
    J = rows[:, iu[0], iu[1]]
    J[:, off] += rows[:, iu[1][off], iu[0][off]]
    return J


def _as_function(name: str, X: Any) -> Callable[[float], np.ndarray]:
    """Wrap a constant matrix as a function of time (callables pass through)."""
    if callable(X):
        return X
    arr = _as_matrix(name, X)
    return lambda _t: arr


def riccati_ode(
    A: Any,
    B: Any,
    Q: Any,
    R: Any,
    t_grid: Any,
    S_final: Any,
    *,
    N: Any = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    method: str = "LSODA",
) -> RiccatiSolution:
    """Integrate the Riccati differential equation (3.47) backwards in time.

    Solves ``-S'(t) = Q - (S B + N) R^{-1} (B^T S + N^T) + S A + A^T S`` on
    ``[t_grid[0], t_grid[-1]]`` from ``S(t_grid[-1]) = S_final`` towards ``t_grid[0]``,
    and returns ``S`` and the gains ``K(t) = R^{-1} (B(t)^T S(t) + N^T)`` (3.48) on the
    grid. This is the finite-horizon (true time-varying) LQR of the cost
    ``x(t_f)^T S_final x(t_f) + int x^T Q x + u^T R u dt``.

    Parameters
    ----------
    A, B : array_like or callable
        Constant matrices (n x n, n x m) or functions of time ``A(t)``, ``B(t)``
        returning them (time-varying system, thesis 3.31).
    Q : array_like, shape (n, n)
        State weight, symmetric positive semidefinite.
    R : array_like, shape (m, m)
        Input weight, symmetric positive definite.
    t_grid : array_like, shape (n_t,)
        Strictly increasing output times; the horizon is ``[t_grid[0], t_grid[-1]]``.
    S_final : array_like, shape (n, n)
        Terminal condition ``S(t_grid[-1])``, symmetric positive semidefinite.
    N : array_like, shape (n, m), optional
        Constant cross weight (cost term ``2 x^T N u``).
    rtol, atol : float
        Tolerances of :func:`scipy.integrate.solve_ivp` on the entries of ``S``.
    method : str
        :func:`~scipy.integrate.solve_ivp` method; the implicit ones (``"LSODA"``,
        ``"BDF"``, ``"Radau"``) get the exact Jacobian of the right-hand side, the map
        ``dS -> -(dS A_cl + A_cl^T dS)`` with ``A_cl = A - B K``.

    Returns
    -------
    RiccatiSolution
        ``t``, ``S`` (n_t, n, n), ``K`` (n_t, m, n), ``nfev``.

    Raises
    ------
    ValueError
        On invalid shapes or weights, or a grid that is not strictly increasing.
    SimulationFailure
        If the integrator fails.

    Notes
    -----
    Only the upper triangle of ``S`` (``n (n + 1) / 2`` unknowns) is integrated, so the
    solution is symmetric by construction. With ``Q >= 0``, ``R > 0`` and
    ``S_final >= 0`` the solution exists on every finite horizon (no finite escape time
    backwards), even when ``(A, B)`` is not stabilizable: an uncontrollable integrator
    weighted by ``q`` makes its entry of ``S`` grow linearly, ``q (t_f - t)``; an
    uncontrollable unstable mode makes it grow exponentially.
    """
    import scipy.linalg as sla  # lazy: scipy costs 0.3 s of every CLI start
    from scipy.integrate import solve_ivp

    A_fn = _as_function("A", A)
    B_fn = _as_function("B", B)
    t_grid = np.asarray(t_grid, dtype=float)
    if t_grid.ndim != 1 or t_grid.size < 1:
        raise ValueError(f"t_grid must be a non-empty 1-D array, got shape {t_grid.shape}")
    if not np.all(np.isfinite(t_grid)) or np.any(np.diff(t_grid) <= 0):
        raise ValueError("t_grid must be finite and strictly increasing")
    _, B_f = _check_AB(A_fn(t_grid[-1]), B_fn(t_grid[-1]))
    n, m = B_f.shape
    Q, R, N = _check_weights(n, m, Q, R, N)
    S_final = _as_matrix("S_final", S_final)
    if S_final.shape != (n, n):
        raise ValueError(f"S_final must be {n}x{n}, got shape {S_final.shape}")
    S_final = _check_symmetric("S_final", S_final)
    _check_definite("S_final", S_final, strict=False)

    iu = np.triu_indices(n)
    R_cho = sla.cho_factor(R)

    def unpack(v: np.ndarray) -> np.ndarray:
        return _unpack_sym(v, n, iu)

    def gain(t: float, S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Bt = np.asarray(B_fn(t), dtype=float).reshape(n, m)
        rhs = Bt.T @ S if N is None else Bt.T @ S + N.T
        return sla.cho_solve(R_cho, rhs), Bt

    def rhs(t: float, v: np.ndarray) -> np.ndarray:
        S = unpack(v)
        At = np.asarray(A_fn(t), dtype=float).reshape(n, n)
        K, Bt = gain(t, S)
        return -_riccati_residual(S, At, Bt, Q, K, N)[iu]

    def jac(t: float, v: np.ndarray) -> np.ndarray:
        S = unpack(v)
        At = np.asarray(A_fn(t), dtype=float).reshape(n, n)
        K, Bt = gain(t, S)
        return -_riccati_jacobian(At - Bt @ K)

    t0, tf = float(t_grid[0]), float(t_grid[-1])
    nfev = 0
    if t_grid.size == 1:
        V = S_final[iu][None, :]
    else:
        kwargs = {"jac": jac} if method in ("LSODA", "BDF", "Radau") else {}
        sol = solve_ivp(
            rhs,
            (tf, t0),
            S_final[iu],
            method=method,
            t_eval=t_grid[::-1],
            rtol=rtol,
            atol=atol,
            **kwargs,
        )
        if sol.status != 0 or sol.y.shape[1] != t_grid.size:
            raise SimulationFailure(
                f"Riccati differential equation failed: {sol.message}",
                {"t_reached": float(sol.t[-1]) if sol.t.size else tf, "method": method},
            )
        nfev = int(sol.nfev)
        V = sol.y.T[::-1]
    S = np.stack([unpack(v) for v in V])
    S[-1] = S_final  # exactly the terminal condition
    K = np.stack([gain(tk, Sk)[0] for tk, Sk in zip(t_grid, S, strict=True)])
    return RiccatiSolution(t=t_grid.copy(), S=S, K=K, nfev=nfev)

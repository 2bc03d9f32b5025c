"""The Riccati differential equation (3.47) on sampled ``A(t)``, ``B(t)`` with a CasADi
right-hand side and Jacobian: the same LSODA integration as
:func:`dde.control.lqr.riccati_ode`, without Python arithmetic in the loop.

The unknowns are the ``n (n + 1) / 2`` entries of the upper triangle of ``S``
(symmetric by construction). ``A`` and ``B`` are interpolated linearly between the
samples exactly as :func:`dde.control.tvlqr._interp` does; the right-hand side

.. math:: \\dot S = -(Q - S B R^{-1} B^T S + S A + A^T S)

and its Jacobian (the map ``dS -> -(dS L + L^T dS)``, ``L = A - B K``) are CasADi SX
functions evaluated through zero-copy buffers. scipy's LSODA integrates it backwards
from ``S(t_f)`` once over the whole horizon; results agree with the numpy right-hand
side to round-off (the operations are grouped differently), at 10-20 times less cost
per evaluation (fig-5.19-riccati: 19,837 evaluations, 0.8 ms each in numpy).
"""

from __future__ import annotations

import bisect

import numpy as np

from dde.control.lqr import RiccatiSolution
from dde.errors import SimulationFailure


def _triangle_maps(n: int) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """``vec(S) = P v`` and ``v = U vec(S)`` (column-major vec, ``v`` the upper
    triangle in :func:`numpy.triu_indices` order)."""
    iu = np.triu_indices(n)
    nv = iu[0].size
    P = np.zeros((n * n, nv))
    U = np.zeros((nv, n * n))
    for p, (i, j) in enumerate(zip(*iu, strict=True)):
        P[i + j * n, p] = 1.0
        P[j + i * n, p] = 1.0
        U[p, i + j * n] = 1.0
    return P, U, iu


class _Buffered:
    """A CasADi function called on numpy arrays through its zero-copy buffer."""

    def __init__(self, f, n_out: int):
        self.buffer, self.trigger = f.buffer()
        self.out = np.zeros(n_out)
        self.buffer.set_res(0, memoryview(self.out))
        self.args: list[np.ndarray] = []

    def __call__(self, *args: np.ndarray) -> np.ndarray:
        self.args = [np.ascontiguousarray(a, dtype=float) for a in args]  # kept alive
        for k, a in enumerate(self.args):
            self.buffer.set_arg(k, memoryview(a))
        self.trigger()
        return self.out.copy()


def riccati_functions(n: int, m: int, Q: np.ndarray, R: np.ndarray):
    """CasADi ``rhs(v, vec A, vec B)`` (forward time: ``-F(S)``) and its Jacobian in
    ``v`` (dense, column-major), for ``n`` states and ``m`` inputs."""
    import casadi as ca

    P, U, _ = _triangle_maps(n)
    nv = P.shape[1]
    v = ca.SX.sym("v", nv)
    a = ca.SX.sym("a", n * n)
    b = ca.SX.sym("b", n * m)
    S = ca.reshape(ca.mtimes(ca.DM(P), v), n, n)
    A = ca.reshape(a, n, n)
    B = ca.reshape(b, n, m)
    K = ca.solve(ca.DM(R), ca.mtimes(B.T, S))  # (3.48)
    F = ca.DM(Q) + ca.mtimes(S, A) + ca.mtimes(A.T, S) - ca.mtimes(ca.mtimes(S, B), K)
    rhs = -ca.mtimes(ca.DM(U), ca.vec(F))
    f = ca.Function("dre_rhs", [v, a, b], [rhs])
    jac = ca.Function("dre_jac", [v, a, b], [ca.densify(ca.jacobian(rhs, v))])
    return _Buffered(f, nv), _Buffered(jac, nv * nv)


def riccati_ode_sampled(t: np.ndarray, A_seq: np.ndarray, B_seq: np.ndarray, Q: np.ndarray,
                        R: np.ndarray, S_final: np.ndarray, *, rtol: float = 1e-8,
                        atol: float = 1e-10, method: str = "LSODA") -> RiccatiSolution:
    """``S(t_k)`` and ``K(t_k) = R^{-1} B(t_k)^T S(t_k)`` (3.48) on the grid ``t`` for
    the samples ``A_seq`` (n_t, n, n), ``B_seq`` (n_t, n, m), weights ``Q`` (n, n) and
    ``R`` (m, m), terminal ``S(t[-1]) = S_final``. Inputs are checked by the caller
    (:func:`dde.control.tvlqr.riccati_tvlqr_gains`)."""
    from scipy.integrate import solve_ivp

    t = np.asarray(t, float)
    n_t, n, m = B_seq.shape
    _, _, iu = _triangle_maps(n)
    nv = iu[0].size
    grid = t.tolist()
    a_vec = np.stack([x.flatten(order="F") for x in A_seq])
    b_vec = np.stack([x.flatten(order="F") for x in B_seq])

    def sample(tt: float) -> tuple[np.ndarray, np.ndarray]:
        """``A(t)``, ``B(t)`` as :func:`dde.control.tvlqr._interp` (clamped)."""
        if n_t == 1:
            return a_vec[0], b_vec[0]
        tc = min(max(tt, grid[0]), grid[-1])
        i = min(max(bisect.bisect_right(grid, tc) - 1, 0), n_t - 2)
        w = (tc - grid[i]) / (grid[i + 1] - grid[i])
        return (1.0 - w) * a_vec[i] + w * a_vec[i + 1], (1.0 - w) * b_vec[i] + w * b_vec[i + 1]

    f_rhs, f_jac = riccati_functions(n, m, Q, R)

    def rhs(tt: float, v: np.ndarray) -> np.ndarray:
        return f_rhs(v, *sample(tt))

    def jac(tt: float, v: np.ndarray) -> np.ndarray:
        return f_jac(v, *sample(tt)).reshape(nv, nv, order="F")

    nfev = 0
    if n_t == 1:
        V = S_final[iu][None, :]
    else:
        kwargs = {"jac": jac} if method in ("LSODA", "BDF", "Radau") else {}
        sol = solve_ivp(rhs, (grid[-1], grid[0]), S_final[iu], method=method,
                        t_eval=t[::-1], rtol=rtol, atol=atol, **kwargs)
        if sol.status != 0 or sol.y.shape[1] != n_t:
            raise SimulationFailure(
                f"Riccati differential equation failed: {sol.message}",
                {"t_reached": float(sol.t[-1]) if sol.t.size else grid[-1], "method": method})
        nfev = int(sol.nfev)
        V = sol.y.T[::-1]
    S = np.zeros((n_t, n, n))
    S[:, iu[0], iu[1]] = V
    S = S + np.triu(S, 1).transpose(0, 2, 1)
    S[-1] = S_final  # exactly the terminal condition
    K = np.stack([np.linalg.solve(R, Bk.T @ Sk) for Bk, Sk in zip(B_seq, S, strict=True)])
    return RiccatiSolution(t=t.copy(), S=S, K=K, nfev=nfev)

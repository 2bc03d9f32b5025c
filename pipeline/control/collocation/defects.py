"""The error estimate of mesh refinement: each interval of an optimum integrated by
CVODES from its mesh state (:func:`interval_defects`), and those defects carried to the
terminal targets by the adjoint of the linearized collocation
(:func:`propagated_defects`)."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from dde.control.collocation.blocks import _copies, _dm, _functions, _Layout
from dde.control.collocation.problem import Problem, Signal, Solution


# --------------------------------------------------------------------------- error estimate
def interval_defects(problem: Problem, sol: Solution, rtol: float = 1e-9,
                     atol: float = 1e-11) -> np.ndarray:
    """The local error of each mesh interval, (N, nx): the state at the interval's end
    when the ODE (``problem.ode``) is integrated by CVODES from the optimum's mesh state
    at its start with the optimum's signals, minus the optimum's next mesh state. This is
    what the replay (one integration over the whole horizon) accumulates, interval by
    interval, before the dynamics propagate it."""
    pb = problem
    if pb.ode is None:
        raise ValueError("interval_defects integrates Problem.ode")
    N, nx, nc = len(sol.breaks) - 1, pb.nx, pb.ncoef
    s = ca.SX.sym("s")
    x = ca.SX.sym("x", nx)
    c, t0, h = ca.SX.sym("c", nc), ca.SX.sym("t0"), ca.SX.sym("h")
    rhs = h * pb.ode(t0 + s * h, x, c, t0, h, ca.DM(pb.p))
    F = ca.integrator("defect", "cvodes", {"x": x, "p": ca.vertcat(c, t0, h), "t": s,
                                           "ode": rhs}, 0.0, 1.0,
                      {"reltol": rtol, "abstol": atol, "max_num_steps": 100000})
    coef = np.hstack([sol.coefficients[sig.name] for sig in pb.signals]) if nc \
        else np.zeros((N, 0))
    P = np.vstack([coef.T, sol.breaks[:-1], np.diff(sol.breaks)])
    end = np.array(F.map(N)(x0=_dm(sol.states[:-1].T), p=_dm(P))["xf"], float).T
    return end - sol.states[1:]


def _solution_vector(sol: Solution, lay: _Layout, signals: list[Signal]) -> np.ndarray:
    """The NLP's variable vector of an optimum (the layout of a fixed-T problem)."""
    x = np.zeros(lay.size)
    coef = np.hstack([sol.coefficients[s.name] for s in signals]) if lay.nc \
        else np.zeros((lay.N, 0))
    x[lay.X(0)] = sol.states[0]
    for k in range(lay.N):
        x[lay.C(k)] = coef[k]
        x[lay.Xc(k)] = sol.coll_states[k, 1:].ravel()
        if lay.nz:
            x[lay.Z(k)] = sol.algebraic[k].ravel()
        x[lay.X(k + 1)] = sol.states[k + 1]
    return x


def propagated_defects(problem: Problem, sol: Solution, defects: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """How the local defects (:func:`interval_defects`) reach the terminal constraints:
    (predicted miss (m,), contributions (N, m)), to first order.

    The signals are held (the replay's table); the collocation equations of every
    interval, linearized at the optimum, carry a defect δ_k of interval k's end state to
    the final state, and the terminal rows' Jacobian G takes it to the targets: one sparse
    LU of the linearized collocation system and one adjoint solve per target give each
    interval's share w_kᵀ δ_k. Their sum predicts the replay's miss (which the caller
    compares with it)."""
    import scipy.sparse as sps
    from scipy.sparse.linalg import splu

    pb = dataclasses.replace(problem, free_time=False, t_final=float(sol.t_final))
    deg, scheme = sol.degree, sol.scheme
    N, nx, nz, nc = len(sol.breaks) - 1, pb.nx, pb.n_algebraic, pb.ncoef
    lay = _Layout(N, nx, nz, nc, deg, False)
    fns = _functions(pb, deg, scheme)
    f = fns["interval"]
    b = _copies(pb, fns, lay, (sol.breaks - sol.breaks[0]) / (sol.breaks[-1] - sol.breaks[0]),
                deg, scheme, sol.groups)[0]
    x = _solution_vector(sol, lay, pb.signals)
    J = f.jac.map(N)(_dm(x[b.idx]), _dm(b.q))
    vals = np.array(J.nonzeros(), float)
    nnz = len(f.jac_rows)
    k = np.repeat(np.arange(N), nnz)
    lr, lc = np.tile(f.jac_rows, N), np.tile(f.jac_cols, N)
    # the square system: per interval its dynamics and continuity rows, and its unknowns
    # X_c, Z, X_k+1 (X_k is the previous interval's X_k+1; X_0 is given)
    eq_rows = np.flatnonzero(np.isin(f.row_kind, ["dyn", "cont"]))
    row_of = np.full(len(f.row_kind), -1)
    row_of[eq_rows] = np.arange(len(eq_rows))
    unk = np.flatnonzero(np.isin(f.col_kind, ["Xc", "Z", "Xn"]))
    col_of = np.full(len(f.col_kind), -1)
    col_of[unk] = np.arange(len(unk))
    n_eq, n_unk = len(eq_rows), len(unk)
    xk = np.flatnonzero(f.col_kind == "Xk")
    xn = np.flatnonzero(f.col_kind == "Xn")
    gcol = np.where(col_of[lc] >= 0, k * n_unk + col_of[lc], -1)
    # X_k (k ≥ 1) is interval k − 1's X_n
    is_xk = f.col_kind[lc] == "Xk"
    pos = np.searchsorted(xk, lc[is_xk])
    gcol[is_xk] = np.where(k[is_xk] > 0, (k[is_xk] - 1) * n_unk + col_of[xn[pos]], -1)
    grow = np.where(row_of[lr] >= 0, k * n_eq + row_of[lr], -1)
    keep = (grow >= 0) & (gcol >= 0)
    A = sps.csc_matrix((vals[keep], (grow[keep], gcol[keep])), shape=(N * n_eq, N * n_unk))
    lu = splu(A)
    cont = np.flatnonzero(f.row_kind[eq_rows] == "cont")  # within one interval's rows
    rhs = np.zeros(N * n_eq)
    for kk in range(N):
        rhs[kk * n_eq + cont] = -defects[kk]
    XN = (N - 1) * n_unk + col_of[xn]
    if pb.terminal is not None:
        X, T = ca.SX.sym("X", nx), ca.SX.sym("T")
        G = np.array(ca.Function("G", [X, T], [ca.jacobian(pb.terminal(X, T), X)])(
            sol.states[-1], sol.t_final), float)
    else:
        G = np.eye(nx)
    adj = np.zeros((N * n_unk, G.shape[0]))
    adj[XN, :] = G.T
    W = lu.solve(adj, trans="T")
    contrib = np.stack([(W[kk * n_eq + cont, :] * (-defects[kk])[:, None]).sum(axis=0)
                        for kk in range(N)])
    return contrib.sum(axis=0), contrib

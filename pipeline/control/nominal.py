"""Equilibrium (nominal) trajectories: states, inputs and multipliers (3.54–3.55).

Given the coordinates q̄(t) and their derivatives along a reference, the inputs
and multipliers follow from the dynamics: [B_u  Aᵀ] [ū; λ̄] = M q̈̄ + bias, solved
by least squares at every time (the residual says whether the reference is
dynamically feasible). For ``lambda_dot`` the multiplier states are λ̄ = ∫ λ̇̄ dt.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from dde.mechanics.formulations.base import FirstOrderSystem


@dataclass
class Nominal:
    t: np.ndarray
    X: np.ndarray  # (n, nx) nominal states
    U: np.ndarray  # (n, nu) nominal inputs
    multipliers: np.ndarray  # (n, m) constraint multipliers (λ̇ for lambda_dot)
    residual: np.ndarray  # (n,) dynamic residual of the least-squares solve
    constraint_residual: np.ndarray  # (n,) max |H|, |N| along the nominal


def nominal_from_coordinates(
    fos: FirstOrderSystem, t: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
    p: np.ndarray,
) -> Nominal:
    eom = fos.eom
    s = eom.system
    G = ca.horzcat(eom.Bu, eom.A.T) if eom.n_multipliers else ca.SX(eom.Bu)
    qdd_sym = ca.SX.sym("qdd", s.n)
    f = ca.Function("nominal", [s.q, s.qd, qdd_sym, s.p],
                    [G, eom.M @ qdd_sym + eom.bias, ca.vertcat(eom.H, eom.N)])
    n = len(t)
    fm = f.map(n)
    p_sys = fos.system_vector(p)
    Gs, bs, cs = fm(q.T, qd.T, qdd.T, p_sys)
    Gs = np.array(Gs).reshape(s.n, n, -1).transpose(1, 0, 2)
    bs = np.array(bs).T
    nu = fos.nu
    U = np.zeros((n, nu))
    L = np.zeros((n, eom.n_multipliers))
    res = np.zeros(n)
    for k in range(n):
        sol, *_ = np.linalg.lstsq(Gs[k], bs[k], rcond=None)
        U[k], L[k] = sol[:nu], sol[nu:]
        res[k] = np.linalg.norm(Gs[k] @ sol - bs[k])
    X = np.hstack([q, qd])
    if fos.formulation == "lambda_dot":
        lam = np.vstack([np.zeros(eom.n_multipliers),
                         np.cumsum(0.5 * (L[1:] + L[:-1]) * np.diff(t)[:, None], axis=0)])
        X = np.hstack([X, lam])
    c = np.array(cs)
    return Nominal(t, X, U, L, res, np.max(np.abs(c), axis=0) if c.size else np.zeros(n))


def nominal_along_reference(fos, entry, ref, p: np.ndarray, params: dict) -> Nominal:
    """Complete the coordinates with the model's ``nominal_coordinates`` and solve."""
    if entry.nominal_coordinates is None:
        raise ValueError(f"model {entry.name} cannot follow a planar reference")
    q, qd, qdd = entry.nominal_coordinates(ref, params)
    names = fos.eom.system.coordinate_names
    stack = lambda d: np.stack([np.asarray(d[c], float) for c in names], axis=1)  # noqa: E731
    return nominal_from_coordinates(fos, ref.t, stack(q), stack(qd), stack(qdd), p)

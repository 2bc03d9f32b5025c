"""Consistent initial states: given q and q̇ projected onto the constraints."""

from __future__ import annotations

import casadi as ca
import numpy as np

from pipeline.errors import SimulationFailure
from pipeline.mechanics.formulations.base import FirstOrderSystem


def project_initial(
    fos: FirstOrderSystem,
    q0: np.ndarray,
    qd0: np.ndarray,
    p_sys: np.ndarray,
    tol: float = 1e-13,
    max_iter: int = 50,
) -> tuple[np.ndarray, np.ndarray]:
    """Least-norm corrections so that H(q) = 0, Ḣ = 0 and N(q, q̇) = 0.

    Gauss–Newton on the position constraints, then on the velocity constraints
    [A_H q̇; N(q, q̇)] = 0 with q fixed (N may be nonlinear in q̇).
    """
    eom, s = fos.eom, fos.eom.system
    q, qd = np.array(q0, float), np.array(qd0, float)
    if eom.H.numel():
        fH = ca.Function("H", [s.q, s.p], [eom.H, eom.A_H])
        for _ in range(max_iter):
            h, J = (np.array(v, float) for v in fH(q, p_sys))
            h = h.ravel()
            if np.max(np.abs(h)) < tol:
                break
            q = q - np.linalg.lstsq(J, h, rcond=None)[0]
        else:
            raise SimulationFailure(
                "initial position is not consistent with the holonomic constraints",
                {"H": h.tolist(), "q": q.tolist()},
            )
    cv = ca.vertcat(eom.H_dot, eom.N)
    if cv.numel():
        fV = ca.Function("V", [s.q, s.qd, s.p], [cv, ca.jacobian(cv, s.qd)])
        for _ in range(max_iter):
            c, J = (np.array(v, float) for v in fV(q, qd, p_sys))
            c = c.ravel()
            if np.max(np.abs(c)) < tol:
                break
            qd = qd - np.linalg.lstsq(J, c, rcond=None)[0]
        else:
            raise SimulationFailure(
                "initial velocity is not consistent with the constraints",
                {"residual": c.tolist(), "qd": qd.tolist()},
            )
    return q, qd


def initial_state(
    fos: FirstOrderSystem,
    q0: np.ndarray,
    qd0: np.ndarray,
    p_sys: np.ndarray,
    extra: np.ndarray | None = None,
    consistent: bool = True,
) -> np.ndarray:
    """Full first-order state x0 (multiplier states λ(0) or ν(0) from ``extra``, else 0)."""
    if consistent:
        q0, qd0 = project_initial(fos, q0, qd0, p_sys)
    n_extra = fos.nx - 2 * fos.nq
    tail = np.zeros(n_extra) if extra is None else np.asarray(extra, float)
    if tail.size != n_extra:
        raise ValueError(f"expected {n_extra} extra initial values, got {tail.size}")
    return np.concatenate([q0, qd0, tail])

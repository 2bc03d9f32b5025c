"""Consistent initial states: given q and q̇ projected onto the constraints."""

from __future__ import annotations

import casadi as ca
import numpy as np

from dde.errors import SimulationFailure
from dde.mechanics.formulations.base import FirstOrderSystem


def project_initial(
    fos: FirstOrderSystem,
    q0: np.ndarray,
    qd0: np.ndarray,
    p_sys: np.ndarray,
    tol: float = 1e-13,
    max_iter: int = 50,
    label: str = "initial",
) -> tuple[np.ndarray, np.ndarray]:
    """Least-norm corrections so that H(q) = 0, Ḣ = 0 and N(q, q̇) = 0.

    Gauss–Newton on the position constraints, then on the velocity constraints
    [A_H q̇; N(q, q̇)] = 0 with q fixed (N may be nonlinear in q̇).

    Every failure is a :class:`SimulationFailure` with the residual and the
    iterate: no convergence, a residual or Jacobian that is not finite (an
    overflowing state, a singular model), and numpy's ``LinAlgError`` from the
    least squares. ``label`` names the state in the messages ("initial", "disturbed").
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
            q = q - _gauss_newton_step(J, h, f"{label} position", "holonomic constraints",
                                       {"H": h.tolist(), "q": q.tolist()})
        else:
            raise SimulationFailure(
                f"{label} position is not consistent with the holonomic constraints",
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
            qd = qd - _gauss_newton_step(J, c, f"{label} velocity", "constraints",
                                         {"residual": c.tolist(), "qd": qd.tolist()})
        else:
            raise SimulationFailure(
                f"{label} velocity is not consistent with the constraints",
                {"residual": c.tolist(), "qd": qd.tolist()},
            )
    return q, qd


def _gauss_newton_step(J: np.ndarray, r: np.ndarray, what: str, constraints: str,
                       diagnostics: dict) -> np.ndarray:
    """The least-norm step J⁺ r, or a SimulationFailure naming why there is none."""
    if not (np.isfinite(r).all() and np.isfinite(J).all()):
        bad = "residual" if not np.isfinite(r).all() else "Jacobian"
        raise SimulationFailure(
            f"{what} is not consistent with the {constraints}: the constraint "
            f"{bad} is not finite (overflowing or singular state)", diagnostics)
    try:
        step = np.linalg.lstsq(J, r, rcond=None)[0]
    except np.linalg.LinAlgError as exc:
        raise SimulationFailure(
            f"{what} is not consistent with the {constraints}: least squares "
            f"failed (LinAlgError: {exc})", diagnostics) from None
    if not np.isfinite(step).all():
        raise SimulationFailure(
            f"{what} is not consistent with the {constraints}: the Gauss–Newton "
            "step overflows", diagnostics)
    return step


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

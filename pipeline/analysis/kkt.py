"""The constrained system at a state: is its KKT matrix [M −Aᵀ; A 0] invertible there?

Every formulation solves that matrix for q̈ and λ (mechanics/formulations/base.py,
``solve_accelerations``). Where it is singular the right-hand side is NaN or infinite,
and an integrator may retry smaller and smaller steps for a long time before it gives up
(a pendulum with its rod declared twice: CVODES never stopped). :func:`preflight` checks
it once at the initial state of a run of a model file (run/assemble, for the entries
that set ``kkt_preflight``: dde's Python models keep their integrators' own failure
paths), before anything is integrated or written, and says why it is singular (exit 3,
:class:`SimulationFailure`):

* A has dependent rows: two constraints say the same thing (a constraint declared twice,
  or a multiple of another), or a constraint's gradient vanishes there (the pendulum's
  rod at the pivot);
* M is singular on the motions the constraints allow: a coordinate (a direction) with
  no inertia that no constraint fixes.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from dde.errors import SimulationFailure

RANK_RTOL = 1e-12  # singular values below this × the largest count as zero
_FUNCTIONS: dict[int, tuple[object, ca.Function]] = {}


def _kkt_function(eom) -> ca.Function:
    key = id(eom)
    if key not in _FUNCTIONS or _FUNCTIONS[key][0] is not eom:
        s = eom.system
        _FUNCTIONS[key] = (eom, ca.Function("kkt_parts", [s.q, s.qd, s.p], [eom.M, eom.A]))
    return _FUNCTIONS[key][1]


def _rank(a: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    if a.size == 0:
        return 0, np.zeros(0), np.zeros((a.shape[0], a.shape[0]))
    u, sv, vt = np.linalg.svd(a)
    top = sv.max() if sv.size else 0.0
    return int(np.sum(sv > RANK_RTOL * max(top, 1e-300))) if top > 0 else 0, sv, u


def diagnose(eom, q: np.ndarray, qd: np.ndarray, p_sys: np.ndarray) -> str | None:
    """None when [M −Aᵀ; A 0] at (q, q̇) is invertible, else why it is not."""
    s = eom.system
    M, A = (np.array(v, float) for v in _kkt_function(eom)(q, qd, p_sys))
    n, m = M.shape[0], A.shape[0]
    if not (np.isfinite(M).all() and np.isfinite(A).all()):
        return "the mass matrix or the constraint matrix is not finite there"
    names = ([c.name for c in s.nonholonomic] + [c.name for c in s.holonomic])
    if m:
        r, sv, u = _rank(A)
        if r < m:
            # a left null vector of A: the combination of constraint rows that vanishes
            w = u[:, -1] if u.size else np.zeros(m)
            involved = [names[i] for i in np.argsort(-np.abs(w)) if abs(w[i]) > 0.1 *
                        np.abs(w).max()] if np.abs(w).max() > 0 else names
            zero = [names[i] for i in range(m) if np.abs(A[i]).max() <= RANK_RTOL * max(
                np.abs(A).max(), 1e-300)]
            if zero:
                return (f"the constraint matrix A has rank {r} < {m} constraints: the "
                        f"gradient of {', '.join(zero)} vanishes there (the constraint is "
                        "degenerate at this state: move the initial state)")
            return (f"the constraint matrix A has rank {r} < {m} constraints: "
                    f"{', '.join(involved)} are dependent there (one says what the others "
                    "say: remove one)")
        # the motions the constraints allow: the null space of A
        _, _, vt = np.linalg.svd(A)
        Z = vt[r:].T
    else:
        Z = np.eye(n)
    if Z.shape[1] == 0:
        return None
    Mz = Z.T @ M @ Z
    rz, sz, uz = _rank(Mz)
    if rz < Z.shape[1]:
        d = Z @ uz[:, -1]
        coords = [s.coordinate_names[i] for i in np.argsort(-np.abs(d))
                  if abs(d[i]) > 0.1 * np.abs(d).max()]
        return (f"the mass matrix is singular on the motions the constraints allow (rank "
                f"{rz} < {Z.shape[1]}): no inertia along {', '.join(coords)} (give it a mass "
                "or a kinetic term, or a constraint that fixes it)")
    return None


def preflight(fos, q0: dict, qd0: dict, params: dict, consistent: bool = True) -> None:
    """:class:`SimulationFailure` (exit 3) when the KKT matrix of ``fos`` is singular at
    the run's initial state. Checked at the state as given (one evaluation: every run pays
    microseconds); only when singular there, again at the state projected onto the
    constraints as the run will project it (an inconsistent start is not a singular
    system; a state that cannot be projected is left to the run, which reports it)."""
    s = fos.eom.system
    q = np.array([float(q0.get(c, 0.0)) for c in s.coordinate_names])
    qd = np.array([float(qd0.get(c, 0.0)) for c in s.coordinate_names])
    p_sys = np.array([float(params[n]) for n in s.parameter_names])
    why = diagnose(fos.eom, q, qd, p_sys)
    if why is None:
        return
    if consistent:
        from dde.simulate.initial import project_initial

        try:
            q, qd = project_initial(fos, q, qd, p_sys)
        except SimulationFailure:
            return
        why = diagnose(fos.eom, q, qd, p_sys)
    if why is not None:
        raise SimulationFailure(
            f"the KKT matrix [M −Aᵀ; A 0] of {s.name} is singular at the initial state: {why}",
            {"stage": "initial state (before integrating: nothing written)",
             "q": dict(zip(s.coordinate_names, q.tolist(), strict=True))})

"""Controllability of the simplified three-dimensional vehicle (thesis 5.57–5.58, 3.37–3.42).

The 15-state ``lambda_dot`` system linearized along a reference, its controllable
dimension by every robust rank test of :mod:`dde.control.controllability`, the
uncontrollable eigenvalues and the conserved functionals that name them, for the
decompositions that leave λ (and cyclic coordinates) out of the design.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from dde.control.controllability import controllability_rank
from dde.control.linearize import Linearizer
from dde.control.nominal import nominal_along_reference
from dde.control.reference import reference_from_spec
from dde.mechanics import derive, formulate
from dde.models.registry import get_model
from dde.models.simplified_3d import build

LAMBDAS = ("lambda_1", "lambda_2", "lambda_3")
DECOMPOSITIONS = {  # name -> states left out of the design (``controller.exclude``)
    "full": (),
    "no-lambda": LAMBDAS,
    "no-lambda-phi": (*LAMBDAS, "phi"),
    "no-lambda-phi-x": (*LAMBDAS, "phi", "x"),
}


@lru_cache(maxsize=1)
def _lambda_dot_system():
    return formulate(derive(build()), "lambda_dot")


def linearization(reference: dict, params: dict | None = None, gamma: float = 5.0,
                  t_end: float = 1.0, dt: float = 0.05):
    """(state names, nominal, A, B) of the 15-state ``lambda_dot`` system (5.57–5.58)
    along a reference spec (``{type: line, speed: 2}``…) on the grid 0:dt:t_end."""
    fos = _lambda_dot_system()
    values = {**fos.eom.system.parameter_defaults(), **(params or {}),
              "alpha": 0.0, "beta": 0.0, "gamma": gamma}
    p = np.array([values[n] for n in fos.parameter_names], float)
    t = np.linspace(0.0, t_end, int(round(t_end / dt)) + 1)
    ref = reference_from_spec(reference, t, "reference")
    nom = nominal_along_reference(fos, get_model("simplified_3d"), ref, p, values)
    _, A, B = Linearizer(fos).along(nom.X, nom.U, p)
    return list(fos.state_names), nom, A, B


def conserved_functionals(A, B, mu: float, tol: float = 1e-9) -> np.ndarray:
    """Rows w with wᵀ[A − μI, B] = 0 (uncontrollable modes at μ, PBH left vectors),
    in reduced row-echelon form so that each names its leading state."""
    import scipy.linalg as sla

    n = A.shape[0]
    W = sla.null_space(np.hstack([A - mu * np.eye(n), B]).T, rcond=tol).T
    if W.shape[0] == 0:
        return W
    _, _, piv = sla.qr(W, pivoting=True)
    cols = np.sort(piv[: W.shape[0]])
    E = np.linalg.solve(W[:, cols], W)
    E[np.abs(E) < 1e-10] = 0.0
    return E


def describe(row, names, digits: int = 4) -> str:
    """'+1·x_dot −0.25·lambda_1 …' for a functional."""
    return " ".join(f"{v:+.{digits}g}·{n}" for v, n in zip(row, names, strict=True) if v != 0.0)


def controllability_report(reference: dict | None = None, exclude=(), params=None,
                           gamma: float = 5.0, k: int = 0) -> dict:
    """Controllable dimension at grid point ``k`` of a reference (default the 2 m/s line)
    by every method of :func:`~dde.control.controllability.controllability_rank`,
    with the uncontrollable eigenvalues and their (left-vector) functionals."""
    reference = reference or {"type": "line", "speed": 2.0}
    names, _, A, B = linearization(reference, params, gamma)
    keep = [i for i, nm in enumerate(names) if nm not in set(exclude)]
    As, Bs = A[k][np.ix_(keep, keep)], B[k][keep]
    sub = [names[i] for i in keep]
    out = {"n": len(keep), "states": sub, "methods": {}}
    for method in ("staircase", "pbh", "scaled", "svd"):
        r = controllability_rank(As, Bs, method=method)
        out["methods"][method] = {"rank": r.rank, "tol": r.tol, "accepted": r.smallest_accepted,
                                  "rejected": r.largest_rejected}
        out["naive"] = r.naive_rank
        out["decades"] = float(np.log10(r.dynamic_range)) if np.isfinite(r.dynamic_range) \
            else float("inf")
    funcs = {}
    for mu in (0.0, -gamma):
        E = conserved_functionals(As, Bs, mu)
        funcs[mu] = [describe(row, sub) for row in E]
    out["functionals"] = funcs
    return out

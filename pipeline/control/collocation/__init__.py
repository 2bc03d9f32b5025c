"""Direct collocation of an optimal-control problem, solved by IPOPT (through CasADi).

The horizon [t_start, T] (T fixed or a decision) is cut into a mesh of intervals
[t_k, t_k + h_k]. On each interval the state is the polynomial through its value at
the interval start and at ``degree`` collocation points (Gauss–Legendre or Radau IIA,
``casadi.collocation_points``); the dynamics hold at the collocation points and the
state is continuous at the mesh points. The decisions on interval k are the monomial
coefficients c_k of each decision signal w(t) = Σ_j c_kj s^j in the local time
s = (t − t_k)/h_k ∈ [0, 1] (degree 0: piecewise constant). Integral costs use the
collocation quadrature (exact for polynomials of degree 2·degree − 1 with Legendre
points, 2·degree − 2 with Radau points).

Two transcriptions of the dynamics (``Problem.transcription``):

- ``explicit``: the ODE ẋ = f(t, x, c, t0, h, p) at each collocation point;
- ``implicit``: a DAE F(t, x, ẋ, z, c, t0, h, p) = 0 with algebraic variables z (the
  multipliers of a constrained mechanical system, in mass-matrix form) as NLP variables
  at every collocation point, ẋ the derivative of the state polynomial there. A system
  whose explicit right-hand side holds a linear solve (the KKT solve of
  [[M, −Aᵀ], [A, 0]]) then has only short, sparse rows.

Either way the NLP is built from a few *blocks*, each a small SX function of its own
variables (one mesh interval: its states, algebraic variables, coefficients and the
next mesh state; the join of two intervals' signals; the terminal state), mapped over
its copies (``Function.map``, on ``Problem.threads`` threads). IPOPT's derivatives are
those of the blocks: each block's sparse Jacobian and the Hessian of its Lagrangian are
derived once, symbolically, evaluated per copy and scattered into the NLP's sparse
matrices by a constant assembly matrix (``grad_f``, ``jac_g`` and ``hess_lag`` given to
``nlpsol``), so an evaluation costs the mesh size times one block's derivatives —
never a directional sweep of the whole NLP per colour of its Jacobian.

Accuracy: at the mesh points Legendre collocation converges as h^(2·degree) and Radau
as h^(2·degree − 1) for smooth solutions (Hairer & Wanner, Solving ODEs II, IV.5);
tests/control/test_collocation.py measures both orders. :func:`interval_defects`
integrates each interval of an optimum with CVODES from its mesh state (the error
estimate of mesh refinement, ``dde.optimize.solve``).

Nothing here is model-specific: :mod:`dde.optimize.problem` builds the functions
from a spec and the formulated system of the model.
"""

from dde.control.collocation.defects import interval_defects, propagated_defects
from dde.control.collocation.problem import (
    SCHEMES,
    TRANSCRIPTIONS,
    Problem,
    Signal,
    Solution,
    coefficients,
    evaluate_table,
    warm_start,
)
from dde.control.collocation.solver import IPOPT_FORCED, ipopt_settings, solve

__all__ = ["IPOPT_FORCED", "SCHEMES", "TRANSCRIPTIONS", "Problem", "Signal", "Solution",
           "coefficients", "evaluate_table", "interval_defects", "ipopt_settings",
           "propagated_defects", "solve", "warm_start"]

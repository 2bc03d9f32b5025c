"""The mass-matrix form of every formulation (ImplicitDAE, the implicit collocation's
dynamics): it holds exactly where the explicit form's KKT solve does, row by row, for
every registered model, and it has no linear solve in it."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from dde.mechanics.formulations import FORMULATIONS, formulate
from dde.mechanics.lagrange import derive
from dde.models import MODELS

MODELS_ = [m for m in MODELS.names() if m != "pendulum"] + ["pendulum"]


@pytest.fixture(scope="module")
def equations():
    return {m: derive(MODELS.get(m).build(None)) for m in MODELS_}


@pytest.mark.parametrize("method", FORMULATIONS.names())
def test_the_residual_vanishes_on_the_explicit_solution(equations, method):
    """At random (x, u, p), F(x, ẋ, z) = 0 with ẋ the formulated right-hand side and z
    its multipliers (and accelerations for gear): to round-off. Gear's invariant rows
    c(q, q̇) = 0 hold only on the constraint manifold, so they are left out here."""
    rng = np.random.default_rng(7)
    for name, eom in equations.items():
        fos = formulate(eom, method)
        d = fos.dae
        assert d is not None and d.residual.numel() == fos.nx + d.nz, name
        F = ca.Function("F", [fos.x, fos.u, fos.p], [ca.substitute(
            d.residual, ca.vertcat(d.xdot, d.z), ca.vertcat(fos.rhs, d.z_value))])
        for _ in range(3):
            x = 0.3 * rng.normal(size=fos.nx)
            u = rng.normal(size=fos.nu)
            p = 0.5 + np.abs(rng.normal(size=fos.p.numel()))
            r = np.array(F(x, u, p), float).ravel()
            if fos.kind != "ode":  # gear: (q̇, v̇, c, dynamics, constraints)
                nc = fos.nx - 2 * fos.nq
                r = np.concatenate([r[:2 * fos.nq], r[2 * fos.nq + nc:]])
            scale = 1.0 + np.max(np.abs(np.array(ca.Function("g", [fos.x, fos.u, fos.p],
                                                             [fos.rhs])(x, u, p))))
            assert np.max(np.abs(r)) < 1e-10 * scale, (name, method)


def test_no_row_holds_a_linear_solve(equations):
    """The explicit right-hand side of the Sfeir vehicle carries the symbolic KKT solve;
    its mass-matrix form is a few times shorter and its Jacobian sparse."""
    fos = formulate(equations["sfeir_flat"], "lambda_dot")
    d = fos.dae
    args = [fos.x, d.xdot, d.z, fos.u, fos.p]
    implicit = ca.Function("F", args, [d.residual])
    explicit = ca.Function("f", [fos.x, fos.u, fos.p], [fos.rhs])
    assert implicit.n_instructions() * 2 < explicit.n_instructions()
    J = ca.jacobian(d.residual, ca.vertcat(fos.x, d.xdot))
    assert J.nnz() < 0.5 * J.numel()
    assert d.nz == 0  # lambda_dot: λ̇ is the derivative of the λ states, no z at all

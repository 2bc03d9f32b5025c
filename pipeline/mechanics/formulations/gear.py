"""Gear's stabilized index reduction with extra multipliers (thesis 2.43–2.45)."""

from __future__ import annotations

import casadi as ca

from dde.mechanics.formulations.base import (
    FirstOrderSystem,
    ImplicitDAE,
    coordinate_states,
    solve_accelerations,
)
from dde.mechanics.lagrange import EquationsOfMotion


def gear(eom: EquationsOfMotion) -> FirstOrderSystem:
    """Index-1 implicit DAE ẏ = f(y) + (∂c/∂y)ᵀ ν̇, c(y) = 0 (2.44–2.45).

    y = (q, v) with f = (v, q̈) from the differentiated KKT system (2.32), and
    c = (H, Ḣ, N) the position- and velocity-level invariants lost by the
    differentiation (2.43). The thesis' μ of 2.44 is replaced by ν̇ (its
    "minimum index equivalent", 2.45), so ν is a state whose derivative is the
    correction; on the exact solution ν̇ = 0. Departure from the printed example
    (2.50–2.52): λ is not carried as a state differentiated a third time; it is
    eliminated by the KKT solve, which leaves the same invariants to enforce.
    Solved with IDAS (fully implicit BDF).
    """
    s = eom.system
    u = ca.SX.sym("u", len(s.inputs))
    c_acc = ca.vertcat(-eom.N_dot_bias, -eom.H_ddot_bias)
    qdd, lam = solve_accelerations(eom, u, c_acc)
    c = ca.vertcat(eom.H, eom.H_dot, eom.N)
    nc = c.numel()
    nu_ = ca.SX.sym("nu", nc)
    x = ca.vertcat(s.q, s.qd, nu_)
    xdot = ca.SX.sym("xdot", x.numel())
    n = s.n
    q_dot, v_dot, nu_dot = xdot[:n], xdot[n : 2 * n], xdot[2 * n :]
    if nc:
        Cq, Cv = ca.jacobian(c, s.q), ca.jacobian(c, s.qd)
        res = ca.vertcat(
            q_dot - s.qd - Cq.T @ nu_dot,
            v_dot - qdd - Cv.T @ nu_dot,
            c,
        )
    else:
        res = ca.vertcat(q_dot - s.qd, v_dot - qdd)
    names, units = coordinate_states(eom)
    dae = _mass_matrix_form(eom, u, c_acc, c, xdot, qdd, lam)
    names = names + [f"nu_{i + 1}" for i in range(nc)]
    units = units + ["-"] * nc
    return FirstOrderSystem(
        formulation="gear",
        eom=eom,
        x=x,
        u=u,
        p=s.p,
        state_names=names,
        state_units=units,
        gain_names=[],
        kind="implicit",
        rhs=ca.vertcat(s.qd, qdd, ca.SX.zeros(nc)),  # ẋ on the constraint manifold
        xdot=xdot,
        residual=res,
        multipliers=lam,
        dae=dae,
    )


def _mass_matrix_form(eom: EquationsOfMotion, u, c_acc, c, xdot, qdd, lam) -> ImplicitDAE:
    """2.44–2.45 without the KKT solve: the accelerations a and the multipliers λ are
    algebraic variables z = (a, λ), with M a − Aᵀλ = B_u u − bias and A a = c_acc
    (2.32) as rows, and a in place of the solved q̈."""
    s = eom.system
    n, m, nc = s.n, eom.n_multipliers, c.numel()
    a = ca.SX.sym("acc", n)
    lam_z = ca.SX.sym("lam", m)
    q_dot, v_dot, nu_dot = xdot[:n], xdot[n:2 * n], xdot[2 * n:]
    if nc:
        Cq, Cv = ca.jacobian(c, s.q), ca.jacobian(c, s.qd)
        rows = [q_dot - s.qd - Cq.T @ nu_dot, v_dot - a - Cv.T @ nu_dot, c]
    else:
        rows = [q_dot - s.qd, v_dot - a]
    dyn = eom.M @ a - eom.Bu @ u + eom.bias
    if m:
        dyn = dyn - eom.A.T @ lam_z
        rows += [dyn, eom.A @ a - c_acc]
    else:
        rows.append(dyn)
    names = [f"{q}_ddot" for q in s.coordinate_names] + eom.multiplier_names()
    return ImplicitDAE(xdot, ca.vertcat(a, lam_z), ca.vertcat(*rows), names,
                       ca.vertcat(qdd, lam))

"""ODE formulations: differentiated (2.32–2.33), Baumgarte (3.11–3.12),
Yun–Sarkar (3.17) and the thesis' λ̇ method (3.26, 3.35)."""

from __future__ import annotations

import casadi as ca

from dde.mechanics.formulations.base import (
    FirstOrderSystem,
    coordinate_states,
    gain_symbols,
    mass_matrix_dae,
    solve_accelerations,
)
from dde.mechanics.lagrange import EquationsOfMotion


def _stabilized_rhs(eom: EquationsOfMotion, g: dict[str, ca.SX]) -> ca.SX:
    """Right side c_acc of A q̈ = c_acc for Ṅ + γN = 0 and Ḧ + 2αḢ + β²H = 0."""
    zero = ca.SX(0)
    alpha, beta, gamma = g.get("alpha", zero), g.get("beta", zero), g.get("gamma", zero)
    c_n = -eom.N_dot_bias - gamma * eom.N
    c_h = -eom.H_ddot_bias - 2 * alpha * eom.H_dot - beta**2 * eom.H
    return ca.vertcat(c_n, c_h)


def _ode(
    name: str, eom: EquationsOfMotion, gains: list[str], c_acc_fn, with_lambda_states: bool
) -> FirstOrderSystem:
    s = eom.system
    g = gain_symbols(gains)
    u = ca.SX.sym("u", len(s.inputs))
    c_acc = c_acc_fn(eom, g)
    qdd, lam = solve_accelerations(eom, u, c_acc)
    names, units = coordinate_states(eom)
    x = ca.vertcat(s.q, s.qd)
    rhs = ca.vertcat(s.qd, qdd)
    if with_lambda_states:
        lam_states = ca.SX.sym("lam", eom.n_multipliers)
        x = ca.vertcat(x, lam_states)
        rhs = ca.vertcat(rhs, lam)
        names = names + eom.multiplier_names()
        units = units + [f"{u}·s" for u in eom.multiplier_units()]  # ∫ λ dt
    p = ca.vertcat(s.p, *[g[k] for k in gains]) if gains else s.p
    return FirstOrderSystem(
        formulation=name,
        eom=eom,
        x=x,
        u=u,
        p=p,
        state_names=names,
        state_units=units,
        gain_names=list(gains),
        kind="ode",
        rhs=rhs,
        multipliers=lam,
        dae=mass_matrix_dae(eom, x, u, c_acc, with_lambda_states, lam),
    )


def differentiated(eom: EquationsOfMotion) -> FirstOrderSystem:
    """Constraints differentiated to acceleration level, λ solved (2.32–2.33)."""
    return _ode("differentiated", eom, [], lambda e, g: _stabilized_rhs(e, {}), False)


def baumgarte(eom: EquationsOfMotion) -> FirstOrderSystem:
    """Ḧ + 2αḢ + β²H = 0, Ṅ + γN = 0, multipliers eliminated (3.11–3.12)."""
    return _ode("baumgarte", eom, ["alpha", "beta", "gamma"], _stabilized_rhs, False)


def lambda_dot(eom: EquationsOfMotion) -> FirstOrderSystem:
    """The thesis' method (3.26, 3.35): λ̇ multiplies Aᵀ, λ is a state, X = (q, p, λ).

    The stabilized constraints determine λ̇ together with q̈; λ integrates it (the
    constraint impulse). λ(0) defaults to 0.
    """
    return _ode("lambda_dot", eom, ["alpha", "beta", "gamma"], _stabilized_rhs, True)


def yun_sarkar(eom: EquationsOfMotion) -> FirstOrderSystem:
    """Holonomic constraints at velocity level, Ċ + σC = 0 (Yun & Sarkar, 3.17).

    C = H is replaced by the velocity constraint Ḣ + σH = 0, which joins the
    nonholonomic set; the whole set is then differentiated once, with optional
    Baumgarte γ (default 0: the pure method). Per constraint this gives
    Ḧ + (σ + γ)Ḣ + γσH = 0 and Ṅ + γN = 0.
    """

    def c_acc(e: EquationsOfMotion, g: dict[str, ca.SX]) -> ca.SX:
        sigma, gamma = g["sigma"], g["gamma"]
        c_n = -e.N_dot_bias - gamma * e.N
        c_h = -e.H_ddot_bias - (sigma + gamma) * e.H_dot - gamma * sigma * e.H
        return ca.vertcat(c_n, c_h)

    return _ode("yun_sarkar", eom, ["sigma", "gamma"], c_acc, False)

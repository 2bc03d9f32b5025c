"""Euler–Lagrange equations and their matrix form (thesis 2.21, 2.29–2.32).

For a scleronomic system with T = ½ q̇ᵀ M(q) q̇ the equations

    d/dt ∂L/∂q̇ − ∂L/∂q + ∂D/∂q̇ = B_u τ + A_Nᵀ λ_N + A_Hᵀ λ_H            (2.21)

take the matrix form M q̈ + C q̇ + g + b q̇ = B_u τ + Aᵀ λ (2.29) with C from the
Christoffel symbols of M (2.30). The constraint rows are A_N = ∂N/∂q̇ and
A_H = ∂H/∂q, which are also the q̈-Jacobians of the stabilized constraints, the
N_mat and H_mat of 5.36. The acceleration-level constraints are (2.32)

    Ṅ = A_N q̈ + (∂N/∂q) q̇,      Ḧ = A_H q̈ + ∂(A_H q̇)/∂q q̇.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from dde.mechanics.system import MechanicalSystem, multiplier_unit


@dataclass
class EquationsOfMotion:
    """Symbolic pieces of the constrained equations of one system."""

    system: MechanicalSystem
    M: ca.SX  # mass matrix, ∂²T/∂q̇²
    bias: ca.SX  # everything but M q̈ on the left of 2.21: C q̇ + g + ∂D/∂q̇
    Bu: ca.DM  # generalized-input selection matrix
    H: ca.SX  # holonomic residuals H(q)
    H_dot: ca.SX  # Ḣ = A_H q̇
    A_H: ca.SX  # ∂H/∂q  (H_mat of 5.36)
    H_ddot_bias: ca.SX  # Ḧ − A_H q̈
    N: ca.SX  # nonholonomic residuals N(q, q̇)
    A_N: ca.SX  # ∂N/∂q̇ (N_mat of 5.36)
    N_dot_bias: ca.SX  # Ṅ − A_N q̈
    energy: ca.SX  # T + U

    @property
    def A(self) -> ca.SX:
        """Stacked constraint matrix [A_N; A_H] multiplying λ (5.37)."""
        return ca.vertcat(self.A_N, self.A_H)

    @property
    def n_multipliers(self) -> int:
        return self.N.numel() + self.H.numel()

    def multiplier_names(self) -> list[str]:
        return [f"lambda_{i + 1}" for i in range(self.n_multipliers)]

    def multiplier_units(self) -> list[str]:
        """Units of λ_1..λ_m, in the order of A's rows (:attr:`A` = [A_N; A_H]):
        nonholonomic, then holonomic."""
        s = self.system
        return ([multiplier_unit("nonholonomic", c.unit or "m/s") for c in s.nonholonomic]
                + [multiplier_unit("holonomic", c.unit or "m") for c in s.holonomic])

    def christoffel_C(self) -> ca.SX:
        """Coriolis matrix C_ij = Σ_k Γ_ijk q̇_k with Γ of 2.30."""
        q, qd, M = self.system.q, self.system.qd, self.M
        n = q.numel()
        dM = [ca.jacobian(M[:, j], q) for j in range(n)]  # dM[j][i, k] = ∂M_ij/∂q_k
        C = ca.SX.zeros(n, n)
        for i in range(n):
            for j in range(n):
                s = 0
                for k in range(n):
                    s += 0.5 * (dM[j][i, k] + dM[k][i, j] - dM[j][k, i]) * qd[k]
                C[i, j] = s
        return C

    def gravity(self) -> ca.SX:
        """g(q) = ∂U/∂q."""
        return ca.gradient(self.system.potential, self.system.q)

    def damping_matrix(self) -> ca.SX:
        """b = ∂²D/∂q̇² (so ∂D/∂q̇ = b q̇ for quadratic D)."""
        return ca.hessian(self.system.dissipation, self.system.qd)[0]

    def el_residual(self, qdd: ca.SX, tau: ca.SX, lam: ca.SX) -> ca.SX:
        """Left minus right side of 2.21 evaluated from the Lagrangian directly."""
        s = self.system
        L = s.kinetic - s.potential
        dL_dqd = ca.gradient(L, s.qd)
        ddt = ca.jacobian(dL_dqd, s.q) @ s.qd + ca.jacobian(dL_dqd, s.qd) @ qdd
        lhs = ddt - ca.gradient(L, s.q) + ca.gradient(s.dissipation, s.qd)
        rhs = self.Bu @ tau
        if self.n_multipliers:
            rhs = rhs + self.A.T @ lam
        return lhs - rhs


def derive(system: MechanicalSystem) -> EquationsOfMotion:
    """Derive the Euler–Lagrange equations (2.21) of ``system`` symbolically."""
    q, qd = system.q, system.qd
    T, U, D = system.kinetic, system.potential, system.dissipation
    dT_dqd = ca.gradient(T, qd)
    M = ca.jacobian(dT_dqd, qd)
    bias = (
        ca.jacobian(dT_dqd, q) @ qd
        - ca.gradient(T, q)
        + ca.gradient(U, q)
        + ca.gradient(D, qd)
    )
    H = ca.vertcat(*[c.expression for c in system.holonomic]) if system.holonomic else ca.SX(0, 1)
    N = (
        ca.vertcat(*[c.expression for c in system.nonholonomic])
        if system.nonholonomic
        else ca.SX(0, 1)
    )
    n = q.numel()
    A_H = ca.jacobian(H, q) if H.numel() else ca.SX(0, n)
    H_dot = A_H @ qd if H.numel() else ca.SX(0, 1)
    H_ddot_bias = ca.jacobian(H_dot, q) @ qd if H.numel() else ca.SX(0, 1)
    A_N = ca.jacobian(N, qd) if N.numel() else ca.SX(0, n)
    N_dot_bias = ca.jacobian(N, q) @ qd if N.numel() else ca.SX(0, 1)
    return EquationsOfMotion(
        system=system,
        M=M,
        bias=bias,
        Bu=system.input_matrix(),
        H=H,
        H_dot=H_dot,
        A_H=A_H,
        H_ddot_bias=H_ddot_bias,
        N=N,
        A_N=A_N,
        N_dot_bias=N_dot_bias,
        energy=T + U,
    )

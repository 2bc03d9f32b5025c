"""The first-order system every formulation produces, and shared algebra."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

from dde.mechanics.lagrange import EquationsOfMotion


@dataclass
class ImplicitDAE:
    """A formulation's equations in mass-matrix form, F(x, ẋ, z, u, p) = 0, for implicit
    collocation (``dde.control.collocation``, ``optimize.transcription: implicit``).

    ``residual`` has nx + nz rows in the symbols ``xdot`` (ẋ), ``z`` (the algebraic
    variables: the multipliers λ, and for ``gear`` the accelerations too) and the
    system's (x, u, p): the kinematic rows ẋ_q − q̇, the matrix form 2.29
    M(q) q̈ − Aᵀλ − (B_u u − bias) and the formulation's acceleration-level
    constraint rows A q̈ − c_acc (its stabilization terms included). No row holds a
    linear solve: the KKT matrix [[M, −Aᵀ], [A, 0]] is never inverted.
    ``z_value`` is z on the solution as an expression of (x, u, p) (the KKT solve the
    explicit form uses), for initial guesses only.
    """

    xdot: ca.SX
    z: ca.SX
    residual: ca.SX
    z_names: list[str]
    z_value: ca.SX

    @property
    def nz(self) -> int:
        return self.z.numel()


def mass_matrix_dae(eom: EquationsOfMotion, x: ca.SX, u: ca.SX, c_acc: ca.SX,
                    lambda_states: bool, multipliers: ca.SX) -> ImplicitDAE:
    """The DAE of an ODE formulation (x = (q, q̇), or (q, q̇, λ) for ``lambda_dot``) in
    mass-matrix form: ẋ_q = q̇, M q̈ − Aᵀμ = B_u u − bias, A q̈ = c_acc, where μ is the
    algebraic λ (z), or ẋ_λ for ``lambda_dot`` (λ̇ multiplies Aᵀ, 3.26: no z at all)."""
    s = eom.system
    n, m = s.n, eom.n_multipliers
    xdot = ca.SX.sym("xdot", x.numel())
    qdd = xdot[n:2 * n]
    if lambda_states:
        z, mu, names = ca.SX.sym("z", 0), xdot[2 * n:], []
        value = ca.SX(0, 1)
    else:
        z = ca.SX.sym("lam", m)
        mu, names, value = z, eom.multiplier_names(), multipliers
    f = eom.Bu @ u - eom.bias
    rows = [xdot[:n] - s.qd, eom.M @ qdd - f]
    if m:
        rows[1] = rows[1] - eom.A.T @ mu
        rows.append(eom.A @ qdd - c_acc)
    return ImplicitDAE(xdot, z, ca.vertcat(*rows), names, value)


@dataclass
class FirstOrderSystem:
    """ẋ = f(x, u, p) (``kind == "ode"``) or F(x, ẋ, u, p) = 0 (``"implicit"``).

    ``p`` is the system's parameter vector followed by the formulation gains
    (``gain_names``), so gains too are inputs of the compiled functions.
    ``multipliers`` are the constraint-force multipliers (λ of 2.29; λ̇ of 3.26 for
    ``lambda_dot``) as expressions of (x, u, p).
    """

    formulation: str
    eom: EquationsOfMotion
    x: ca.SX
    u: ca.SX
    p: ca.SX
    state_names: list[str]
    state_units: list[str]
    gain_names: list[str]
    kind: str = "ode"
    rhs: ca.SX | None = None
    xdot: ca.SX | None = None  # symbol of ẋ for implicit systems
    residual: ca.SX | None = None
    multipliers: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    description: str = ""
    dae: ImplicitDAE | None = None  # the mass-matrix form, for implicit collocation

    @property
    def nq(self) -> int:
        return self.eom.system.n

    @property
    def nx(self) -> int:
        return self.x.numel()

    @property
    def nu(self) -> int:
        return self.u.numel()

    @property
    def q(self) -> ca.SX:
        return self.x[: self.nq]

    @property
    def qd(self) -> ca.SX:
        return self.x[self.nq : 2 * self.nq]

    @property
    def multiplier_names(self) -> list[str]:
        """λ_i, or λ̇_i (``lambda_i_dot``) for lambda_dot where λ_i are states."""
        names = self.eom.multiplier_names()
        if self.formulation == "lambda_dot":
            return [f"{n}_dot" for n in names]
        return names

    @property
    def input_names(self) -> list[str]:
        return self.eom.system.input_names

    @property
    def parameter_names(self) -> list[str]:
        return self.eom.system.parameter_names + self.gain_names

    def system_vector(self, p):
        """The model's own parameters: the first entries of a formulated (or closed-loop)
        parameter vector ``p``, in the order of ``eom.system.parameter_names``, before the
        stabilization gains and the controller's parameters (works on numpy arrays and
        CasADi expressions alike)."""
        return p[: self.eom.system.p.numel()]

    def substitute_qqd(self, expr: ca.SX) -> ca.SX:
        """Rewrite an expression of the system's (q, q̇, p) in terms of (x, p)."""
        s = self.eom.system
        return ca.substitute([expr], [s.q, s.qd, s.p],
                             [self.q, self.qd, self.system_vector(self.p)])[0]

    def outputs(self) -> dict[str, ca.SX]:
        """Residuals, energy and multipliers as expressions of (x, u, p)."""
        e = self.eom
        return {
            "holonomic": self.substitute_qqd(e.H),
            "nonholonomic": self.substitute_qqd(e.N),
            "energy": self.substitute_qqd(e.energy),
            "multipliers": self.multipliers,
        }


def gain_symbols(names: list[str]) -> dict[str, ca.SX]:
    return {n: ca.SX.sym(n) for n in names}


def solve_accelerations(
    eom: EquationsOfMotion, u: ca.SX, c_acc: ca.SX
) -> tuple[ca.SX, ca.SX]:
    """Solve the KKT system [M −Aᵀ; A 0][q̈; λ] = [B_u u − bias; c_acc].

    M alone may be singular (rough-terrain vehicle, docs/errata.md): nothing
    inverts M; the full constrained system is solved at once.
    """
    M, A = eom.M, eom.A
    n, m = M.shape[0], A.shape[0]
    f = eom.Bu @ u - eom.bias
    if m == 0:
        return ca.solve(M, f), ca.SX(0, 1)
    K = ca.blockcat([[M, -A.T], [A, ca.SX.zeros(m, m)]])
    sol = ca.solve(K, ca.vertcat(f, c_acc))
    return sol[:n], sol[n:]


def coordinate_states(eom: EquationsOfMotion) -> tuple[list[str], list[str]]:
    s = eom.system
    names = s.coordinate_names + [f"{c}_dot" for c in s.coordinate_names]
    units = [c.unit for c in s.coordinates] + [f"{c.unit}/s" for c in s.coordinates]
    return names, units

"""Declaring a mechanical system: coordinates, parameters, energies, constraints.

A model is its Lagrangian (docs/architecture.md). A model file builds a
:class:`MechanicalSystem` with a :class:`SystemBuilder`: generalized coordinates,
named parameters (symbolic inputs of every compiled function, so one compiled
model serves every parameter value), kinetic energy from point masses whose
positions are expressions of q plus explicit rotational terms, potential energy,
Rayleigh dissipation, holonomic constraints H(q) = 0, nonholonomic constraints
N(q, q̇) = 0 (any expression, not only Pfaffian), and the inputs (thesis 2.9–2.21):
a generalized force on one coordinate (a unit column of B), or any input by its virtual
power τ·w(q, q̇) (a joint torque on θ₂ − θ₁ in Cartesian coordinates, a force along a
body direction), whose column of B(q) = ∂w/∂q̇ is derived.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca


@dataclass(frozen=True)
class Parameter:
    """A named model parameter: default value, unit, meaning, provenance."""

    name: str
    default: float
    unit: str = ""
    description: str = ""
    source: str = ""  # thesis table/equation, or "assumed: <reason>"
    positive: bool = False

    @property
    def assumed(self) -> bool:
        return self.source.startswith("assumed")


@dataclass(frozen=True)
class Coordinate:
    name: str
    unit: str = "m"
    description: str = ""


@dataclass(frozen=True)
class Constraint:
    """A holonomic H(q) = 0 or nonholonomic N(q, q̇) = 0 constraint; ``unit`` is the
    unit of its residual (default m for holonomic, m/s for nonholonomic ones)."""

    name: str
    expression: ca.SX
    description: str = ""
    unit: str = ""


@dataclass(frozen=True)
class Input:
    """One input τ_j: a generalized force on ``coordinate`` (column e_j of B), or, with
    ``rate``, an input by its virtual power P = τ_j · rate(q, q̇): rate is linear in q̇
    and B's column is ∂rate/∂q̇ (thesis 2.21: Σ_j B_ij τ_j is the generalized force)."""

    name: str
    coordinate: str = ""
    rate: ca.SX | None = None
    unit: str = ""  # "": from the coordinate's unit (a force on m, a torque on rad)
    description: str = ""


# The multiplier λ_k of a constraint makes the generalized force Aᵀλ (2.29), A = ∂H/∂q
# or ∂N/∂q̇, so [λ] = J / [H] (holonomic) or J / ([N]·s) (nonholonomic).
_LAMBDA_UNITS = {("holonomic", "m"): "N", ("holonomic", "m²"): "N/m",
                 ("holonomic", "rad"): "N·m", ("nonholonomic", "m/s"): "N",
                 ("nonholonomic", "rad/s"): "N·m", ("nonholonomic", "m²/s"): "N/m"}


def multiplier_unit(kind: str, residual_unit: str) -> str:
    """The unit of the multiplier of a ``kind`` constraint whose residual is in
    ``residual_unit`` (thesis 2.29: Aᵀλ is a generalized force)."""
    known = _LAMBDA_UNITS.get((kind, residual_unit))
    if known is not None:
        return known
    return f"J/({residual_unit})" if kind == "holonomic" else f"J/({residual_unit}·s)"


@dataclass
class MechanicalSystem:
    """A declared system, ready for :func:`dde.mechanics.lagrange.derive`.

    All expressions are CasADi SX in the symbols ``q``, ``qd`` and ``p``.
    """

    name: str
    coordinates: list[Coordinate]
    parameters: list[Parameter]
    q: ca.SX
    qd: ca.SX
    p: ca.SX
    kinetic: ca.SX
    potential: ca.SX
    dissipation: ca.SX
    holonomic: list[Constraint]
    nonholonomic: list[Constraint]
    input_coordinates: list[str]  # coordinates with a generalized force (tau_<c>)
    description: str = ""
    equations: str = ""  # thesis equations the model implements
    points: dict[str, ca.SX] = field(default_factory=dict)  # named positions, for drawing
    # every input in the order of B's columns; empty: one per input coordinate (tau_<c>)
    inputs: list[Input] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.inputs:
            self.inputs = [Input(f"tau_{c}", c) for c in self.input_coordinates]

    @property
    def coordinate_names(self) -> list[str]:
        return [c.name for c in self.coordinates]

    @property
    def parameter_names(self) -> list[str]:
        return [p.name for p in self.parameters]

    @property
    def input_names(self) -> list[str]:
        return [i.name for i in self.inputs]

    @property
    def n(self) -> int:
        return len(self.coordinates)

    def parameter_defaults(self) -> dict[str, float]:
        return {p.name: p.default for p in self.parameters}

    def parameter_vector(self, values: dict[str, float] | None = None) -> list[float]:
        """Numeric p in declaration order; ``values`` overrides defaults."""
        values = values or {}
        unknown = set(values) - set(self.parameter_names)
        if unknown:
            raise KeyError(f"unknown parameters {sorted(unknown)}; valid: {self.parameter_names}")
        return [float(values.get(p.name, p.default)) for p in self.parameters]

    def input_matrix(self) -> ca.DM | ca.SX:
        """B_u (n × n_u): a selection matrix (DM) when every input is a generalized force
        on one coordinate; with inputs by virtual power, B(q) (SX, column ∂rate/∂q̇)."""
        names = self.coordinate_names
        if all(i.rate is None for i in self.inputs):
            B = ca.DM.zeros(self.n, len(self.inputs))
            for j, i in enumerate(self.inputs):
                B[names.index(i.coordinate), j] = 1.0
            return B
        B = ca.SX.zeros(self.n, len(self.inputs))
        for j, i in enumerate(self.inputs):
            if i.rate is None:
                B[names.index(i.coordinate), j] = 1.0
            else:
                B[:, j] = ca.jacobian(i.rate, self.qd).T
        return B


class SystemBuilder:
    """Collects the ingredients of a :class:`MechanicalSystem`.

    Example (the pendulum of thesis 2.22–2.23)::

        b = SystemBuilder("pendulum")
        x, y = b.coordinate("x"), b.coordinate("y")
        m, g, l = b.parameter("m", 1.0, "kg"), b.parameter("g", 9.81, "m/s^2"), ...
        b.point_mass(m, ca.vertcat(x, y))
        b.potential(m * g * y)
        b.holonomic("length", x**2 + y**2 - l**2)
    """

    def __init__(self, name: str, description: str = "", equations: str = ""):
        self.name = name
        self.description = description
        self.equations = equations
        self._coords: list[Coordinate] = []
        self._q: list[ca.SX] = []
        self._qd: list[ca.SX] = []
        self._params: list[Parameter] = []
        self._p: list[ca.SX] = []
        self._T = ca.SX(0)
        self._U = ca.SX(0)
        self._D = ca.SX(0)
        self._H: list[Constraint] = []
        self._N: list[Constraint] = []
        self._inputs: list[Input] = []
        self._points: dict[str, ca.SX] = {}

    # --- symbols -----------------------------------------------------------
    def coordinate(self, name: str, unit: str = "m", description: str = "") -> ca.SX:
        if name in [c.name for c in self._coords]:
            raise ValueError(f"duplicate coordinate {name!r}")
        self._coords.append(Coordinate(name, unit, description))
        q = ca.SX.sym(name)
        self._q.append(q)
        self._qd.append(ca.SX.sym(f"{name}_dot"))
        return q

    def velocity(self, name: str) -> ca.SX:
        """The symbol q̇ of coordinate ``name``."""
        return self._qd[[c.name for c in self._coords].index(name)]

    def parameter(
        self,
        name: str,
        default: float,
        unit: str = "",
        description: str = "",
        source: str = "",
        positive: bool = False,
    ) -> ca.SX:
        if name in [p.name for p in self._params]:
            raise ValueError(f"duplicate parameter {name!r}")
        self._params.append(Parameter(name, float(default), unit, description, source, positive))
        s = ca.SX.sym(name)
        self._p.append(s)
        return s

    @property
    def coordinate_names(self) -> list[str]:
        return [c.name for c in self._coords]

    @property
    def parameters(self) -> list[tuple[Parameter, ca.SX]]:
        """The parameters declared so far, each with its symbol."""
        return list(zip(self._params, self._p, strict=True))

    def symbols(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        """(q, q̇, p) of the coordinates and parameters declared so far."""
        return (ca.vertcat(*self._q), ca.vertcat(*self._qd),
                ca.vertcat(*self._p) if self._p else ca.SX(0, 1))

    @property
    def kinetic_energy(self) -> ca.SX:
        """T as declared so far (point masses and extra terms)."""
        return self._T

    def time_derivative(self, expr: ca.SX) -> ca.SX:
        """d/dt of an expression of q (chain rule with q̇)."""
        q, qd = ca.vertcat(*self._q), ca.vertcat(*self._qd)
        return ca.jtimes(expr, q, qd)

    # --- energies ----------------------------------------------------------
    def point_mass(self, mass, position: ca.SX, label: str | None = None) -> None:
        """Adds ½ m v·v with v = d(position)/dt (thesis 2.9)."""
        v = self.time_derivative(position)
        self._T += 0.5 * mass * ca.dot(v, v)
        if label:
            self._points[label] = position

    def kinetic(self, expr: ca.SX) -> None:
        """Adds an explicit kinetic term, e.g. ½ J θ̇² (must be quadratic in q̇)."""
        self._T += expr

    def potential(self, expr: ca.SX) -> None:
        self._U += expr

    def dissipation(self, expr: ca.SX) -> None:
        """Adds to Rayleigh's dissipation function D (thesis 2.19), quadratic in q̇."""
        self._D += expr

    def point(self, label: str, position: ca.SX) -> None:
        """Names a position for drawing (no mass)."""
        self._points[label] = position

    # --- constraints and inputs -------------------------------------------
    def holonomic(self, name: str, expr: ca.SX, description: str = "", unit: str = "m") -> None:
        """H(q) = 0; ``unit``: the residual's unit (m, m², rad, ...)."""
        self._H.append(Constraint(name, ca.SX(expr), description, unit))

    def nonholonomic(self, name: str, expr: ca.SX, description: str = "",
                     unit: str = "m/s") -> None:
        """N(q, q̇) = 0, linear in q̇; ``unit``: the residual's unit (m/s, rad/s, ...)."""
        self._N.append(Constraint(name, ca.SX(expr), description, unit))

    def input(self, coordinate: str, name: str | None = None, unit: str = "",
              description: str = "") -> None:
        """A generalized force on ``coordinate`` (named ``tau_<coordinate>``)."""
        if coordinate not in [c.name for c in self._coords]:
            raise ValueError(f"input on unknown coordinate {coordinate!r}")
        self._add_input(Input(name or f"tau_{coordinate}", coordinate, None, unit, description))

    def input_power(self, name: str, rate: ca.SX, unit: str = "", description: str = "") -> None:
        """An input ``name`` by its virtual power P = τ · ``rate``: ``rate`` is linear in
        q̇ (θ̇₂ − θ̇₁ for a joint torque, d·ṗ for a force along the unit direction d at the
        point p), and B's column is ∂rate/∂q̇, a function of q (and the parameters)."""
        rate = ca.SX(rate)
        if rate.numel() != 1:
            raise ValueError(f"input {name!r}: the rate must be a scalar, got {rate.shape}")
        qd = ca.vertcat(*self._qd)
        if ca.depends_on(ca.jacobian(rate, qd), qd):
            raise ValueError(f"input {name!r}: the power must be linear in the velocities")
        self._add_input(Input(name, "", rate, unit, description))

    def _add_input(self, item: Input) -> None:
        if item.name in [i.name for i in self._inputs]:
            raise ValueError(f"duplicate input {item.name!r}")
        self._inputs.append(item)

    def build(self) -> MechanicalSystem:
        return MechanicalSystem(
            name=self.name,
            coordinates=list(self._coords),
            parameters=list(self._params),
            q=ca.vertcat(*self._q),
            qd=ca.vertcat(*self._qd),
            p=ca.vertcat(*self._p) if self._p else ca.SX(0, 1),
            kinetic=self._T,
            potential=self._U,
            dissipation=self._D,
            holonomic=list(self._H),
            nonholonomic=list(self._N),
            input_coordinates=[i.coordinate for i in self._inputs if i.rate is None],
            description=self.description,
            equations=self.equations,
            points=dict(self._points),
            inputs=list(self._inputs),
        )

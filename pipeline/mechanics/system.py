"""Declaring a mechanical system: coordinates, parameters, energies, constraints.

A model is its Lagrangian (docs/architecture.md). A model file builds a
:class:`MechanicalSystem` with a :class:`SystemBuilder`: generalized coordinates,
named parameters (symbolic inputs of every compiled function, so one compiled
model serves every parameter value), kinetic energy from point masses whose
positions are expressions of q plus explicit rotational terms, potential energy,
Rayleigh dissipation, holonomic constraints H(q) = 0, nonholonomic constraints
N(q, q̇) = 0 (any expression, not only Pfaffian), and the coordinates that carry
generalized inputs (thesis 2.9–2.21).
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
    input_coordinates: list[str]
    description: str = ""
    equations: str = ""  # thesis equations the model implements
    points: dict[str, ca.SX] = field(default_factory=dict)  # named positions, for drawing

    @property
    def coordinate_names(self) -> list[str]:
        return [c.name for c in self.coordinates]

    @property
    def parameter_names(self) -> list[str]:
        return [p.name for p in self.parameters]

    @property
    def input_names(self) -> list[str]:
        return [f"tau_{c}" for c in self.input_coordinates]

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

    def input_matrix(self) -> ca.DM:
        """Selection matrix B_u (n × n_u): generalized force on each input coordinate."""
        names = self.coordinate_names
        B = ca.DM.zeros(self.n, len(self.input_coordinates))
        for j, c in enumerate(self.input_coordinates):
            B[names.index(c), j] = 1.0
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
        self._inputs: list[str] = []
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

    def input(self, coordinate: str) -> None:
        if coordinate not in [c.name for c in self._coords]:
            raise ValueError(f"input on unknown coordinate {coordinate!r}")
        self._inputs.append(coordinate)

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
            input_coordinates=list(self._inputs),
            description=self.description,
            equations=self.equations,
            points=dict(self._points),
        )

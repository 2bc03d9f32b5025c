"""Constraint treatments, chosen by name: the formulation registry (docs/architecture.md)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from dde.mechanics.formulations.base import FirstOrderSystem, solve_accelerations
from dde.mechanics.formulations.explicit import (
    baumgarte,
    differentiated,
    lambda_dot,
    yun_sarkar,
)
from dde.mechanics.formulations.gear import gear
from dde.mechanics.lagrange import EquationsOfMotion
from dde.registry import Registry


@dataclass(frozen=True)
class Formulation:
    """A constraint treatment: ``build(eom)`` gives the first-order system; ``gains`` are
    its stabilization gains with their defaults; ``equations`` the thesis numbers."""

    name: str
    build: Callable[[EquationsOfMotion], FirstOrderSystem]
    equations: str
    gains: dict[str, float] = field(default_factory=dict)

    def __call__(self, eom: EquationsOfMotion) -> FirstOrderSystem:
        return self.build(eom)


FORMULATIONS: Registry[Formulation] = Registry("formulation")
for _f in (
    Formulation("differentiated", differentiated, "2.32–2.33"),
    Formulation("baumgarte", baumgarte, "3.11–3.12", {"alpha": 5.0, "beta": 5.0, "gamma": 5.0}),
    Formulation("lambda_dot", lambda_dot, "3.26, 3.35", {"alpha": 5.0, "beta": 5.0, "gamma": 5.0}),
    Formulation("gear", gear, "2.43–2.45"),
    Formulation("yun_sarkar", yun_sarkar, "3.17", {"sigma": 5.0, "gamma": 0.0}),
):
    FORMULATIONS.register(_f.name, _f)

# the catalogue as plain data (dde list formulations, default gains of a spec)
FORMULATION_DOCS: dict[str, dict] = {
    n: {"equations": f.equations, "gains": dict(f.gains)} for n, f in FORMULATIONS.items()
}


def formulate(eom: EquationsOfMotion, method: str) -> FirstOrderSystem:
    if method not in FORMULATIONS:
        raise ValueError(f"unknown formulation {method!r}; valid: {FORMULATIONS.names()}")
    return FORMULATIONS.get(method)(eom)


__all__ = [
    "FORMULATIONS",
    "FORMULATION_DOCS",
    "Formulation",
    "FirstOrderSystem",
    "formulate",
    "solve_accelerations",
]

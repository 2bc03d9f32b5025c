"""Constraint treatments, chosen by name (DESIGN.md §1)."""

from __future__ import annotations

from collections.abc import Callable

from pipeline.mechanics.formulations.base import FirstOrderSystem, solve_accelerations
from pipeline.mechanics.formulations.explicit import (
    baumgarte,
    differentiated,
    lambda_dot,
    yun_sarkar,
)
from pipeline.mechanics.formulations.gear import gear
from pipeline.mechanics.lagrange import EquationsOfMotion

FORMULATIONS: dict[str, Callable[[EquationsOfMotion], FirstOrderSystem]] = {
    "differentiated": differentiated,
    "baumgarte": baumgarte,
    "lambda_dot": lambda_dot,
    "gear": gear,
    "yun_sarkar": yun_sarkar,
}

FORMULATION_DOCS: dict[str, dict] = {
    "differentiated": {"equations": "2.32–2.33", "gains": {}},
    "baumgarte": {
        "equations": "3.11–3.12",
        "gains": {"alpha": 5.0, "beta": 5.0, "gamma": 5.0},
    },
    "lambda_dot": {
        "equations": "3.26, 3.35",
        "gains": {"alpha": 5.0, "beta": 5.0, "gamma": 5.0},
    },
    "gear": {"equations": "2.43–2.45", "gains": {}},
    "yun_sarkar": {"equations": "3.17", "gains": {"sigma": 5.0, "gamma": 0.0}},
}


def formulate(eom: EquationsOfMotion, method: str) -> FirstOrderSystem:
    try:
        return FORMULATIONS[method](eom)
    except KeyError:
        raise ValueError(f"unknown formulation {method!r}; valid: {sorted(FORMULATIONS)}") from None


__all__ = [
    "FORMULATIONS",
    "FORMULATION_DOCS",
    "FirstOrderSystem",
    "formulate",
    "solve_accelerations",
]

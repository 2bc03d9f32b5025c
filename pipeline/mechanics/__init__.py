"""The constrained-Lagrangian engine (thesis Chapters 2–3)."""

from dde.mechanics.formulations import FORMULATIONS, FirstOrderSystem, formulate
from dde.mechanics.lagrange import EquationsOfMotion, derive
from dde.mechanics.system import MechanicalSystem, Parameter, SystemBuilder

__all__ = [
    "FORMULATIONS",
    "EquationsOfMotion",
    "FirstOrderSystem",
    "MechanicalSystem",
    "Parameter",
    "SystemBuilder",
    "derive",
    "formulate",
]

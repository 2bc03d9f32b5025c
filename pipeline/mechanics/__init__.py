"""The constrained-Lagrangian engine (thesis Chapters 2–3)."""

from pipeline.mechanics.formulations import FORMULATIONS, FirstOrderSystem, formulate
from pipeline.mechanics.lagrange import EquationsOfMotion, derive
from pipeline.mechanics.system import MechanicalSystem, Parameter, SystemBuilder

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

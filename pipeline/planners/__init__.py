"""Build-time computations that simulate: the planners that turn a controller section
into a law whose numbers come from runs of the model itself (the Dubins timing of
``sfeir_dubins`` and ``rough_dubins``, the pulse design of ``bump_correction``).

:func:`design_controller` is how the assembler builds every controller: through the
planner registered for its type, or directly from the law (:mod:`dde.controllers`).
"""

from dde.planners.registry import PLANNERS, design_controller, register_planner

__all__ = ["PLANNERS", "design_controller", "register_planner"]

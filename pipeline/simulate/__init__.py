"""Integrators, closed loops, experiments, trajectories and the ``simulate`` entry point.

The package is callable: ``pipeline.simulate(experiment)`` is
:func:`pipeline.simulate.run.simulate` (``pipeline.simulate`` is both this package and
the public function).
"""

import sys
import types

from pipeline.simulate.closed_loop import ClosedLoop, close_loop
from pipeline.simulate.integrators import SOLVERS, SolverOptions
from pipeline.simulate.run import simulate


class _CallablePackage(types.ModuleType):
    def __call__(self, *args, **kwargs):
        return simulate(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage

__all__ = ["SOLVERS", "ClosedLoop", "SolverOptions", "close_loop", "simulate"]

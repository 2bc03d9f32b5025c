"""Integrators, closed loops, experiments, trajectories and the ``simulate`` entry point.

The package is callable: ``dde.simulate(experiment)`` is
:func:`dde.simulate.run.simulate` (``dde.simulate`` is both this package and
the public function).
"""

import sys
import types

from dde.simulate.closed_loop import ClosedLoop, close_loop
from dde.simulate.integrators import SOLVERS, SolverOptions
from dde.simulate.run import simulate


class _CallablePackage(types.ModuleType):
    def __call__(self, *args, **kwargs):
        return simulate(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage

__all__ = ["SOLVERS", "ClosedLoop", "SolverOptions", "close_loop", "simulate"]

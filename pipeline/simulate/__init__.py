"""Integrators, closed loops and the ``simulate`` entry point."""

from pipeline.simulate.closed_loop import ClosedLoop, close_loop
from pipeline.simulate.integrators import SOLVERS, SolverOptions
from pipeline.simulate.run import simulate

__all__ = ["SOLVERS", "ClosedLoop", "SolverOptions", "close_loop", "simulate"]

"""An Experiment: everything needed to simulate, built from a validated spec."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dde.simulate.closed_loop import ClosedLoop
from dde.simulate.integrators import SolverOptions


@dataclass(frozen=True)
class Disturbance:
    """An instantaneous jump of one state at time t (thesis 5.3.2 impulses).

    With ``consistent`` the velocities are re-projected onto the velocity
    constraints after the jump (docs/errata.md, Section 5.3); otherwise the jump
    is raw and Baumgarte stabilization pulls the constraints back.
    """

    t: float
    state: str
    impulse: float
    consistent: bool = False


@dataclass
class Experiment:
    name: str
    model: Any  # ModelEntry
    terrain: Any  # Terrain | None
    loop: ClosedLoop
    params: dict[str, float]
    q0: dict[str, float]
    qd0: dict[str, float]
    lambda0: list[float] | None = None
    consistent: bool = True
    disturbances: list[Disturbance] = field(default_factory=list)
    t_end: float = 10.0
    dt: float = 0.01
    solver: SolverOptions = field(default_factory=SolverOptions)
    max_residual: float = 1e-2
    spec: dict = field(default_factory=dict)
    controller: Any = None  # the controller built for this experiment (loop may be shared)
    # seconds spent assembling it: derive, formulate, design (controller and planners),
    # close_loop, compile (gcc waited for); 0 where a per-process cache had it
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def fos(self):
        return self.loop.fos

    def param_vector(self) -> np.ndarray:
        return np.array([self.params[n] for n in self.loop.param_names], float)

    def system_parameters(self) -> dict[str, float]:
        names = self.fos.eom.system.parameter_names
        return {n: self.params[n] for n in names}

    def grid(self) -> np.ndarray:
        """0, dt, 2 dt, … up to t_end (never past it), and t_end itself."""
        n = int(np.floor(self.t_end / self.dt + 1e-9))
        grid = np.linspace(0.0, n * self.dt, n + 1)
        if grid[-1] < self.t_end - 1e-9 * self.dt:
            grid = np.append(grid, self.t_end)
        else:
            grid[-1] = self.t_end
        return grid

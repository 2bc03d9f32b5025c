"""The simulation result: arrays plus metadata, the one thing writers consume."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class Trajectory:
    """Sampled solution of one experiment on the output grid.

    Arrays are indexed ``[time, column]``. ``state`` holds the first-order state of
    the formulation (coordinates, ``<coord>_dot`` velocities and, for
    ``lambda_dot``, the multiplier states ``lambda_i``). ``multipliers`` holds the
    constraint-force multipliers (for ``lambda_dot`` these are λ̇ of thesis 3.26).
    """

    t: np.ndarray
    state: np.ndarray
    state_names: list[str]
    state_units: list[str]
    inputs: np.ndarray
    input_names: list[str]
    multipliers: np.ndarray | None = None
    multiplier_names: list[str] = field(default_factory=list)
    residuals_holonomic: np.ndarray | None = None
    holonomic_names: list[str] = field(default_factory=list)
    residuals_nonholonomic: np.ndarray | None = None
    nonholonomic_names: list[str] = field(default_factory=list)
    energy: np.ndarray | None = None
    work_input: np.ndarray | None = None  # ∫ τ · q̇ dt (exact quadrature)
    work_dissipated: np.ndarray | None = None  # ∫ ∂D/∂q̇ · q̇ dt
    reference: dict[str, np.ndarray] = field(default_factory=dict)
    stats: dict[str, Any] = field(default_factory=dict)
    complete: bool = True
    failure: dict[str, Any] | None = None
    metadata: dict[str, Any] = field(default_factory=dict)
    # units of the other series (state_units is required); empty: not known (files of
    # layout 1.0). input: N or N·m; multipliers: see mechanics.system.multiplier_unit
    input_units: list[str] = field(default_factory=list)
    multiplier_units: list[str] = field(default_factory=list)
    holonomic_units: list[str] = field(default_factory=list)
    nonholonomic_units: list[str] = field(default_factory=list)
    reference_units: dict[str, str] = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        """One state, input, multiplier or reference series by name."""
        if name in self.state_names:
            return self.state[:, self.state_names.index(name)]
        if name in self.input_names:
            return self.inputs[:, self.input_names.index(name)]
        if self.multipliers is not None and name in self.multiplier_names:
            return self.multipliers[:, self.multiplier_names.index(name)]
        if name in self.reference:
            return self.reference[name]
        raise KeyError(
            f"no series {name!r}; states: {self.state_names}, inputs: {self.input_names}"
        )

    def energy_balance(self) -> np.ndarray | None:
        """E(t) − E(0) − W_in(t) + W_diss(t): zero up to integration error (ideal constraints)."""
        if self.energy is None or self.work_input is None or self.work_dissipated is None:
            return None
        return self.energy - self.energy[0] - self.work_input + self.work_dissipated

    def final_state(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.state_names, self.state[-1], strict=True)}

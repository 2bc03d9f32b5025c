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
        """E(t) − E(0) − W_in(t) + W_diss(t): zero up to integration error (ideal constraints).

        NaN where the energy is not finite: only a failed run keeps such a sample (the
        initial one; ``simulate`` stops at the first non-finite output), and its
        ``failure`` says why."""
        if self.energy is None or self.work_input is None or self.work_dissipated is None:
            return None
        with np.errstate(invalid="ignore"):  # inf − inf: NaN, said by the failure
            return self.energy - self.energy[0] - self.work_input + self.work_dissipated

    def first_non_finite(self) -> tuple[int, dict[str, float]] | None:
        """The first sample at which a recorded output (energy, inputs, multipliers,
        constraint residuals) is not finite, and the non-finite values there by name;
        None if every output is finite. The state is checked during the integration;
        these are functions of it (and of the parameters) that can overflow on their
        own, e.g. E = m g y with m = 1.8e308 kg."""
        series = [(["energy"], None if self.energy is None else self.energy[:, None]),
                  (self.input_names, self.inputs),
                  (self.multiplier_names, self.multipliers),
                  (self.holonomic_names, self.residuals_holonomic),
                  (self.nonholonomic_names, self.residuals_nonholonomic)]
        series = [(names, np.asarray(a, float)) for names, a in series
                  if a is not None and np.size(a)]
        if all(np.all(np.isfinite(a)) for _, a in series):
            return None
        k = min(int(np.argmin(np.all(np.isfinite(a), axis=1))) for _, a in series
                if not np.all(np.isfinite(a)))
        values = {}
        for names, a in series:
            for j, v in enumerate(a[k]):
                if not np.isfinite(v):
                    values[names[j] if j < len(names) else f"column {j}"] = float(v)
        return k, values

    def final_state(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.state_names, self.state[-1], strict=True)}

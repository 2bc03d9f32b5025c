"""The simulation result: arrays plus metadata, the one thing writers consume.

``simulate`` hands its samples to a :class:`TrajectorySink` chunk by chunk, as they are
integrated (docs/output-format.md, "Streaming"): :class:`MemorySink` (the default) joins
them into one :class:`Trajectory`; ``dde.io.stream.TrajectoryStream`` writes them into
the run's HDF5 file and returns a trajectory whose arrays are read back from it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

# the per-sample arrays of a Trajectory (rows = samples), in the order of the HDF5 layout
ROW_FIELDS = ("t", "state", "inputs", "multipliers", "residuals_holonomic",
              "residuals_nonholonomic", "energy", "work_input", "work_dissipated")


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

    def quadrature(self, name: str) -> float | None:
        """The integrator's quadrature of the integral metric ``name`` (``effort_<input>``,
        ``sq_err_<state>``: :func:`dde.simulate.closed_loop.integrands`) over the whole
        run, or None where there is none (an integrator without quadratures, a failed
        run whose integrals stop before its last sample)."""
        ints = self.stats.get("integrals") or {}
        if name not in ints or not len(self.t) or \
                self.stats.get("integrals_t") != float(self.t[-1]):
            return None
        return float(ints[name])

    def integral(self, name: str, integrand=None) -> float:
        """∫ dt over the run of the integral metric ``name``: the integrator's quadrature
        (:meth:`quadrature`), else the trapezoid rule of ``integrand`` (the samples, or a
        callable giving them) on the output samples; NaN without either."""
        q = self.quadrature(name)
        if q is not None:
            return q
        if integrand is None or len(self.t) < 2:
            return float("nan")
        values = integrand() if callable(integrand) else integrand
        return float(np.trapezoid(np.asarray(values, float), self.t))

    def final_state(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.state_names, self.state[-1], strict=True)}

    def __len__(self) -> int:
        return len(self.t)

    def reference_layout(self) -> dict[str, tuple[tuple, np.dtype]]:
        """Shape and dtype of every reference series, without reading it."""
        return {k: (np.shape(v), np.asarray(v).dtype) for k, v in self.reference.items()}

    def blocks(self, rows: int | None = None):
        """The samples as consecutive blocks (here: the trajectory itself; a trajectory
        read from a file reads them a block at a time)."""
        yield self

    def take(self, idx: np.ndarray) -> Trajectory:
        """The samples ``idx`` (increasing indices) as an in-memory trajectory."""
        idx = np.asarray(idx, dtype=np.int64)
        cut = {f: None if getattr(self, f) is None else np.asarray(getattr(self, f))[idx]
               for f in ROW_FIELDS}
        ref = {k: np.asarray(v)[idx] for k, v in self.reference.items()}
        return dataclasses.replace(self, **cut, reference=ref)

    def block(self, a: int, b: int) -> Trajectory:
        """Samples ``a`` to ``b`` (exclusive) as a trajectory sharing names, units and
        metadata (numpy views of the arrays: nothing is copied)."""
        cut = {f: None if getattr(self, f) is None else getattr(self, f)[a:b]
               for f in ROW_FIELDS}
        ref = {k: v[a:b] for k, v in self.reference.items()}
        return dataclasses.replace(self, **cut, reference=ref)


class TrajectorySink(Protocol):
    """Where ``simulate`` puts the samples it keeps: ``plan(rows)`` once with the number
    of samples a complete run has, ``append(chunk)`` for each chunk of evaluated samples
    (in time order, never changed afterwards), then ``finish(stats, complete, failure)``
    returns the trajectory. ``abort()`` when the simulation raises."""

    def plan(self, rows: int) -> None: ...

    def append(self, chunk: Trajectory) -> None: ...

    def finish(self, stats: dict, complete: bool, failure: dict | None) -> Trajectory: ...

    def abort(self) -> None: ...


class MemorySink:
    """The chunks joined into one in-memory :class:`Trajectory` (the default sink)."""

    def __init__(self) -> None:
        self.chunks: list[Trajectory] = []

    def plan(self, rows: int) -> None:
        pass

    def append(self, chunk: Trajectory) -> None:
        self.chunks.append(chunk)

    def abort(self) -> None:
        self.chunks = []

    def finish(self, stats: dict, complete: bool, failure: dict | None) -> Trajectory:
        first = self.chunks[0]
        if len(self.chunks) == 1:
            out = first
        else:
            joined = {f: None if getattr(first, f) is None else np.concatenate(
                [getattr(c, f) for c in self.chunks]) for f in ROW_FIELDS}
            ref = {k: np.concatenate([c.reference[k] for c in self.chunks])
                   for k in first.reference}
            out = dataclasses.replace(first, **joined, reference=ref)
        self.chunks = []
        out.stats, out.complete, out.failure = stats, complete, failure
        return out

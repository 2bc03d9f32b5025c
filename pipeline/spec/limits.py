"""Resource budgets: the ``limits:`` section of a spec, checked from the spec alone before
anything is allocated or computed (docs/reliability.md, "Resource budgets").

Every run is sized before it starts: output samples (``horizon.t_end / horizon.dt``),
constraint-monitor samples (the residual-check grid, ``1 / (4 max gain)`` apart, see
``dde.simulate.run.monitor_step``), gain-schedule points (``controller.gain_dt``),
heightmap cells (read from the file's header, never from its data) and the expected
memory. A spec over a budget is exit 2 naming the field that sized it and the budget
(``limits.samples`` ...), e.g.::

    controller.gain_dt: 2.5e+08 gain-schedule points exceed the budget
    limits.schedule_points = 1e+06 (got 1e-07); raise limits.schedule_points to allow it

The defaults fit a laptop; a spec (or ``-s limits.memory_mb=8000`` on the command line)
raises them. ``steps`` is the integrator's step budget, sized from the run unless the
spec sets it (:func:`step_budget`): a run that spends it fails with exit 3 and a
diagnosis that tells a steady run (raise the budget to what it says) from a stuck one.

Limits are resources, not physics: they are left out of the resolved spec and the
``spec_hash`` (raising a limit never reruns a result).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from dde.errors import SpecError

# measured (docs/reliability.md): a run holds ~300 MB (casadi, numpy, rerun, h5py, and
# one chunk of the integration: the trajectory streams into its HDF5 file, issue 34) plus
# ~100 B per output sample (the time vector and the columns a model's metrics read whole;
# measured: the 2M-sample pendulum peaks at 224 MB, 27 B per sample above 500k samples)
# and ~2.2 KB per heightmap cell (the splines and CasADi's interpolants with their
# derivatives: 200 x 200 cells 261 MB, 500 x 500 cells 789 MB peak RSS). Monitor samples
# (the residual checks between outputs) live within a chunk only: no memory of their own.
BASE_BYTES = 300e6
BYTES_PER_SAMPLE = 100.0
BYTES_PER_MONITOR_SAMPLE = 0.0
BYTES_PER_CELL = 2200.0
# an optimization (dde optimize; issue 31): IPOPT with MUMPS holds ~0.4 KB per NLP
# variable and per nonzero of its row of the collocation Jacobian (states + degree +
# decision coefficients); measured on the pendulum (5 states, 2 coefficients): 22 005
# variables at degree 3 199 MB, 104 005 at degree 9 655 MB, 260 005 at degree 9 1.54 GB
# peak RSS (3 IPOPT iterations; MUMPS scaling off)
BYTES_PER_NLP_ENTRY = 400.0
MB = 1e6
BYTES_PER_VALUE = 8  # HDF5: float64 values, one per sample and stored column


class LimitsSection(BaseModel):
    """Budgets of one run; every field > 0 (numbers such as ``1e8`` are fine)."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)
    memory_mb: float = Field(default=2000.0, gt=0, description="expected memory [MB]")
    samples: float = Field(default=1e7, gt=0, description="output samples t_end/dt")
    monitor_samples: float = Field(default=1e7, gt=0,
                                   description="residual-check samples of the run")
    schedule_points: float = Field(default=1e5, gt=0,
                                   description="gain-schedule points t_end/gain_dt")
    heightmap_cells: float = Field(default=2.5e5, gt=0,
                                   description="cells of every heightmap grid")
    sweep_points: float = Field(default=1e5, gt=0, description="runs of one sweep")
    steps: float | None = Field(default=None, gt=0,
                                description="integrator steps of one run (default: sized "
                                "from the run, step_budget)")
    # the expressions of a model file (pipeline/mechanics/expressions.py): each one's text,
    # terms and nesting, checked before it is parsed
    expression_chars: float = Field(default=20_000, gt=0,
                                    description="characters of one model expression")
    expression_nodes: float = Field(default=20_000, gt=0,
                                    description="terms of one model expression")
    expression_depth: float = Field(default=100, gt=0,
                                    description="nesting depth of one model expression")
    nlp_variables: float = Field(default=1e6, gt=0,
                                 description="variables of an optimization's NLP")


def _over(field: str, what: str, amount: float, budget_key: str, budget: float,
          value: Any) -> SpecError:
    return SpecError(field, f"{amount:.3g} {what} exceed the budget limits.{budget_key} = "
                     f"{budget:g}; raise limits.{budget_key} (in the spec or with "
                     f"-s limits.{budget_key}=...) to allow it", value)


def _size(n_bytes: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.3g} {unit}"
    return f"{n_bytes:.0f} B"


def check_horizon(spec: Any) -> None:
    """Output samples and the gain schedule, from the spec alone (before any design)."""
    lim: LimitsSection = spec.limits
    n = spec.horizon.t_end / spec.horizon.dt + 1
    if n > lim.samples:  # the budget of the HDF5 file's size
        raise SpecError("horizon.dt", f"{n:.3g} output samples exceed the budget "
                        f"limits.samples = {lim.samples:g}, which bounds the HDF5 file: "
                        f"{BYTES_PER_VALUE} bytes per sample and stored column before "
                        f"compression, {_size(BYTES_PER_VALUE * n)} a column here (the "
                        f"budget: {_size(BYTES_PER_VALUE * lim.samples)}); raise "
                        "limits.samples (in the spec or with -s limits.samples=...) to "
                        "allow it", spec.horizon.dt)
    check_memory(spec)  # the output samples alone
    ctrl = spec.controller or {}
    gain_dt = ctrl.get("gain_dt") if isinstance(ctrl, Mapping) else None
    if isinstance(gain_dt, (int, float)) and not isinstance(gain_dt, bool) and gain_dt > 0:
        points = spec.horizon.t_end / gain_dt + 1
        if points > lim.schedule_points:
            raise _over("controller.gain_dt", "gain-schedule points", points,
                        "schedule_points", lim.schedule_points, gain_dt)


def monitor_samples(t_end: float, dt: float, rate: float) -> float:
    """Samples of the residual-check grid: outputs ``dt`` apart, none more than
    ``1 / (4 rate)`` apart (``rate`` the largest stabilization gain; 0: outputs only)."""
    if rate <= 0:
        return t_end / dt + 1
    # as a rate, not a spacing: a gain near the float maximum gives inf samples (over
    # any budget), never a zero spacing to divide by
    return t_end * max(1.0 / dt, 4.0 * rate) + 1


def check_run(spec: Any, rate: float, gain_field: str, cells: float = 0.0,
              cells_field: str = "terrain.file") -> None:
    """Monitor samples and the expected memory, once the formulation's gains are known.

    ``rate`` is the largest stabilization gain (0 without constraints), ``gain_field``
    the spec field it came from (``formulation.beta``), named when it sizes the grid;
    ``cells`` the heightmap cells of the terrain (:func:`check_heightmaps`).
    """
    lim: LimitsSection = spec.limits
    t_end, dt = spec.horizon.t_end, spec.horizon.dt
    n_out = t_end / dt + 1
    n_mon = monitor_samples(t_end, dt, rate)
    field = gain_field if n_mon > n_out * 1.0001 else "horizon.dt"
    value = rate if field == gain_field else dt
    if n_mon > lim.monitor_samples:
        raise _over(field, "residual-check (monitor) samples", n_mon, "monitor_samples",
                    lim.monitor_samples, value)
    check_memory(spec, max(n_mon - n_out, 0), field, value, cells, cells_field)


def check_memory(spec: Any, n_monitor: float = 0.0, monitor_field: str = "horizon.dt",
                 monitor_value: Any = None, cells: float = 0.0,
                 cells_field: str = "terrain.file") -> None:
    """The expected memory (output samples, extra monitor samples, heightmap cells; the
    model is in the module docstring) within ``limits.memory_mb``, naming the largest
    contributor's field."""
    lim: LimitsSection = spec.limits
    dt = spec.horizon.dt
    n_out = spec.horizon.t_end / dt + 1
    parts: dict[str, float] = {}
    shown: dict[str, Any] = {}
    for key, amount, value in (("horizon.dt", BYTES_PER_SAMPLE * n_out, dt),
                               (monitor_field, BYTES_PER_MONITOR_SAMPLE * n_monitor,
                                monitor_value),
                               (cells_field, BYTES_PER_CELL * cells, f"{cells:.3g} cells")):
        parts[key] = parts.get(key, 0.0) + amount
        shown.setdefault(key, value)
    need = BASE_BYTES + sum(parts.values())
    if need > lim.memory_mb * MB:
        big = max(parts, key=parts.get)
        raise SpecError(big, f"the run would need about {need / MB:.0f} MB "
                        f"({n_out:.3g} output samples, {n_monitor:.3g} monitor samples, "
                        f"{cells:.3g} heightmap cells), over the budget limits.memory_mb = "
                        f"{lim.memory_mb:g}; raise limits.memory_mb (in the spec or with "
                        "-s limits.memory_mb=...) to allow it", shown[big])


def check_heightmaps(spec: Any, base_dir: Path | None = None) -> int:
    """Every heightmap file of the terrain: its cells (from the ``.npy`` header, or the
    ``.csv`` file's size) within ``limits.heightmap_cells``, before anything is read.
    Returns the cells of all of them."""
    from dde.spec.confine import check_heightmap_paths, heightmap_files, known_roots
    from dde.terrain.heightmap import grid_cells

    files = list(heightmap_files(spec.terrain))
    if not files:
        return 0
    # confined before any header is read (a spec built from its raw dict: a sweep point,
    # the Python API; load_spec has checked against the spec's own folder already)
    check_heightmap_paths(spec.terrain, known_roots(), base_dir)
    budget = spec.limits.heightmap_cells
    total = 0
    for field, file in files:
        if not isinstance(file, (str, os.PathLike)):
            continue  # the terrain's own validation words this
        cells = grid_cells(file, field, base_dir)
        if cells > budget:
            raise _over(field, "heightmap cells", cells, "heightmap_cells", budget, file)
        total += cells
    if total:
        check_memory(spec, cells=total, cells_field=field if total == cells else "terrain")
    return total


def collocation_size(cfg: Any, nx: int) -> tuple[int, int, float]:
    """(mesh intervals, NLP variables, expected bytes) of an ``optimize:`` section ``cfg``
    on a model of ``nx`` states, from the section alone: every interval holds its
    decision coefficients, ``degree`` collocation states and its end state
    (:func:`dde.control.collocation.solve`)."""
    intervals = sum(n for _, n in cfg.mesh) if cfg.mesh else cfg.intervals
    coefficients = sum(1 if s.shape == "constant" else s.degree + 1
                       for s in cfg.inputs.values())
    free = 1 if cfg.final_time is not None and cfg.final_time.free else 0
    variables = intervals * (coefficients + nx * (cfg.degree + 1)) + nx + free
    need = BASE_BYTES + BYTES_PER_NLP_ENTRY * variables * (nx + cfg.degree + coefficients)
    return intervals, variables, need


def check_collocation(spec: Any, cfg: Any, nx: int) -> None:
    """The collocation problem of ``cfg`` within ``limits.nlp_variables`` and
    ``limits.memory_mb`` (the replay's run is checked as any run), before anything is
    built: a mesh of 400 pieces of 5000 intervals each was refused only piece by piece
    and ran past 110 s at 2.7 GB. Names ``optimize.mesh`` (or ``optimize.intervals``)."""
    lim: LimitsSection = spec.limits
    intervals, variables, need = collocation_size(cfg, nx)
    field = "optimize.mesh" if cfg.mesh else "optimize.intervals"
    value = f"{intervals} intervals of degree {cfg.degree}"
    if variables > lim.nlp_variables:
        raise _over(field, f"NLP variables ({value}, {nx} states)", variables,
                    "nlp_variables", lim.nlp_variables, value)
    if need > lim.memory_mb * MB:
        raise SpecError(field, f"the optimization would need about {need / MB:.0f} MB "
                        f"({variables:.3g} NLP variables: {value}, {nx} states), over the "
                        f"budget limits.memory_mb = {lim.memory_mb:g}; raise "
                        "limits.memory_mb (in the spec or with -s limits.memory_mb=...) to "
                        "allow it", value)


def check_sweep_points(n: int, limits: LimitsSection) -> None:
    if n > limits.sweep_points:
        raise _over("sweep", "sweep points", n, "sweep_points", limits.sweep_points, n)


# The step budget of a run (docs/reliability.md, "Step budget"): STEPS_PER_SAMPLE steps
# per output sample, at least STEPS_FLOOR. A smooth run takes a few steps per output
# interval (the quick-start pendulum at rtol 1e-10, dt 0.01: 3.8; the thesis runs at most
# ~2), so a long one never spends it; a stuck one (steps collapsing: a stiff system under
# an explicit method takes 1e4 per interval) spends it within STEPS_PER_SAMPLE intervals'
# worth of steps per interval it covered.
STEPS_FLOOR = 2e5
STEPS_PER_SAMPLE = 100.0


def step_budget(limits: LimitsSection, horizon: Any = None) -> int:
    """The run's step budget: ``limits.steps`` when the spec sets it, else sized from the
    run: ``max(STEPS_FLOOR, STEPS_PER_SAMPLE * t_end / dt)``."""
    steps = limits.steps
    if steps is None:
        samples = horizon.t_end / horizon.dt if horizon is not None else 0.0
        steps = max(STEPS_FLOOR, STEPS_PER_SAMPLE * samples)
    return int(min(steps, 2**62)) if math.isfinite(steps) else 2**62

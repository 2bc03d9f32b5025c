"""dde: declarative experiment pipeline for constrained Lagrangian robots.

The public face, imported lazily (``import dde`` costs nothing until a name is
used, so ``dde --help`` stays fast)::

    import dde

    result = dde.run("experiments/fig-4.4-wheel2d-bump.yaml", overrides={"horizon.t_end": 5})
    result.frame()        # pandas DataFrame indexed by time
    result.summary        # the summary row as a dict
    result.plot()         # a quick look: path, states by unit, inputs, residuals
    result.to_xarray()["x"].plot()      # one variable per column, with its unit

    dde.optimize("experiments/ext-optimal-bump.yaml")     # like dde.run: a Result
    dde.sweep("spec.yaml", axes={"model.params.k": [100, 350]})
    lin = dde.linearize("thesis:fig-5.14-simplified3d-line")  # A(t), B(t) on the nominal
    dde.controllability(lin).rank, dde.lqr_design(lin, Q={"default": 1}, R={"default": 1}).K
    dde.runs()            # the runs under results/ (dde runs), dde.diff_runs(a, b)

See docs/architecture.md for the floors behind these names.
"""

from __future__ import annotations

import importlib
from typing import Any

from dde.version import __version__

# ``run``, ``simulate`` and ``optimize`` are the callable packages of those names
_PACKAGES = {"run": "dde.run", "simulate": "dde.simulate",
             "optimize": "dde.optimize"}
_EXPORTS = {
    "load_spec": "dde.run.api",
    "sweep": "dde.batch.api",
    "load_result": "dde.run.api",
    "Result": "dde.run.api",
    "Spec": "dde.spec.schema",
    "Experiment": "dde.simulate.experiment",
    "Trajectory": "dde.simulate.trajectory",
    "SpecError": "dde.errors",
    "SimulationFailure": "dde.errors",
    # the control tools (issue 33): A(t), B(t), controllability, LQR gains
    "linearize": "dde.run.control_api",
    "controllability": "dde.run.control_api",
    "lqr_design": "dde.run.control_api",
    "Linearization": "dde.run.control_api",
    "ControllabilityReport": "dde.run.control_api",
    "LQRDesign": "dde.run.control_api",
    # the runs under a results folder (dde runs)
    "runs": "dde.run.listing",
    "diff_runs": "dde.run.listing",
}

__all__ = ["__version__", *sorted([*_EXPORTS, *_PACKAGES])]

def __getattr__(name: str) -> Any:
    if name in _PACKAGES:
        return importlib.import_module(_PACKAGES[name])
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'dde' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS) | set(_PACKAGES))

"""dde: declarative experiment pipeline for constrained Lagrangian robots.

The public face, imported lazily (``import pipeline`` costs nothing until a name is
used, so ``dde --help`` stays fast)::

    import pipeline as dde

    result = dde.run("experiments/fig-4.4-wheel2d-bump.yaml", overrides={"horizon.t_end": 5})
    result.frame()        # pandas DataFrame indexed by time
    result.summary        # the summary row as a dict

See docs/architecture.md for the floors behind these names.
"""

from __future__ import annotations

import importlib
from typing import Any

from pipeline.version import __version__

# ``run``, ``simulate`` and ``optimize`` are the callable packages of those names
_PACKAGES = {"run": "pipeline.run", "simulate": "pipeline.simulate",
             "optimize": "pipeline.optimize"}
_EXPORTS = {
    "load_spec": "pipeline.run.api",
    "sweep": "pipeline.batch.api",
    "load_result": "pipeline.run.api",
    "Result": "pipeline.run.api",
    "Spec": "pipeline.spec.schema",
    "Experiment": "pipeline.simulate.experiment",
    "Trajectory": "pipeline.simulate.trajectory",
    "SpecError": "pipeline.errors",
    "SimulationFailure": "pipeline.errors",
}

__all__ = ["__version__", *sorted([*_EXPORTS, *_PACKAGES])]

def __getattr__(name: str) -> Any:
    if name in _PACKAGES:
        return importlib.import_module(_PACKAGES[name])
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'pipeline' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS) | set(_PACKAGES))

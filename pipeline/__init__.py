"""dde: declarative experiment pipeline for constrained Lagrangian robots.

The public face, imported lazily (``import dde`` costs nothing until a name is
used, so ``dde --help`` stays fast)::

    import dde

    result = dde.run("experiments/fig-4.4-wheel2d-bump.yaml", overrides={"horizon.t_end": 5})
    result.frame()        # pandas DataFrame indexed by time
    result.summary        # the summary row as a dict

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

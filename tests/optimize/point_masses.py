"""Point-mass test models for the optimizer's analytic oracles: ``m q̈ = τ`` on each of
the given axes (registered by a fixture, removed after the test)."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator

import casadi as ca

from dde.mechanics.system import SystemBuilder
from dde.models import MODELS
from dde.models.registry import ModelEntry, register


def _builder(name: str, axes: tuple[str, ...]):
    def build(terrain=None):
        b = SystemBuilder(name, f"a point mass: m q̈ = τ on {', '.join(axes)}", "-")
        q = [b.coordinate(a, "m", f"position {a}") for a in axes]
        m = b.parameter("m", 1.0, "kg", "mass", "test model", positive=True)
        b.point_mass(m, ca.vertcat(*q), label="mass")
        for a in axes:
            b.input(a)
        return b.build()

    return build


@contextlib.contextmanager
def point_mass_model(name: str, axes: tuple[str, ...] = ("x",)) -> Iterator[str]:
    """Register the model ``name`` for the duration of the block; yields its name."""
    register(ModelEntry(name=name, build=_builder(name, axes), description="test model",
                        equations="-", default_formulation="differentiated",
                        module=sys.modules[__name__]))
    try:
        yield name
    finally:
        MODELS._entries.pop(name, None)


def double_integrator_spec(name: str, optimize: dict, *, model: str = "double_integrator",
                           t_end: float = 2.0, **sections) -> dict:
    """A spec of the point-mass double integrator (differentiated formulation, CVODES at
    rtol 1e-10, dt 0.01 s, no recording) with the ``optimize:`` section ``optimize`` and
    any further ``sections`` (a controller, initial values)."""
    return {"name": name, "model": {"name": model},
            "formulation": {"method": "differentiated"},
            "horizon": {"t_end": t_end, "dt": 0.01},
            "solver": {"method": "cvodes_bdf", "rtol": 1e-10, "atol": 1e-12},
            "outputs": {"rerun": False}, **sections, "optimize": optimize}

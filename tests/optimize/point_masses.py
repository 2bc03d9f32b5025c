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

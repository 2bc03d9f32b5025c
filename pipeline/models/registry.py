"""The model registry: one entry per thesis system, looked up by name."""

from __future__ import annotations

import hashlib
import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from pipeline.mechanics.system import MechanicalSystem


@dataclass
class ModelEntry:
    """How to build a model and what a spec may say about it."""

    name: str
    build: Callable[..., MechanicalSystem]  # build(terrain) -> MechanicalSystem
    description: str
    equations: str
    uses_terrain: bool = False
    default_formulation: str = "lambda_dot"
    default_gains: dict[str, float] = field(default_factory=dict)
    scene: Callable[..., Any] | None = None  # scene(traj, params, terrain) -> Scene
    initial: Callable[[dict], dict] | None = None  # params -> {coord: q0} defaults
    metrics: Callable[..., dict] | None = None  # metrics(traj, params) -> summary columns
    # nominal_coordinates(reference, params) -> (q, q̇, q̈) dicts along a planar reference
    nominal_coordinates: Callable[..., tuple] | None = None
    module: Any = None

    def code_version(self) -> str:
        """Hash of the model's source file: part of every spec_hash."""
        src = inspect.getsource(self.module) if self.module else self.name
        return hashlib.sha256(src.encode()).hexdigest()[:16]


MODELS: dict[str, ModelEntry] = {}


def register(entry: ModelEntry) -> ModelEntry:
    MODELS[entry.name] = entry
    return entry


def get_model(name: str) -> ModelEntry:
    from pipeline import models  # noqa: F401  (imports every model module)

    try:
        return MODELS[name]
    except KeyError:
        raise KeyError(name) from None


def model_names() -> list[str]:
    from pipeline import models  # noqa: F401

    return sorted(MODELS)

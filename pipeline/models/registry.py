"""The model registry: one :class:`ModelEntry` per system, looked up by name.

dde's own models are the modules of ``pipeline/models/``; other packages add theirs
through the ``dde.models`` entry point group (:mod:`dde.registry`)."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from dde.identity import code_key
from dde.mechanics.system import MechanicalSystem
from dde.registry import Registry, import_package_modules, instance_of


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
        """The identity of the model's code (:func:`dde.identity.code_key`): its
        module — ``module``, else the module defining ``build`` (a plugin registered
        without ``module=``) — and every module of dde or of its own package that it
        imports, transitively (a plugin's helpers, ``dde.models.common``). Part of
        every spec_hash: an edit of any of them reruns the model's results."""
        return code_key([self.module_name()])

    def module_name(self) -> str:
        """The module that declares the model."""
        module = self.module if self.module is not None else inspect.getmodule(self.build)
        return module.__name__ if module is not None else f"<{self.name}>"


_PACKAGE = __name__.rpartition(".")[0]  # dde.models
_NOT_MODELS = ("registry", "common", "scene")  # helper modules of the package


def _discover() -> None:
    import_package_modules(_PACKAGE, skip=_NOT_MODELS)


MODELS: Registry[ModelEntry] = Registry("model", group="dde.models", discover=_discover,
                                        check=instance_of(ModelEntry, "a ModelEntry"))


def register(entry: ModelEntry) -> ModelEntry:
    """Add a model (dde's model modules and plugins call this at import)."""
    module = entry.module.__name__ if entry.module is not None else "dde"
    return MODELS.register(entry.name, entry, origin="dde" if module.startswith("dde.")
                           else module)


def get_model(name: str) -> ModelEntry:
    """The registered model ``name`` (KeyError if there is none)."""
    try:
        return MODELS.get(name)
    except LookupError:
        raise KeyError(name) from None


def model_names() -> list[str]:
    return MODELS.names()

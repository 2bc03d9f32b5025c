"""The model registry: one :class:`ModelEntry` per system, looked up by name.

dde's own models are the modules of ``pipeline/models/``; other packages add theirs
through the ``dde.models`` entry point group (:mod:`pipeline.registry`)."""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from typing import Any

from pipeline.mechanics.system import MechanicalSystem
from pipeline.registry import Registry, import_package_modules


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
        """Hash of the model's source file and of the ``pipeline.models`` modules it
        imports (the shared helpers of ``common``, transitively; not the registry): part of
        every spec_hash, so an edit of a shared helper re-runs every model that uses it."""
        if not self.module:
            src = self.name
        else:
            src = inspect.getsource(self.module) + "".join(
                inspect.getsource(importlib.import_module(name))
                for name in helper_modules(self.module.__name__))
        return hashlib.sha256(src.encode()).hexdigest()[:16]


_PACKAGE = __name__.rpartition(".")[0]  # pipeline.models
_NOT_HASHED = {_PACKAGE, __name__, f"{_PACKAGE}.scene"}  # package, registry, scene (engine)
_NOT_MODELS = ("registry", "common", "scene")  # helper modules of the package


def _discover() -> None:
    import_package_modules(_PACKAGE, skip=_NOT_MODELS)


MODELS: Registry[ModelEntry] = Registry("model", group="dde.models", discover=_discover)


_FROM = re.compile(r"^[ \t]*from[ \t]+(\.*[\w.]*)[ \t]+import[ \t]+\(?([\w, \t\n]+)\)?", re.M)
_IMPORT = re.compile(r"^[ \t]*import[ \t]+([\w.]+)", re.M)


@cache
def _imports(src: str, module: str) -> tuple[str, ...]:
    """The ``pipeline.models`` submodules that the source ``src`` of ``module`` imports
    (at the top or inside a function; read from its import lines, which is all a model
    module's imports are), sorted."""
    found, package = set(), module.rpartition(".")[0]
    found.update(_IMPORT.findall(src))
    for base, names in _FROM.findall(src):
        level = len(base) - len(base.lstrip("."))
        base = importlib.util.resolve_name(base, package) if level else base
        found.add(base)
        found.update(f"{base}.{n.strip().split(' as ')[0]}" for n in names.split(",")
                     if n.strip())  # from pkg import submodule
    return tuple(sorted(
        n for n in found
        if n.rpartition(".")[0] == _PACKAGE and n not in _NOT_HASHED and n != module
        and importlib.util.find_spec(n) is not None))


def helper_modules(module: str) -> list[str]:
    """Every ``pipeline.models`` module that ``module`` imports, directly or through
    another one (the registry excepted), in a fixed order: what its code_version covers
    besides its own file."""
    out: list[str] = []
    todo = [module]
    while todo:
        name = todo.pop(0)
        for dep in _imports(inspect.getsource(importlib.import_module(name)), name):
            if dep != module and dep not in out:
                out.append(dep)
                todo.append(dep)
    return out


def register(entry: ModelEntry) -> ModelEntry:
    """Add a model (dde's model modules and plugins call this at import)."""
    module = entry.module.__name__ if entry.module is not None else "dde"
    return MODELS.register(entry.name, entry, origin="dde" if module.startswith("pipeline.")
                           else module)


def get_model(name: str) -> ModelEntry:
    """The registered model ``name`` (KeyError if there is none)."""
    try:
        return MODELS.get(name)
    except LookupError:
        raise KeyError(name) from None


def model_names() -> list[str]:
    return MODELS.names()

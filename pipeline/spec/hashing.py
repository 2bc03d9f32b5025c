"""Hashing a resolved spec: the canonical JSON form and the ``spec_hash``."""

from __future__ import annotations

import functools
import hashlib
import inspect
import json
import math
from pathlib import Path

from pipeline.errors import SpecError


def canonical_json(obj) -> str:
    def clean(o):
        if isinstance(o, float):
            if math.isnan(o) or math.isinf(o):
                raise SpecError("", "non-finite number in spec", o)
            return float(repr(o)) if o != int(o) or abs(o) > 2**52 else float(o)
        if isinstance(o, dict):
            return {k: clean(v) for k, v in sorted(o.items())}
        if isinstance(o, list):
            return [clean(v) for v in o]
        return o

    return json.dumps(clean(obj), sort_keys=True, separators=(",", ":"))


def spec_hash(resolved: dict, code_version: str) -> str:
    h = hashlib.sha256()
    h.update(canonical_json(resolved).encode())
    h.update(code_version.encode())
    return h.hexdigest()[:16]



ENGINE_PACKAGES = ("mechanics", "simulate", "terrain", "paths", "io", "control", "spec")
ENGINE_MODULES = ("errors.py", "registry.py", "run/assemble.py", "run/single.py",
                  "models/scene.py")  # the scene vocabulary writes every recording


@functools.cache
def engine_version() -> str:
    """Hash of the engine's source: derivation, formulations, integrators, terrain,
    paths, controllers, output writers and spec handling. Joins every spec_hash, so a
    result is only ever reused by the code that produced it (models add their own
    ``code_version``; figures and the CLI do not change results and are not hashed).
    """
    root = Path(__file__).parents[1]  # pipeline/
    # modules only: editor lock files (.#x.py), scratch copies (x copy.py) are not code;
    # controllers (pipeline/controllers/) and the planners they use are hashed per spec by
    # source_hash (their class, its bases and its design modules), so editing one reruns
    # its own specs, not every spec
    files = sorted(f for pkg in ENGINE_PACKAGES for f in (root / pkg).rglob("*.py")
                   if f.stem.isidentifier() and f.is_file()
                   and all(part.isidentifier() for part in f.relative_to(root).parts[:-1]))
    files += [root / m for m in ENGINE_MODULES]
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:12]


def source_hash(cls: type, extra_modules: list[str] | tuple[str, ...] = ()) -> str:
    """Hash of the source files defining a controller class, its bases and the modules
    named in ``extra_modules`` (the planners that design it at build time).

    Joins the spec_hash: an edit of a base class, of a planner, or of a controller that
    another builds on (rough_dubins on sfeir_dubins, every PD law on base.py) re-runs its
    specs. Plugin controllers from other packages are hashed the same way; the standard
    library (``abc``) is not.
    """
    import importlib
    import sys

    modules = dict.fromkeys(inspect.getmodule(c) for c in cls.__mro__)
    for name in extra_modules:
        modules[importlib.import_module(name)] = None
    src = ""
    for module in modules:
        if module is None or module.__name__.split(".")[0] in sys.stdlib_module_names \
                or module.__name__ == "builtins":
            continue
        try:
            src += inspect.getsource(module)
        except (OSError, TypeError):
            continue
    return hashlib.sha256(src.encode()).hexdigest()[:12] if src else ""

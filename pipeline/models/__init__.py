"""One module per thesis system, each registered by name (DESIGN.md §1).

Every module in this package (but the registry and shared helpers) is imported
here, so a new model is just a new file.
"""

import importlib
import pkgutil

from pipeline.models.registry import MODELS, ModelEntry, get_model, model_names

for _mod in sorted(m.name for m in pkgutil.iter_modules(__path__)):
    if _mod not in ("registry", "common"):
        importlib.import_module(f"{__name__}.{_mod}")

__all__ = ["MODELS", "ModelEntry", "get_model", "model_names"]

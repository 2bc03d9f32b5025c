"""Thesis figures and tables, drawn from HDF5 only (DESIGN.md §1, principle 3).

Every module in this package registers its entries with
:func:`pipeline.figures.base.register`; all of them are imported here.
"""

import importlib
import pkgutil

from pipeline.figures import chapter5_2  # noqa: F401
from pipeline.figures.base import REGISTRY, Comparison, Entry, Outcome

for _mod in sorted(m.name for m in pkgutil.iter_modules(__path__)):
    if _mod not in ("base", "style"):
        importlib.import_module(f"{__name__}.{_mod}")

__all__ = ["REGISTRY", "Comparison", "Entry", "Outcome"]

"""Thesis figures and tables, drawn from HDF5 only (DESIGN.md §1, principle 3)."""

from pipeline.figures import chapter3, chapter4, tables  # noqa: F401
from pipeline.figures.base import REGISTRY, Comparison, Entry, Outcome

try:  # models landing in parallel add their own figure modules
    from pipeline.figures import chapter4_3d  # noqa: F401
except ImportError:  # pragma: no cover
    pass

__all__ = ["REGISTRY", "Comparison", "Entry", "Outcome"]

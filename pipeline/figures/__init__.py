"""Thesis figures and tables, drawn from HDF5 only (figures never simulate).

Every module in this package registers its entries with
:func:`pipeline.figures.base.register`; the registry imports them when first read.
"""

from pipeline.figures.base import REGISTRY, Comparison, Entry, Outcome

__all__ = ["REGISTRY", "Comparison", "Entry", "Outcome"]

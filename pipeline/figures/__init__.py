"""Thesis figures and tables, drawn from HDF5 only (figures never simulate).

Every module in this package registers its entries with
:func:`dde.figures.base.register`; the registry imports them when first read.
"""

from dde.figures.base import (
    ALL_VERDICTS,
    BEYOND_VERDICTS,
    REGISTRY,
    VERDICTS,
    Comparison,
    Entry,
    Outcome,
    is_beyond,
)

__all__ = ["ALL_VERDICTS", "BEYOND_VERDICTS", "REGISTRY", "VERDICTS", "Comparison", "Entry",
           "Outcome", "is_beyond"]

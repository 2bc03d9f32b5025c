"""dde: declarative experiment pipeline for constrained Lagrangian robots."""

__version__ = "0.1.0"

"""The dde version (one place; the package metadata in pyproject.toml agrees)."""

__version__ = "0.2.0"

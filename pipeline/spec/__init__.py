"""The spec floor: schema, safe loading, composition (extends, overrides), hashing and
sweep expansion. Everything a caller needs is re-exported here."""

from dde.spec.compose import apply_overrides, deep_merge, load_spec, resolve_extends
from dde.spec.hashing import canonical_json, spec_hash
from dde.spec.load import (
    MAX_ALIASES,
    MAX_DEPTH,
    MAX_NODES,
    MAX_SPEC_BYTES,
    check_values,
    load_value,
    load_yaml,
    parse_yaml,
    short,
)
from dde.spec.schema import Spec, default_gains, validate_structure

__all__ = [
    "MAX_ALIASES", "MAX_DEPTH", "MAX_NODES", "MAX_SPEC_BYTES", "Spec", "apply_overrides",
    "canonical_json", "check_values", "deep_merge", "default_gains", "load_spec", "load_value",
    "load_yaml", "parse_yaml", "resolve_extends", "short", "spec_hash", "validate_structure",
]

"""Pick the math namespace (CasADi or numpy) from the argument types.

Every terrain formula is written once against a tiny namespace ``m`` with the
functions of ``FUNCTIONS`` (exp, tanh, sin, cos, sqrt, atan, atan2, asin, fmin, fmax)
and ``pi``; :func:`namespace` returns the CasADi one when any argument is a CasADi
object (SX, MX or DM) and the numpy one otherwise, so the same code builds symbolic
expressions and evaluates arrays.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from types import SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np

CASADI_TYPES = (ca.SX, ca.MX, ca.DM)
SYMBOLIC_TYPES = (ca.SX, ca.MX)

FUNCTIONS = ("exp", "tanh", "sin", "cos", "sqrt", "atan", "atan2", "asin", "fmin", "fmax")


def _math_namespace(name: str, lib: Any, **spelled: str) -> SimpleNamespace:
    """``lib``'s function for every name in FUNCTIONS (``spelled`` where ``lib`` names
    it otherwise), and ``pi``: the two namespaces cannot drift apart."""
    return SimpleNamespace(
        name=name, **{f: getattr(lib, spelled.get(f, f)) for f in FUNCTIONS}, pi=np.pi
    )


CA = _math_namespace("casadi", ca)
NP = _math_namespace(
    "numpy", np, atan="arctan", atan2="arctan2", asin="arcsin", fmin="minimum", fmax="maximum"
)


def _flatten(args: Iterable[Any]):
    for a in args:
        if isinstance(a, Mapping):
            yield from a.values()
        elif isinstance(a, (list, tuple)):
            yield from _flatten(a)
        else:
            yield a


def is_casadi(*args: Any) -> bool:
    """True if any argument (or value of a mapping argument) is an SX, MX or DM."""
    return any(isinstance(a, CASADI_TYPES) for a in _flatten(args))


def is_symbolic(*args: Any) -> bool:
    """True if any argument (or value of a mapping argument) is an SX or MX."""
    return any(isinstance(a, SYMBOLIC_TYPES) for a in _flatten(args))


def symbol_class(*args: Any, prefer_mx: bool = False):
    """``ca.MX`` if any argument is MX, ``ca.SX`` if any is SX, else by ``prefer_mx``."""
    flat = list(_flatten(args))
    if any(isinstance(a, ca.MX) for a in flat):
        return ca.MX
    if any(isinstance(a, ca.SX) for a in flat):
        return ca.SX
    return ca.MX if prefer_mx else ca.SX


def namespace(*args: Any) -> SimpleNamespace:
    """The CasADi namespace if any argument is a CasADi object, else numpy."""
    return CA if is_casadi(*args) else NP


def as_numeric(v: Any) -> Any:
    """Turn a DM into a numpy array (scalar DM into a float); leave others alone."""
    if isinstance(v, ca.DM):
        a = np.asarray(v.full(), dtype=float)
        return float(a.reshape(-1)[0]) if a.size == 1 else a.squeeze()
    return v

"""Small validators for terrain spec fields; each raises :class:`SpecError` naming the field."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from dde.errors import SpecError


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def number(v: Any, path: str) -> float:
    """A finite real number."""
    if not _is_number(v):
        raise SpecError(path, "must be a number", value=v)
    f = float(v)
    if not math.isfinite(f):
        raise SpecError(path, "must be finite", value=v)
    return f


def positive(v: Any, path: str) -> float:
    """A finite number > 0."""
    f = number(v, path)
    if f <= 0.0:
        raise SpecError(path, "must be positive", value=v, valid="a finite number > 0")
    return f


def vec2(v: Any, path: str) -> tuple[float, float]:
    """A pair of finite numbers ``[a, b]``."""
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (str, bytes)) or not isinstance(v, Sequence) or len(v) != 2:
        raise SpecError(path, "must be a list of two numbers", value=v, valid="[a, b]")
    return (number(v[0], f"{path}[0]"), number(v[1], f"{path}[1]"))


def positive_vec2(v: Any, path: str, allow_scalar: bool = True) -> tuple[float, float]:
    """A positive scalar (meaning both) or a pair of positive numbers."""
    if allow_scalar and _is_number(v):
        f = positive(v, path)
        return (f, f)
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (str, bytes)) or not isinstance(v, Sequence) or len(v) != 2:
        raise SpecError(
            path,
            "must be a positive number or a list of two positive numbers",
            value=v,
            valid="s or [sx, sy] with s > 0",
        )
    return (positive(v[0], f"{path}[0]"), positive(v[1], f"{path}[1]"))


def direction(v: Any, path: str) -> tuple[float, float]:
    """A non-zero 2-vector, returned normalized to unit length."""
    a, b = vec2(v, path)
    n = math.hypot(a, b)
    if n == 0.0:
        raise SpecError(path, "must be a non-zero vector", value=v, valid="[dx, dy] != [0, 0]")
    if abs(n - 1.0) <= 4 * np.finfo(float).eps:  # already unit: keep it (idempotent)
        return (a, b)
    return (a / n, b / n)


def extent(v: Any, path: str) -> tuple[float, float]:
    """An increasing pair ``[lo, hi]``."""
    lo, hi = vec2(v, path)
    if not hi > lo:
        raise SpecError(path, "must be increasing", value=v, valid="[lo, hi] with hi > lo")
    return (lo, hi)


def choice(v: Any, path: str, valid: Sequence[str]) -> str:
    if v not in valid:
        raise SpecError(path, "invalid choice", value=v, valid=list(valid))
    return v

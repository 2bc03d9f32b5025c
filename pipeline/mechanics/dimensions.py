"""Physical dimensions of the units dde writes (``m``, ``rad/s``, ``kg·m^2``, ``N·s/m``,
``J/(m·s)``, ``-``): parsed into exponents of kilogram, metre and second, so that a
model's expressions can be checked where every unit is known (docs/models-in-yaml.md,
"Units").

The radian is dimensionless (an angle is a ratio of lengths): ``rad`` and ``-`` are the
same dimension, and ``rad/s`` is ``1/s``. A unit that does not parse (``""``, ``deg``,
``V``) is *unknown*: nothing that depends on it is checked.
"""

from __future__ import annotations

import re
from fractions import Fraction
from functools import lru_cache

Dim = tuple[int, int, int]
"""Exponents of (kg, m, s), doubled: integers that hold the half powers a square root
makes (m = (0, 2, 0), √m = (0, 1, 0)); :func:`exponents` gives the real ones."""


def _d(kg: float, m: float, s: float) -> Dim:
    return (round(2 * kg), round(2 * m), round(2 * s))


DIMENSIONLESS: Dim = (0, 0, 0)

BASE: dict[str, Dim] = {
    "kg": _d(1, 0, 0),
    "m": _d(0, 1, 0),
    "s": _d(0, 0, 1),
    "rad": DIMENSIONLESS,
    "-": DIMENSIONLESS,
    "1": DIMENSIONLESS,
    "N": _d(1, 1, -2),
    "J": _d(1, 2, -2),
    "W": _d(1, 2, -3),
    "Pa": _d(1, -1, -2),
    "Hz": _d(0, 0, -1),
}

_SUPERSCRIPT = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻", "0123456789-")
_TOKEN = re.compile(r"\s*(?:(?P<name>[A-Za-z]+|-(?![\d(])|1(?![\d.]))|(?P<op>[·*./()^])"
                    r"|(?P<num>-?\d+(?:/\d+)?))")


def mul(a: Dim, b: Dim) -> Dim:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def div(a: Dim, b: Dim) -> Dim:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def power(a: Dim, k: float) -> Dim | None:
    """``a`` to the power k, or None when that is not a whole or half power."""
    out = tuple(e * k for e in a)
    if any(abs(e - round(e)) > 1e-9 for e in out):
        return None
    return tuple(int(round(e)) for e in out)  # type: ignore[return-value]


def exponents(a: Dim) -> tuple[float, float, float]:
    """The real exponents of (kg, m, s)."""
    return (a[0] / 2, a[1] / 2, a[2] / 2)


@lru_cache(maxsize=1024)
def parse_unit(text: str) -> Dim | None:
    """The dimension of ``text`` (``kg·m^2``, ``m/s²``, ``N·s/m``, ``J/(m·s)``, ``-``),
    or None when it is empty or not made of the units above."""
    if not isinstance(text, str):
        return None
    text = text.strip().translate(_SUPERSCRIPT)
    text = re.sub(r"(?<=[A-Za-z)])(-?\d+)", r"^\1", text)  # m2, s-1 (from superscripts)
    if not text or len(text) > 60:
        return None
    tokens: list[tuple[str, str]] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            return None
        kind = m.lastgroup or ""
        tokens.append((kind, m.group(kind)))
        pos = m.end()
    try:
        dim, rest = _product(tokens)
    except (ValueError, ZeroDivisionError, IndexError):
        return None
    return dim if not rest else None


def _product(tokens):
    dim, tokens = _factor(tokens)
    while tokens and tokens[0][1] in ("·", "*", ".", "/"):
        op = tokens[0][1]
        rhs, tokens = _factor(tokens[1:])
        dim = div(dim, rhs) if op == "/" else mul(dim, rhs)
    return dim, tokens


def _factor(tokens):
    kind, value = tokens[0]
    if value == "(":
        dim, tokens = _product(tokens[1:])
        if not tokens or tokens[0][1] != ")":
            raise ValueError("unbalanced")
        tokens = tokens[1:]
    elif kind == "name" and value in BASE:
        dim, tokens = BASE[value], tokens[1:]
    elif kind == "num" and value == "1":
        dim, tokens = DIMENSIONLESS, tokens[1:]
    else:
        raise ValueError(value)
    if tokens and tokens[0][1] == "^":
        if len(tokens) < 2 or tokens[1][0] != "num":
            raise ValueError("exponent")
        dim, tokens = power(dim, float(Fraction(tokens[1][1]))), tokens[2:]
        if dim is None:
            raise ValueError("not a half power")
    return dim, tokens


_NAMED: dict[Dim, str] = {
    DIMENSIONLESS: "-",
    BASE["kg"]: "kg", BASE["m"]: "m", BASE["s"]: "s", BASE["N"]: "N", BASE["J"]: "J",
    BASE["W"]: "W", BASE["Hz"]: "1/s",
    _d(0, 1, -1): "m/s", _d(0, 1, -2): "m/s^2", _d(0, 2, 0): "m²", _d(0, 2, -1): "m²/s",
    _d(0, 0, -2): "1/s^2", _d(1, 0, -2): "N/m", _d(1, 0, -1): "N·s/m",
    _d(1, 2, 0): "kg·m^2", _d(1, 1, -1): "kg·m/s",
}


def format_dim(dim: Dim) -> str:
    """A readable unit of ``dim`` (``N``, ``m/s``, ``kg·m^2``; else ``kg^a·m^b·s^c``)."""
    if dim in _NAMED:
        return _NAMED[dim]
    parts = []
    for name, e in zip(("kg", "m", "s"), exponents(dim), strict=True):
        if e:
            e_text = str(int(e)) if e == int(e) else str(e)
            parts.append(name if e == 1 else f"{name}^{e_text}")
    return "·".join(parts)


def same(a: Dim | None, b: Dim | None) -> bool:
    return a is None or b is None or a == b


ENERGY = BASE["J"]
POWER = BASE["W"]
MASS = BASE["kg"]
LENGTH = BASE["m"]
TIME = BASE["s"]


def generalized_force(rate: Dim) -> Dim:
    """The unit of an input whose virtual power is τ · rate: W / [rate] (N for a rate in
    m/s, N·m for one in rad/s)."""
    return div(POWER, rate)

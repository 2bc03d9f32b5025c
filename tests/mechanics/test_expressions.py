"""The safe expression parser of model files (pipeline/mechanics/expressions.py): what it
computes (against Python's own arithmetic on numbers), what it refuses (every error names
the field, the column and the symbol, with "did you mean"), and in bounded time."""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np
import pytest

from dde.errors import SpecError
from dde.mechanics import dimensions as dims
from dde.mechanics.expressions import (
    FUNCTIONS,
    ExpressionLimits,
    Scope,
    check_dimension,
    parse,
    scalar,
)

X, Y, TH, L, M = (ca.SX.sym(n) for n in ("x", "y", "theta", "l", "m"))


def scope() -> Scope:
    return Scope({"x": scalar(X, dims.LENGTH), "y": scalar(Y, dims.LENGTH),
                  "theta": scalar(TH, dims.DIMENSIONLESS), "l": scalar(L, dims.LENGTH),
                  "m": scalar(M, dims.MASS), "free": scalar(ca.SX.sym("free"), None)},
                 dict(FUNCTIONS))


def value(text: str, x=0.7, y=-0.4, th=0.3, l_=1.3, m=2.0) -> np.ndarray:
    v = parse(text, scope(), "f")
    f = ca.Function("f", [X, Y, TH, L, M, scope().symbols["free"].sx], [ca.SX(v.sx)])
    return np.array(f(x, y, th, l_, m, 0.0), float).ravel()


# (expression, what Python computes with x = 0.7, y = -0.4, theta = 0.3, l = 1.3, m = 2)
x, y, th, l_, m = 0.7, -0.4, 0.3, 1.3, 2.0
VALUES = [
    ("x^2 + y^2 - l^2", x**2 + y**2 - l_**2),
    ("x**2 + y**2", x**2 + y**2),
    ("-x^2", -(x**2)),                       # unary minus binds looser than the power
    ("2^-1*x", 0.5 * x),
    ("theta^2^0.5", th ** (2 ** 0.5)),      # right-associative, like **
    ("1 + x^2 * 3", 1 + 3 * x**2),          # ^ binds tighter than * (not Python's xor)
    ("x - y - l", x - y - l_),               # left-associative
    ("x / y / l", x / y / l_),
    ("2*pi/3 + theta", 2 * math.pi / 3 + th),
    ("sin(theta)^2 + cos(theta)^2", 1.0),
    ("atan2(y, x)", math.atan2(y, x)),
    ("sqrt(x^2 + y^2)", math.hypot(x, y)),
    ("exp(log(theta))", th),
    ("abs(y)", abs(y)),
    ("min(x, y, l)", min(x, y, l_)),
    ("max(x, y)", max(x, y)),
    ("if_else(x > y, x, y)", max(x, y)),
    ("if_else(x <= y, 1, 2)*x", 2 * x),
    ("tanh(theta) + sinh(theta) - cosh(theta)", math.tanh(th) + math.sinh(th) - math.cosh(th)),
    ("[x, y][1]", y),
    ("dot([x, y], [y, x])", 2 * x * y),
    ("norm([x, y, l])", math.sqrt(x * x + y * y + l_ * l_)),
    ("cross([x, y], [l, x])", x * x - y * l_),
    ("cross([x, y, 0], [0, 0, 1])[0]", y),
    ("1e-3*x + .5e1*y", 1e-3 * x + 5 * y),
    ("(x +\n y)", x + y),                    # a YAML block scalar may break lines
]


@pytest.mark.parametrize(("text", "expected"), VALUES, ids=[v[0] for v in VALUES])
def test_values_match_python(text, expected):
    assert value(text) == pytest.approx(expected, rel=1e-15, abs=1e-15)


def test_vectors_scale_add_and_index():
    np.testing.assert_allclose(value("[x, y] * 2 + [1, l]"), [2 * x + 1, 2 * y + l_])
    np.testing.assert_allclose(value("-[x, y] / 2"), [-x / 2, -y / 2])
    assert parse("[x, y]", scope(), "f").size == 2


def test_numbers_are_folded_to_python_floats():
    v = parse("2*pi/3", scope(), "f")
    assert v.number == 2 * math.pi / 3
    assert parse("theta + 0", scope(), "f").sx is not None


# hostile and wrong expressions: (text, words the message holds); every one is exit 2
# with the field and "column N" named
BAD = [
    ("__import__('os')", ["unknown function '__import__'"]),
    ("__import__('os').system('x')", ["attribute access"]),
    ("x.real", ["attribute access"]),
    ("().__class__", ["attribute access"]),
    ("lambda: 1", ["lambda"]),
    ("[i for i in [x]]", ["comprehensions"]),
    ("{i: 1 for i in [x]}", ["comprehensions"]),
    ("sinn(x)", ["unknown function 'sinn'", "did you mean 'sin'"]),
    ("thta + 1", ["unknown symbol 'thta'", "did you mean 'theta'"]),
    ("x + z", ["unknown symbol 'z'", "column 5"]),
    ("eval('1')", ["unknown function 'eval'"]),
    ("open('/etc/passwd')", ["unknown function 'open'"]),
    ("x if y else l", ["if_else"]),
    ("x // 2", ["'//'"]),
    ("x % 2", ["'%'"]),
    ("x @ y", ["'@'"]),
    ("not x", ["'not'"]),
    ("x and y", ["if_else"]),
    ("'text'", ["strings"]),
    ("b'bytes'", ["strings"]),
    ("True", ["bool"]),
    ("1j", ["complex"]),
    ("x, y", ["tuple", "[a, b, c]"]),
    ("{1: 2}", ["mappings"]),
    ("{x}", ["sets"]),
    ("sin(x=1)", ["keyword"]),
    ("sin(*[x])", ["unpacking"]),
    ("(y := 2)", ["':='"]),
    ("x[0]", ["only a vector"]),
    ("[x, y][2]", ["out of range"]),
    ("[x, y][0:1]", ["constant integer"]),
    ("[x, y][theta]", ["constant integer"]),
    ("[x, y] * [x, y]", ["dot(a, b)"]),
    ("[x, y] + x", ["2-vector and a scalar"]),
    ("x)+(y", ["unbalanced"]),
    ("(x", ["unclosed"]),
    ("x +", ["syntax error", "column 3"]),
    ("", ["empty"]),
    ("θ + 1", ["character 'θ'", "column 1"]),
    ("x\x00", ["U+0000"]),
    ("sin", ["is a function"]),
    ("x(1)", ["not a function"]),
    ("sin(x, y)", ["takes 1 argument"]),
    ("atan2(x)", ["takes 2 arguments"]),
    ("9**9**9**9", ["out of range"]),
    ("1/0", ["division by zero"]),
    ("1" * 5000, ["4300 digits"]),
    ("x + m", ["cannot add [m] and [kg]", "column 5"]),
    ("sin(x)", ["dimensionless", "[m]"]),
    ("x^y", ["exponent must be dimensionless"]),
    ("x^(1/3)", ["not a whole or half one"]),
    ("atan2(x, m)", ["cannot take atan2 of"]),
]


@pytest.mark.parametrize(("text", "words"), BAD, ids=[b[0][:40] for b in BAD])
def test_refused_with_field_and_column(text, words):
    with pytest.raises(SpecError) as info:
        parse(text, scope(), "model.kinetic[0]")
    msg = str(info.value)
    assert msg.startswith("model.kinetic[0]: column "), msg
    for w in words:
        assert w in msg, msg


HUGE = [
    ("1e6 terms", "+".join(["x"] * 1_000_000)),
    ("10k parentheses", "(" * 10_000 + "x" + ")" * 10_000),
    ("10k brackets", "[" * 10_000 + "x" + "]" * 10_000),
    ("10k unary minus", "-" * 10_000 + "x"),
    ("10k calls", "sin(" * 10_000 + "x" + ")" * 10_000),
    ("10k powers", "x**" * 3000 + "x"),
    ("deep within the characters", "sin(" * 150 + "x" + ")" * 150),
    ("many terms within the characters", "+".join(["x"] * 9_000)),
]


@pytest.mark.parametrize(("what", "text"), HUGE, ids=[h[0] for h in HUGE])
def test_huge_and_deep_refused_in_bounded_time(what, text):
    t0 = time.perf_counter()
    with pytest.raises(SpecError) as info:
        parse(text, scope(), "model.potential", ExpressionLimits(chars=20_000, nodes=5_000,
                                                                 depth=100))
    assert time.perf_counter() - t0 < 2.0, what
    msg = str(info.value)
    assert msg.startswith("model.potential: column ")
    assert "limits.expression_" in msg or "too deeply nested" in msg, msg
    assert len(msg) < 600  # the text is quoted clipped, never whole


def test_limits_are_raised_by_the_spec():
    text = "+".join(["x"] * 3_000)  # 5999 characters, 6000 nodes
    with pytest.raises(SpecError, match="limits.expression_nodes"):
        parse(text, scope(), "f", ExpressionLimits(nodes=1_000))
    v = parse(text, scope(), "f", ExpressionLimits(nodes=10_000))
    assert float(ca.Function("f", [X], [ca.SX(v.sx)])(2.0)) == 6000.0


def test_a_long_sum_is_one_level_deep():
    """A chain a + b + c ... is a deep tree but one level of nesting: it parses within
    the default depth and is evaluated without recursion."""
    v = parse("+".join(["x*y"] * 2_000), scope(), "f")
    assert float(ca.Function("f", [X, Y], [ca.SX(v.sx)])(2.0, 3.0)) == 12_000.0


def test_dimensions():
    s = scope()
    assert parse("x^2 + y^2 - l^2", s, "f").dim == dims.parse_unit("m^2")
    assert parse("0.5*m*(x/l)^2", s, "f").dim == dims.MASS
    assert parse("x + 1", s, "f").dim == dims.LENGTH  # a bare number adopts the unit
    assert parse("x + free", s, "f").dim == dims.LENGTH  # an unknown unit: not checked
    assert parse("sin(free)", s, "f").dim == dims.DIMENSIONLESS
    assert parse("sqrt(x*l)", s, "f").dim == dims.LENGTH
    with pytest.raises(SpecError, match=r"has the unit \[m\], not \[kg\]"):
        check_dimension(parse("x", s, "f"), dims.MASS, "f", "a mass")


@pytest.mark.parametrize(("unit", "dim"), [
    ("m", (0, 1, 0)), ("rad", (0, 0, 0)), ("-", (0, 0, 0)), ("kg·m^2", (1, 2, 0)),
    ("m/s^2", (0, 1, -2)), ("m/s²", (0, 1, -2)), ("N·s/m", (1, 0, -1)), ("m²", (0, 2, 0)),
    ("J/(m·s)", (1, 1, -3)), ("rad/s", (0, 0, -1)), ("N·m", (1, 2, -2)), ("1/s", (0, 0, -1)),
    ("", None), ("deg", None), ("kg m", None), ("m^", None)])
def test_units(unit, dim):
    got = dims.parse_unit(unit)
    assert (None if got is None else tuple(int(e) for e in dims.exponents(got))) == dim

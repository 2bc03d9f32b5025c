"""Expressions as text, parsed safely into CasADi SX (docs/models-in-yaml.md).

The text is parsed by Python's own parser in ``eval`` mode (:func:`ast.parse`) and the
tree is walked against a whitelist: numbers, names, ``+ - * / ^ **``, unary minus,
parentheses, comparisons (for ``if_else``), vectors ``[a, b, c]`` with constant indices
``v[0]``, and calls of the functions of :data:`FUNCTIONS` (plus those a caller adds:
``ddt``, the terrain). Nothing is ever evaluated by Python: no ``eval``, no attribute
access, no call outside the whitelist, no lambda, comprehension, string or keyword.

Every error is a :class:`~dde.errors.SpecError` naming the field, the 1-based
column and the offending symbol, with "did you mean" where a known name is close. Size
(characters, nodes) and depth are bounded by :class:`ExpressionLimits` before anything
is built, and deep texts are refused before Python's parser sees them, so a hostile
text costs bounded time and memory.

Alongside its value each node carries its physical dimension
(:mod:`dde.mechanics.dimensions`) when every unit it depends on is known: adding
a length to a mass, ``sin`` of a length, or a residual whose unit differs from the
declared one is an error naming the column. A bare number adopts the dimension of what
it is added to (``r - 1`` is r − 1 m), and is dimensionless in a product.

``^`` is the power (as ``**``; in Python it would be a bitwise operator of the lowest
precedence, here it binds like ``**``).
"""

from __future__ import annotations

import ast
import difflib
import math
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca

from dde.errors import SpecError
from dde.mechanics import dimensions as dims

ANY = "any"  # the dimension of a bare number: whatever it is combined with
"""A node's dimension: a :data:`~dde.mechanics.dimensions.Dim`, :data:`ANY` (numbers
only) or None (unknown: something it depends on has no known unit)."""


@dataclass(frozen=True)
class ExpressionLimits:
    """Bounds on one expression: characters of its text, nodes of its tree and nesting
    depth (a chain ``a + b + c`` or ``a * b * c`` counts as one level). Raised by the
    spec's ``limits:`` section (``limits.expression_chars`` ...)."""

    chars: int = 20_000
    nodes: int = 20_000
    depth: int = 100


DEFAULT_LIMITS = ExpressionLimits()
RECURSION_CAP = 20_000


@dataclass
class Value:
    """A parsed (sub)expression: SX column (size × 1), its size (1: a scalar) and its
    dimension (common to every component of a vector, else None); ``number`` is its
    value when it is a plain number (folded, so ``2*pi/3`` is one constant)."""

    sx: object  # ca.SX, or a float for a number
    size: int = 1
    dim: object = None
    number: float | None = None

    @property
    def symbolic(self) -> ca.SX:
        return ca.SX(self.sx) if self.number is not None else self.sx


def number(x: float) -> Value:
    return Value(float(x), 1, ANY, float(x))


def scalar(sx: ca.SX, dim=None) -> Value:
    return Value(sx, 1, dim)


def vector(sx: ca.SX, dim=None) -> Value:
    return Value(sx, int(sx.numel()), dim)


class ExprError(Exception):
    """An error at a column of the text (turned into a SpecError by :func:`parse`):
    ``col`` the 1-based column, or the tree node whose column it is."""

    def __init__(self, col, message: str):
        super().__init__(message)
        self.col = col
        self.message = message


@dataclass(frozen=True)
class Function:
    """A callable name: ``arity`` (min, max; max None: any), ``apply(args, col)`` ->
    Value, and a one-line ``doc`` (listed in docs/models-in-yaml.md)."""

    name: str
    arity: tuple[int, int | None]
    apply: Callable[[list[Value], int], Value]
    doc: str = ""


@dataclass
class Scope:
    """What an expression may name: symbols (Values) and functions."""

    symbols: dict[str, Value] = field(default_factory=dict)
    functions: dict[str, Function] = field(default_factory=dict)
    where: str = ""  # "a position", "the potential": said when a symbol is unknown here
    hidden: dict[str, str] = field(default_factory=dict)  # known names not usable here: why

    def names(self) -> list[str]:
        return [*self.symbols, *self.functions, *CONSTANTS]


CONSTANTS = {"pi": math.pi}


# ---- dimensions of the operations ---------------------------------------------------
def _fmt(d) -> str:
    return f"[{dims.format_dim(d)}]"


def _join(a, b, col: int, what: str):
    """The common dimension of two terms of a sum (or sides of a comparison)."""
    if a is None or b is None:
        return a if b is None and a is not ANY else b if b is not ANY else None
    if a is ANY:
        return b
    if b is ANY or a == b:
        return a
    raise ExprError(col, f"cannot {what} {_fmt(a)} and {_fmt(b)}")


def _dim_mul(a, b, divide: bool = False):
    if a is None or b is None:
        return None
    a = dims.DIMENSIONLESS if a is ANY else a
    b = dims.DIMENSIONLESS if b is ANY else b
    return dims.div(a, b) if divide else dims.mul(a, b)


def _dimensionless(v: Value, col: int, what: str) -> None:
    if v.dim not in (None, ANY, dims.DIMENSIONLESS):
        raise ExprError(col, f"{what} must be dimensionless, got {_fmt(v.dim)}")


# ---- the built-in functions ---------------------------------------------------------
def _scalar_args(name: str, args: list[Value], col: int) -> None:
    for i, a in enumerate(args):
        if a.size != 1:
            raise ExprError(col, f"{name}: argument {i + 1} must be a scalar, got a "
                            f"{a.size}-vector")


def _unary(name: str, fn, doc: str, dim_rule: str = "dimensionless") -> Function:
    """``dim_rule``: dimensionless (argument and result), same (result has the argument's
    dimension), sqrt (half of it), unit (any argument, dimensionless result)."""

    def apply(args: list[Value], col: int) -> Value:
        _scalar_args(name, args, col)
        (a,) = args
        if dim_rule == "dimensionless":
            _dimensionless(a, col, f"the argument of {name}")
            dim = ANY if a.dim is ANY else dims.DIMENSIONLESS
        elif dim_rule == "same":
            dim = a.dim
        elif dim_rule == "sqrt":
            dim = a.dim if a.dim in (None, ANY) else dims.power(a.dim, 0.5)
        else:
            dim = dims.DIMENSIONLESS
        if a.number is not None:
            try:
                value = float(fn(a.number))
            except (ValueError, OverflowError, ZeroDivisionError, TypeError):
                value = math.nan
            if math.isfinite(value):
                return Value(value, 1, ANY, value)
        return scalar(fn(a.symbolic), dim)

    return Function(name, (1, 1), apply, doc)


def _atan2(args: list[Value], col: int) -> Value:
    _scalar_args("atan2", args, col)
    _join(args[0].dim, args[1].dim, col, "take atan2 of")
    return scalar(ca.atan2(args[0].symbolic, args[1].symbolic), dims.DIMENSIONLESS)


def _extremum(name: str, fn):
    def apply(args: list[Value], col: int) -> Value:
        _scalar_args(name, args, col)
        dim = args[0].dim
        out = args[0].symbolic
        for a in args[1:]:
            dim = _join(dim, a.dim, col, f"take the {name} of")
            out = fn(out, a.symbolic)
        return scalar(out, dim)

    return Function(name, (2, None), apply, f"{name}(a, b, ...): the {name}imum")


def _if_else(args: list[Value], col: int) -> Value:
    c, a, b = args
    if c.size != 1:
        raise ExprError(col, "if_else: the condition must be a scalar")
    if a.size != b.size:
        raise ExprError(col, f"if_else: the branches have sizes {a.size} and {b.size}")
    dim = _join(a.dim, b.dim, col, "choose between")
    return Value(ca.if_else(c.symbolic, a.symbolic, b.symbolic), a.size, dim)


def _vectors(name: str, args: list[Value], col: int, sizes: tuple[int, ...] = ()) -> None:
    a, b = args
    if a.size != b.size:
        raise ExprError(col, f"{name}: the vectors have sizes {a.size} and {b.size}")
    if sizes and a.size not in sizes:
        raise ExprError(col, f"{name}: needs vectors of size {' or '.join(map(str, sizes))}, "
                        f"got {a.size}")


def _dot(args: list[Value], col: int) -> Value:
    _vectors("dot", args, col)
    return scalar(ca.dot(args[0].symbolic, args[1].symbolic),
                  _dim_mul(args[0].dim, args[1].dim))


def _cross(args: list[Value], col: int) -> Value:
    _vectors("cross", args, col, (2, 3))
    a, b = args[0].symbolic, args[1].symbolic
    dim = _dim_mul(args[0].dim, args[1].dim)
    if args[0].size == 2:  # the planar cross product: the z component
        return scalar(a[0] * b[1] - a[1] * b[0], dim)
    return vector(ca.cross(a, b), dim)


def _norm(args: list[Value], col: int) -> Value:
    (a,) = args
    return scalar(ca.norm_2(a.symbolic), a.dim)


_ELEMENTARY = [
    ("sin", ca.sin, "sine"), ("cos", ca.cos, "cosine"), ("tan", ca.tan, "tangent"),
    ("asin", ca.asin, "arc sine"), ("acos", ca.acos, "arc cosine"),
    ("atan", ca.atan, "arc tangent"), ("sinh", ca.sinh, "hyperbolic sine"),
    ("cosh", ca.cosh, "hyperbolic cosine"), ("tanh", ca.tanh, "hyperbolic tangent"),
    ("asinh", ca.asinh, "inverse hyperbolic sine"),
    ("acosh", ca.acosh, "inverse hyperbolic cosine"),
    ("atanh", ca.atanh, "inverse hyperbolic tangent"),
    ("exp", ca.exp, "exponential"), ("log", ca.log, "natural logarithm"),
    ("log10", ca.log10, "decimal logarithm"), ("erf", ca.erf, "error function"),
]

FUNCTIONS: dict[str, Function] = {
    **{n: _unary(n, f, f"{n}(a): {d} (a dimensionless)") for n, f, d in _ELEMENTARY},
    "sqrt": _unary("sqrt", ca.sqrt, "sqrt(a): square root", "sqrt"),
    "abs": _unary("abs", ca.fabs, "abs(a): absolute value", "same"),
    "sign": _unary("sign", ca.sign, "sign(a): −1, 0 or 1", "unit"),
    "floor": _unary("floor", ca.floor, "floor(a): largest integer ≤ a", "same"),
    "ceil": _unary("ceil", ca.ceil, "ceil(a): smallest integer ≥ a", "same"),
    "atan2": Function("atan2", (2, 2), _atan2, "atan2(y, x): the angle of (x, y), in (−π, π]"),
    "min": _extremum("min", ca.fmin),
    "max": _extremum("max", ca.fmax),
    "if_else": Function("if_else", (3, 3), _if_else,
                        "if_else(c, a, b): a where the condition c holds (c ≠ 0), else b"),
    "dot": Function("dot", (2, 2), _dot, "dot(a, b): scalar product of two vectors"),
    "cross": Function("cross", (2, 2), _cross,
                      "cross(a, b): vector product (of 2-vectors: the scalar a₀b₁ − a₁b₀)"),
    "norm": Function("norm", (1, 1), _norm, "norm(a): Euclidean length of a vector"),
}

_NOT_ALLOWED = {
    ast.Attribute: "attribute access ('.') is not allowed",
    ast.Lambda: "lambda is not allowed",
    ast.ListComp: "comprehensions are not allowed",
    ast.SetComp: "comprehensions are not allowed",
    ast.DictComp: "comprehensions are not allowed",
    ast.GeneratorExp: "comprehensions are not allowed",
    ast.Dict: "mappings are not allowed",
    ast.Set: "sets are not allowed",
    ast.Tuple: "a tuple is not allowed: write a vector as [a, b, c]",
    ast.IfExp: "'a if c else b' is not allowed: write if_else(c, a, b)",
    ast.NamedExpr: "':=' is not allowed",
    ast.Starred: "'*' unpacking is not allowed",
    ast.JoinedStr: "strings are not allowed",
    ast.FormattedValue: "strings are not allowed",
    ast.Await: "await is not allowed",
    ast.Yield: "yield is not allowed",
    ast.YieldFrom: "yield is not allowed",
    ast.Slice: "slices are not allowed: index with one constant, v[0]",
}
_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_CHAIN = {ast.Add: 0, ast.Sub: 0, ast.Mult: 1, ast.Div: 1}  # associative chains: one level
_COMPARE = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==",
            ast.NotEq: "!="}


# ---- the parser ----------------------------------------------------------------------
_CONTROL = re.compile(r"[^\t\n\r\x20-\x7e]")
_BRACKETS = re.compile(r"[()\[\]]")


def _prepare(text: str, limits: ExpressionLimits) -> tuple[str, list[int] | None]:
    """``text`` in parentheses, on one line, with ``^`` written ``**``; length,
    characters, balance, nesting and runs of signs checked on the way (nothing is parsed
    yet). The second value maps the prepared text's columns to the original's (None: the
    text has no ``^`` and the map is the shift by the opening parenthesis)."""
    if len(text) > limits.chars:
        raise ExprError(1, f"expression of {len(text)} characters exceeds the limit of "
                        f"{limits.chars} (limits.expression_chars)")
    bad = _CONTROL.search(text)
    if bad:
        ch = bad.group()
        what = repr(ch) if ch.isprintable() else f"U+{ord(ch):04X}"
        raise ExprError(bad.start() + 1, f"character {what} is not allowed (names are "
                        "ASCII letters, digits and _; operators + - * / ^ **)")
    depth = 0
    for m in _BRACKETS.finditer(text):
        if m.group() in "([":
            depth += 1
            if depth > limits.depth:
                raise ExprError(m.start() + 1, f"nested deeper than {limits.depth} levels "
                                "(limits.expression_depth)")
        else:
            depth -= 1
            if depth < 0:
                raise ExprError(m.start() + 1, f"unbalanced {m.group()!r}: nothing to close")
    if depth:
        raise ExprError(len(text), f"{depth} unclosed '(' or '['")
    signs = re.search(rf"[+-](?:\s*[+-]){{{limits.depth}}}", text)
    if signs:
        raise ExprError(signs.end(), f"more than {limits.depth} signs in a row "
                        "(limits.expression_depth)")
    flat = text.translate(_FLAT)
    if "^" not in flat:
        return f"({flat})", None
    cols = [0]
    for i, ch in enumerate(flat):
        cols += [i, i] if ch == "^" else [i]
    cols += [max(len(text) - 1, 0)] * 2
    return "(" + flat.replace("^", "**") + ")", cols


_FLAT = str.maketrans("\t\n\r", "   ")


def _did_you_mean(name: str, valid: list[str]) -> str:
    # short names differ by a character in half their length (l2 for l1); among equally
    # close names, the one that starts like it
    close = difflib.get_close_matches(name, valid, n=5, cutoff=0.5 if len(name) <= 3 else 0.6)
    if not close:
        return ""

    def rank(c: str) -> tuple[float, int]:
        prefix = next((i for i, (a, b) in enumerate(zip(name, c, strict=False)) if a != b),
                      min(len(name), len(c)))
        return (round(difflib.SequenceMatcher(None, name, c).ratio(), 6), prefix)

    return f"; did you mean {max(close, key=rank)!r}?"


class _Parser:
    def __init__(self, scope: Scope, limits: ExpressionLimits, cols: list[int] | None):
        self.scope = scope
        self.limits = limits
        self.cols = cols

    def col(self, node: ast.AST) -> int:
        c = getattr(node, "col_offset", 0) or 0
        return self.column(c)

    def column(self, offset: int) -> int:
        """The 1-based column of the original text at ``offset`` of the prepared one."""
        if self.cols is None:
            return max(offset, 1)  # only the opening parenthesis before it
        return self.cols[max(0, min(offset, len(self.cols) - 1))] + 1

    # the tree is checked (node types, size, depth) before anything is built, then
    # evaluated bottom-up without recursion: a long sum is a deep tree
    def check(self, root: ast.AST) -> list[ast.AST]:
        order: list[ast.AST] = []
        stack: list[tuple[ast.AST, int]] = [(root, 1)]
        while stack:
            node, depth = stack.pop()
            order.append(node)
            if len(order) > self.limits.nodes:
                raise ExprError(self.col(node), f"more than {self.limits.nodes} terms "
                                "(limits.expression_nodes)")
            if depth > self.limits.depth:
                raise ExprError(self.col(node), f"nested deeper than {self.limits.depth} "
                                "levels (limits.expression_depth)")
            for child in self._children(node):
                same_chain = (isinstance(node, ast.BinOp) and isinstance(child, ast.BinOp)
                              and child is node.left and type(node.op) in _CHAIN
                              and _CHAIN.get(type(child.op)) == _CHAIN[type(node.op)])
                stack.append((child, depth if same_chain else depth + 1))
        order.reverse()  # children before their parents
        return order

    def _children(self, node: ast.AST) -> list[ast.AST]:
        kind = type(node)
        if kind is ast.Name or kind is ast.Constant and type(node.value) in (int, float):
            return []  # the leaves, most of the nodes
        if kind is ast.BinOp and type(node.op) in _BINOPS:
            return [node.left, node.right]
        why = _NOT_ALLOWED.get(kind)
        if why is not None:
            raise ExprError(self.col(node), why)
        if isinstance(node, ast.Expression):
            return [node.body]
        if isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                what = "strings are" if isinstance(v, (str, bytes)) else \
                    f"{type(v).__name__} values are"
                raise ExprError(self.col(node), f"{what} not allowed: numbers only")
            return []
        if isinstance(node, ast.Name):
            return []
        if isinstance(node, ast.BinOp):
            if type(node.op) not in _BINOPS:
                sym = {ast.FloorDiv: "//", ast.Mod: "%", ast.MatMult: "@", ast.BitAnd: "&",
                       ast.BitOr: "|", ast.LShift: "<<", ast.RShift: ">>",
                       ast.BitXor: "^"}.get(type(node.op), type(node.op).__name__)
                raise ExprError(self.col(node), f"operator {sym!r} is not allowed")
            return [node.left, node.right]
        if isinstance(node, ast.UnaryOp):
            if not isinstance(node.op, (ast.USub, ast.UAdd)):
                sym = "not" if isinstance(node.op, ast.Not) else "~"
                raise ExprError(self.col(node), f"operator {sym!r} is not allowed")
            return [node.operand]
        if isinstance(node, ast.Compare):
            if len(node.ops) != 1:
                raise ExprError(self.col(node), "chained comparisons are not allowed: "
                                "write one comparison")
            if type(node.ops[0]) not in _COMPARE:
                raise ExprError(self.col(node), "only < <= > >= == != compare")
            return [node.left, node.comparators[0]]
        if isinstance(node, ast.BoolOp):
            raise ExprError(self.col(node), "'and'/'or' are not allowed: combine "
                            "conditions with if_else")
        if isinstance(node, ast.List):
            if not node.elts:
                raise ExprError(self.col(node), "an empty vector")
            return list(node.elts)
        if isinstance(node, ast.Subscript):
            idx = node.slice
            if not (isinstance(idx, ast.Constant) and isinstance(idx.value, int)
                    and not isinstance(idx.value, bool)):
                raise ExprError(self.col(node), "an index must be a constant integer "
                                "(v[0] is the first component)")
            return [node.value]
        if isinstance(node, ast.Call):
            for kind, why in _NOT_ALLOWED.items():  # (lambda: 0)(), x.f(), ...
                if isinstance(node.func, kind):
                    raise ExprError(self.col(node.func), why)
            if not isinstance(node.func, ast.Name):
                raise ExprError(self.col(node), "only the functions listed in "
                                "docs/models-in-yaml.md can be called")
            if node.keywords:
                raise ExprError(self.col(node), "keyword arguments are not allowed")
            self._function(node)  # an unknown function: reported before its arguments
            return list(node.args)
        raise ExprError(self.col(node), f"{type(node).__name__} is not allowed")

    def _function(self, node: ast.Call) -> Function:
        name = node.func.id
        fn = self.scope.functions.get(name)
        if fn is None:
            if name in self.scope.symbols or name in CONSTANTS:
                raise ExprError(self.col(node), f"{name!r} is not a function")
            if name in self.scope.hidden:
                raise ExprError(self.col(node), f"{name!r} {self.scope.hidden[name]}")
            raise ExprError(self.col(node), f"unknown function {name!r}"
                            f"{_did_you_mean(name, list(self.scope.functions))}")
        lo, hi = fn.arity
        n = len(node.args)
        if n < lo or (hi is not None and n > hi):
            want = f"{lo}" if lo == hi else f"at least {lo}" if hi is None else f"{lo}–{hi}"
            raise ExprError(self.col(node), f"{name} takes {want} argument"
                            f"{'s' if want != '1' else ''}, got {n}")
        return fn

    def evaluate(self, order: list[ast.AST]) -> Value:
        values: dict[int, Value] = {}
        for node in order:
            values[id(node)] = self._node(node, values)
        return values[id(order[-1])]

    def _node(self, node: ast.AST, values: dict[int, Value]) -> Value:
        col = node  # an error's column, computed only when one is raised
        get = lambda n: values[id(n)]  # noqa: E731
        if isinstance(node, ast.Expression):
            return get(node.body)
        if isinstance(node, ast.Constant):
            try:
                x = float(node.value)
            except OverflowError:
                raise ExprError(col, "number out of range") from None
            if not math.isfinite(x):
                raise ExprError(col, "number out of range")
            return number(x)
        if isinstance(node, ast.Name):
            return self._name(node.id, col)
        if isinstance(node, ast.UnaryOp):
            a = get(node.operand)
            if isinstance(node.op, ast.UAdd):
                return a
            if a.number is not None:
                return number(-a.number)
            return Value(-a.sx, a.size, a.dim)
        if isinstance(node, ast.BinOp):  # errors point at the right operand
            return self._binop(node, get(node.left), get(node.right), node.right)
        if isinstance(node, ast.Compare):
            a, b = get(node.left), get(node.comparators[0])
            if a.size != 1 or b.size != 1:
                raise ExprError(col, "comparisons are between scalars")
            _join(a.dim, b.dim, col, "compare")
            op = type(node.ops[0])
            x, y = a.sx, b.sx
            sx = {ast.Lt: lambda: x < y, ast.LtE: lambda: x <= y, ast.Gt: lambda: x > y,
                  ast.GtE: lambda: x >= y, ast.Eq: lambda: x == y,
                  ast.NotEq: lambda: x != y}[op]()
            return scalar(ca.SX(float(sx)) if isinstance(sx, bool) else sx,
                          dims.DIMENSIONLESS)
        if isinstance(node, ast.List):
            items = [get(e) for e in node.elts]
            for e, v in zip(node.elts, items, strict=True):
                if v.size != 1:
                    raise ExprError(e, "a vector's components must be scalars")
            dim = items[0].dim
            for e, v in zip(node.elts[1:], items[1:], strict=True):
                try:
                    dim = _join(dim, v.dim, e, "mix")
                except ExprError:
                    dim = None  # a vector of mixed units: unknown, not wrong
            sx = ca.vertcat(*[v.sx for v in items])
            return vector(ca.SX(sx), None if dim is ANY else dim)
        if isinstance(node, ast.Subscript):
            v = get(node.value)
            i = node.slice.value
            if v.size == 1:
                raise ExprError(col, "only a vector can be indexed")
            if not 0 <= i < v.size:
                raise ExprError(col, f"index {i} out of range for a {v.size}-vector "
                                f"(indices 0–{v.size - 1})")
            return scalar(v.sx[i], v.dim)
        if isinstance(node, ast.Call):
            fn = self._function(node)
            args = [get(a) for a in node.args]
            try:
                return fn.apply(args, col)
            except ExprError:
                raise
            except SpecError:
                raise
            except Exception as exc:  # noqa: BLE001 - CasADi's own refusal, worded
                raise ExprError(col, f"{fn.name}: {type(exc).__name__}: "
                                f"{' '.join(str(exc).split())[:200]}") from None
        raise ExprError(col, f"{type(node).__name__} is not allowed")  # pragma: no cover

    def _name(self, name: str, col: int) -> Value:
        if name in self.scope.symbols:
            return self.scope.symbols[name]
        if name in CONSTANTS:
            return number(CONSTANTS[name])
        if name in self.scope.functions:
            raise ExprError(col, f"{name!r} is a function: call it, {name}(...)")
        if name in self.scope.hidden:
            raise ExprError(col, f"{name!r} {self.scope.hidden[name]}")
        where = f" in {self.scope.where}" if self.scope.where else ""
        raise ExprError(col, f"unknown symbol {name!r}{where}"
                        f"{_did_you_mean(name, self.scope.names())}")

    def _binop(self, node: ast.BinOp, a: Value, b: Value, col: int) -> Value:
        op = type(node.op)
        sym = _BINOPS[op]
        if a.number is not None and b.number is not None:  # fold numbers
            x, y = a.number, b.number
            try:
                r = {ast.Add: lambda: x + y, ast.Sub: lambda: x - y,
                     ast.Mult: lambda: x * y, ast.Div: lambda: x / y,
                     ast.Pow: lambda: x ** y}[op]()
            except ZeroDivisionError:
                raise ExprError(col, "division by zero") from None
            except OverflowError:
                raise ExprError(col, "number out of range") from None
            if isinstance(r, complex) or not math.isfinite(r):
                raise ExprError(col, "number out of range (or not real)")
            return number(r)
        if op in (ast.Add, ast.Sub):
            if a.size != b.size:
                raise ExprError(col, f"cannot {'add' if op is ast.Add else 'subtract'} "
                                f"{_shape(a)} and {_shape(b)}")
            dim = _join(a.dim, b.dim, col, "add" if op is ast.Add else "subtract")
            sx = a.sx + b.sx if op is ast.Add else a.sx - b.sx
            return Value(sx, a.size, dim)
        if op is ast.Mult:
            if a.size != 1 and b.size != 1:
                raise ExprError(col, f"cannot multiply {_shape(a)} and {_shape(b)}: use "
                                "dot(a, b) or cross(a, b)")
            return Value(a.sx * b.sx, max(a.size, b.size), _dim_mul(a.dim, b.dim))
        if op is ast.Div:
            if b.size != 1:
                raise ExprError(col, f"cannot divide by {_shape(b)}")
            return Value(a.sx / b.sx, a.size, _dim_mul(a.dim, b.dim, divide=True))
        # power
        if a.size != 1 or b.size != 1:
            raise ExprError(col, f"'{sym}' takes scalars")
        if b.number is not None:
            if a.dim in (None, ANY):
                dim = a.dim
            else:
                dim = dims.power(a.dim, b.number)
                if dim is None:  # m^(1/3): a unit dde does not write
                    _dimensionless(a, col, "the base of a power that is not a whole or "
                                   "half one")
                    dim = dims.DIMENSIONLESS
        else:
            _dimensionless(b, col, "an exponent")
            _dimensionless(a, col, "the base of a symbolic power")
            dim = dims.DIMENSIONLESS if a.dim is not ANY else ANY
        return Value(a.sx ** b.sx, 1, dim)


def _shape(v: Value) -> str:
    return "a scalar" if v.size == 1 else f"a {v.size}-vector"


def parse(text, scope: Scope, field: str, limits: ExpressionLimits | None = None,
          expect: str | None = None) -> Value:
    """The :class:`Value` of the expression ``text``; :class:`SpecError` naming ``field``
    and the column otherwise. ``expect``: "scalar" or "vector" (None: either)."""
    limits = limits or DEFAULT_LIMITS
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise SpecError(field, "must be an expression (text or a number)",
                        _quote(repr(text)) if not isinstance(text, (list, dict)) else
                        type(text).__name__)
    if not isinstance(text, str):
        if not math.isfinite(float(text)):
            raise SpecError(field, "must be a finite number", text)
        out = number(float(text))
    else:
        try:
            out = _parse_text(text, scope, limits)
        except ExprError as exc:
            raise SpecError(field, f"column {exc.col}: {exc.message}", _quote(text)) \
                from None
    if expect == "scalar" and out.size != 1:
        raise SpecError(field, f"must be a scalar, got a {out.size}-vector", _quote(text))
    if expect == "vector" and out.size == 1:
        raise SpecError(field, "must be a vector [a, b] or [a, b, c]", _quote(text))
    return out


def _parse_text(text: str, scope: Scope, limits: ExpressionLimits) -> Value:
    if not text.strip():
        raise ExprError(1, "empty expression")
    prepared, cols = _prepare(text, limits)
    # Python builds the tree of a chain a + b + c ... recursively, 3 levels per unit of the
    # recursion limit: a limit that covers the longest chain this text can hold (half
    # its characters), capped (60 000 levels measured safe on an 8 MB thread stack)
    old = sys.getrecursionlimit()
    need = min(RECURSION_CAP, max(old, len(prepared) // 6 + 1000))
    try:
        if need > old:
            sys.setrecursionlimit(need)
        tree = ast.parse(prepared, mode="eval")
    except SyntaxError as exc:
        where = _Parser(scope, limits, cols).column((exc.offset or 1) - 1)
        raise ExprError(min(where, max(len(text), 1)), f"syntax error: {exc.msg}") from None
    except (MemoryError, RecursionError):
        raise ExprError(1, f"too deeply nested for the parser (limits.expression_depth = "
                        f"{limits.depth})") from None
    except ValueError as exc:  # an integer of more than 4300 digits
        raise ExprError(1, " ".join(str(exc).split())[:200]) from None
    finally:
        if need > old:
            sys.setrecursionlimit(old)
    p = _Parser(scope, limits, cols)
    try:
        return p.evaluate(p.check(tree))
    except ExprError as exc:  # the column of the node it names
        if not isinstance(exc.col, int):
            raise ExprError(p.col(exc.col), exc.message) from None
        raise


def _quote(text) -> str:
    text = str(text)
    return text if len(text) <= 120 else text[:119] + "…"


def check_dimension(value: Value, want, field: str, what: str, text=None) -> None:
    """SpecError naming ``field`` when ``value``'s dimension is known and differs from
    ``want`` (a Dim; None: nothing to check)."""
    if want is None or value.dim in (None, ANY) or value.dim == want:
        return
    raise SpecError(field, f"{what} has the unit [{dims.format_dim(value.dim)}], not "
                    f"[{dims.format_dim(want)}]", _quote(text) if text is not None else None)

"""Printing CasADi expressions as infix text and LaTeX (never on the hot path)."""

from __future__ import annotations

import casadi as ca

_BINARY = {ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_MUL: "\\,", ca.OP_DIV: "/"}
_UNARY = {ca.OP_SIN: "\\sin", ca.OP_COS: "\\cos", ca.OP_TAN: "\\tan", ca.OP_EXP: "\\exp",
          ca.OP_LOG: "\\log", ca.OP_ATAN: "\\arctan", ca.OP_TANH: "\\tanh",
          ca.OP_SQRT: "\\sqrt"}


def to_latex(expr: ca.SX) -> str:
    """LaTeX of a scalar SX expression (symbols printed by name)."""
    expr = ca.simplify(ca.SX(expr))
    if expr.numel() != 1:
        return " \\\\ ".join(to_latex(expr[i]) for i in range(expr.numel()))
    return _node(expr.scalar() if hasattr(expr, "scalar") else expr)


def _node(e) -> str:
    e = ca.SX(e)
    if e.is_symbolic():
        return _symbol(e.name())
    if e.is_constant():
        v = float(e)
        return f"{v:g}"
    op = e.op()
    args = [_node(e.dep(i)) for i in range(e.n_dep())]
    if op == ca.OP_NEG:
        return f"-\\left({args[0]}\\right)"
    if op == ca.OP_TWICE:
        return f"2\\,{args[0]}"
    if op == ca.OP_SQ:
        return f"\\left({args[0]}\\right)^{{2}}"
    if op == ca.OP_POW or op == ca.OP_CONSTPOW:
        return f"\\left({args[0]}\\right)^{{{args[1]}}}"
    if op == ca.OP_DIV:
        return f"\\frac{{{args[0]}}}{{{args[1]}}}"
    if op in _BINARY:
        return f"\\left({args[0]} {_BINARY[op]} {args[1]}\\right)"
    if op == ca.OP_SQRT:
        return f"\\sqrt{{{args[0]}}}"
    if op in _UNARY:
        return f"{_UNARY[op]}\\left({args[0]}\\right)"
    return f"\\operatorname{{op{op}}}\\left({', '.join(args)}\\right)"


def _symbol(name: str) -> str:
    greek = {"theta", "phi", "beta", "alpha", "delta", "lambda", "mu", "gamma", "sigma", "eta"}
    base, dot = (name[:-4], True) if name.endswith("_dot") else (name, False)
    head, _, sub = base.partition("_")
    s = f"\\{head}" if head in greek else head
    if sub:
        s += f"_{{{sub}}}"
    return f"\\dot{{{s}}}" if dot else s

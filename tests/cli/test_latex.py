"""``dde equations --latex``: the matrix form 2.29 as LaTeX that renders, with short lines
and named entries that mean what the derivation says."""

from __future__ import annotations

import io
import random

import casadi as ca
import pytest
import sympy as sp
from matplotlib.mathtext import math_to_image

from dde.cli import latex as tex
from dde.mechanics import derive
from dde.models import get_model


def _equations(name: str) -> tex.LatexEquations:
    entry = get_model(name)
    return tex.matrix_form(derive(entry.build(None)), name)


@pytest.fixture(scope="module")
def pendulum():
    return _equations("pendulum")


@pytest.fixture(scope="module")
def rolling_disk():
    return _equations("rolling_disk")


def test_every_equation_renders_with_mathtext(pendulum, rolling_disk):
    eqs = pendulum.equations() + rolling_disk.equations()
    assert len(eqs) >= 20
    for eq in eqs:
        math_to_image(f"${eq}$", io.BytesIO(), format="png")  # raises on invalid math


def test_the_pendulum_in_matrix_form(pendulum):
    """M = m I, g = (0, m g), A = ∂H/∂q = (2x, 2y) for H = x² + y² − l²; one equation per
    coordinate, each with its input and constraint force."""
    lines = tex.text(pendulum).splitlines()
    assert "M_{11} = m" in lines and "M_{22} = m" in lines
    assert "g_{2} = g m" in lines and not any(ln.startswith("g_{1}") for ln in lines)
    assert "A_{11} = 2 x" in lines and "A_{12} = 2 y" in lines
    assert "M_{12}" not in "\n".join(lines)  # zero entries are left out
    (title, _, motion), = [g for g in pendulum.groups if g[0].startswith("equations of motion")]
    assert [rhs for _, rhs in motion] == ["\\tau_{x} + A_{11}\\,\\lambda_{1}",
                                          "\\tau_{y} + A_{12}\\,\\lambda_{1}"]
    assert motion[1][0] == "M_{22}\\,\\ddot{y} + g_{2} + (b\\dot{q})_{2}"


def test_the_rolling_disk_names_its_nonholonomic_rows(rolling_disk):
    text = tex.text(rolling_disk)
    assert "N_{\\mathrm{roll}_{x}} = - \\dot{\\phi} w_{1} + \\dot{x} = 0" in text
    assert "w_{1} = r \\cos{\\left(\\theta \\right)}" in text  # ẋ = r cos θ φ̇ (2.6)
    assert "\\dot{\\phi}" in text and "\\cos{\\left(\\theta \\right)}" in text


def test_symbol_names():
    assert tex.symbol_latex("theta_dot") == "\\dot{\\theta}"
    assert tex.symbol_latex("m_b") == "m_{b}"
    assert tex.symbol_latex("J_theta") == "J_{\\theta}"
    assert tex.symbol_latex("phi1") == "\\phi_{1}"
    assert tex.symbol_latex("r0") == "r_{0}" and tex.symbol_latex("x1") == "x_{1}"


def _big_expression():
    x = [ca.SX.sym(f"x{i}") for i in range(12)]
    e = 0
    for i in range(12):
        for j in range(i, 12):
            e += ca.sin(x[i] + x[j]) * ca.cos(x[i] - 2 * x[j]) / (1 + x[i] ** 2)
    return x, e


def test_long_equations_are_split_and_mean_the_same():
    """A 78-term sum is cut into named parts of at most 200 characters; substituting the
    names back gives the original expression (checked at random points)."""
    x, e = _big_expression()
    convert, symbols = tex._converter()
    original = convert(e)
    assert len(tex._latex(original)) > 5 * tex.MAX_LINE
    w = sp.numbered_symbols("w_")
    subs, (short,) = tex._shorten([], [original], w)
    assert len(subs) >= 5
    for lhs, rhs in [*subs, (sp.Symbol("e"), short)]:
        assert len(f"{tex._latex(lhs)} = {tex._latex(rhs)}") <= tex.MAX_LINE
    defined = set()
    for sym, rhs in subs:  # each name is defined before it is used
        assert rhs.free_symbols & {s for s, _ in subs} <= defined
        defined.add(sym)
    back = short
    for sym, rhs in reversed(subs):
        back = back.xreplace({sym: rhs})
    rng = random.Random(1)
    for _ in range(3):
        point = {symbols[f"x{i}"]: rng.uniform(-1, 1) for i in range(12)}
        assert abs(float(back.xreplace(point)) - float(original.xreplace(point))) < 1e-9


def test_the_document_compiles_in_structure(pendulum):
    doc = tex.document(pendulum)
    assert doc.startswith("\\documentclass")
    assert doc.count("\\begin{equation*}") == doc.count("\\end{equation*}") == len(
        pendulum.equations())
    assert "\\begin{document}" in doc and doc.rstrip().endswith("\\end{document}")
    assert max(len(line) for line in doc.splitlines()) <= tex.MAX_LINE
    assert doc.count("{") == doc.count("}")

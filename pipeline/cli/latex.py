"""The equations of motion as LaTeX, in the matrix form of thesis 2.29 (``dde equations --latex``).

    M(q) q̈ + C(q, q̇) q̇ + g(q) + b q̇ = B τ + Aᵀ λ                         (2.29)

One equation per coordinate, written with named entries; the entries of M (upper
triangle: M is symmetric), of the velocity terms C q̇, of g, of the damping force b q̇
(∂D/∂q̇, 2.21) and of A = [A_N; A_H] are printed separately, then the constraints H = 0
and N = 0. Common subexpressions of all of them are named w_1, w_2, … (sympy's
``cse``) and any equation still longer than :data:`MAX_LINE` characters has its largest
terms named too, so no line is longer. Every equation is plain math (no environment),
so it renders with matplotlib's mathtext as well as with LaTeX; :func:`document`
wraps them in a compilable article (amsmath only).

The CasADi graphs are converted node by node with memoisation (shared nodes are
converted once), so the size of the output follows the size of the graph, not of its
expanded tree.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

MAX_LINE = 200  # characters per printed equation
MIN_NAMED = 12  # a term named to shorten a line is at least this long (its name is ~7)
GREEK = {"alpha", "beta", "gamma", "delta", "epsilon", "eta", "theta", "lambda", "mu", "nu",
         "rho", "sigma", "tau", "phi", "psi", "omega", "kappa", "xi", "zeta", "chi"}


@dataclass
class LatexEquations:
    """Groups of (left side, right side) LaTeX pairs, each one equation."""

    model: str
    coordinates: list[str]
    # (title words, title formula, [(left side, right side)])
    groups: list[tuple[str, str, list[tuple[str, str]]]] = field(default_factory=list)

    def equations(self) -> list[str]:
        return [f"{lhs} = {rhs}" for _, _, eqs in self.groups for lhs, rhs in eqs]


# --------------------------------------------------------------------------- names
def symbol_latex(name: str) -> str:
    """LaTeX of a CasADi symbol name: ``theta_dot`` → ``\\dot{\\theta}``, ``m_b`` → ``m_{b}``,
    ``lambda_1`` → ``\\lambda_{1}``, ``J_theta`` → ``J_{\\theta}``."""
    dots = 0
    while name.endswith("_dot"):
        name, dots = name[:-4], dots + 1
    head, _, sub = name.partition("_")
    s = _word(head)
    if sub:
        s += "_{" + ",".join(_word(p) for p in sub.split("_")) + "}"
    if dots == 1:
        return f"\\dot{{{s}}}"
    if dots == 2:
        return f"\\ddot{{{s}}}"
    return s


def _word(w: str) -> str:
    if w in GREEK:
        return f"\\{w}"
    base = w.rstrip("0123456789")
    if base and base != w:  # x1 → x_{1}, phi2 → \\phi_{2}, r0 → r_{0}
        return f"{_word(base)}_{{{w[len(base):]}}}"
    if len(w) > 1 and not w.isdigit():
        return f"\\mathrm{{{w}}}"
    return w


# --------------------------------------------------------------------------- CasADi -> sympy
def _converter():
    import sympy as sp

    unary = {ca.OP_SIN: sp.sin, ca.OP_COS: sp.cos, ca.OP_TAN: sp.tan, ca.OP_EXP: sp.exp,
             ca.OP_LOG: sp.log, ca.OP_SQRT: sp.sqrt, ca.OP_ATAN: sp.atan, ca.OP_ASIN: sp.asin,
             ca.OP_ACOS: sp.acos, ca.OP_TANH: sp.tanh, ca.OP_SINH: sp.sinh,
             ca.OP_COSH: sp.cosh, ca.OP_FABS: sp.Abs, ca.OP_SIGN: sp.sign,
             ca.OP_ERF: sp.erf, ca.OP_FLOOR: sp.floor, ca.OP_CEIL: sp.ceiling,
             ca.OP_NEG: lambda a: -a, ca.OP_SQ: lambda a: a**2, ca.OP_TWICE: lambda a: 2 * a,
             ca.OP_INV: lambda a: 1 / a, ca.OP_EXPM1: lambda a: sp.exp(a) - 1,
             ca.OP_LOG1P: lambda a: sp.log(1 + a)}
    binary = {ca.OP_ADD: lambda a, b: a + b, ca.OP_SUB: lambda a, b: a - b,
              ca.OP_MUL: lambda a, b: a * b, ca.OP_DIV: lambda a, b: a / b,
              ca.OP_POW: lambda a, b: a**b, ca.OP_CONSTPOW: lambda a, b: a**b,
              ca.OP_ATAN2: sp.atan2, ca.OP_FMIN: sp.Min, ca.OP_FMAX: sp.Max,
              ca.OP_HYPOT: lambda a, b: sp.sqrt(a**2 + b**2),
              ca.OP_IF_ELSE_ZERO: lambda c, a: sp.Piecewise((a, sp.Ne(c, 0)), (0, True)),
              ca.OP_LT: sp.Lt, ca.OP_LE: sp.Le, ca.OP_EQ: sp.Eq, ca.OP_NE: sp.Ne}
    memo: dict[int, object] = {}
    symbols: dict[str, object] = {}

    def convert(e: ca.SX):
        e = ca.SX(e)
        key = e.element_hash()
        if key in memo:
            return memo[key]
        if e.is_symbolic():
            name = e.name()
            out = symbols.setdefault(name, sp.Symbol(name, real=True))
        elif e.is_constant():
            out = _constant(float(e))
        else:
            op = e.op()
            args = [convert(e.dep(i)) for i in range(e.n_dep())]
            if op in unary:
                out = unary[op](args[0])
            elif op in binary:
                out = binary[op](*args)
            else:
                raise ValueError(f"no LaTeX for CasADi operation {op}")
        memo[key] = out
        return out

    return convert, symbols


def _constant(v: float):
    import sympy as sp

    if float(v).is_integer():
        return sp.Integer(int(v))
    r = sp.nsimplify(v, tolerance=1e-12, rational=True)
    if r.q <= 1000:
        return r
    r = sp.nsimplify(v, [sp.pi], tolerance=1e-12)  # the six-point rims: kπ/3
    return r if len(str(r)) <= 12 else sp.Float(v, 6)


# --------------------------------------------------------------------------- the equations
def matrix_form(eom, model: str) -> LatexEquations:
    """The LaTeX equations of ``eom`` (:class:`dde.mechanics.lagrange.EquationsOfMotion`)."""
    import sympy as sp

    s = eom.system
    convert, _ = _converter()
    n = s.n
    names = s.coordinate_names
    q_sym = [symbol_latex(c) for c in names]
    qdd = [f"\\ddot{{{q}}}" for q in q_sym]
    g_vec = eom.gravity()
    d_vec = ca.gradient(s.dissipation, s.qd)
    cq_vec = eom.bias - g_vec - d_vec  # C q̇: everything of the bias but g and ∂D/∂q̇
    A = eom.A
    n_lambda = A.shape[0]

    def nz(e) -> bool:
        return not ca.simplify(ca.SX(e)).is_zero()

    entries: list[tuple[str, str, str, object]] = []  # (title, formula, lhs, sympy expr)
    for i in range(n):
        for j in range(i, n):
            if nz(eom.M[i, j]):
                entries.append(("mass matrix, symmetric", "M_{ji} = M_{ij}",
                                f"M_{{{i + 1}{_sep(n)}{j + 1}}}", convert(eom.M[i, j])))
    for i in range(n):
        if nz(cq_vec[i]):
            entries.append(("velocity terms (Christoffel symbols, 2.30)",
                            "C(q, \\dot{q})\\,\\dot{q}",
                            f"(C\\dot{{q}})_{{{i + 1}}}", convert(cq_vec[i])))
    for i in range(n):
        if nz(g_vec[i]):
            entries.append(("potential forces", "g = \\partial U/\\partial q",
                            f"g_{{{i + 1}}}", convert(g_vec[i])))
    for i in range(n):
        if nz(d_vec[i]):
            entries.append(("damping forces", "b\\,\\dot{q} = \\partial D/\\partial \\dot{q}",
                            f"(b\\dot{{q}})_{{{i + 1}}}", convert(d_vec[i])))
    for k in range(n_lambda):
        for i in range(n):
            if nz(A[k, i]):
                entries.append(("constraint matrix", "A = [A_N; A_H]",
                                f"A_{{{k + 1}{_sep(n)}{i + 1}}}", convert(A[k, i])))
    B_q = not isinstance(eom.Bu, ca.DM) and not ca.SX(eom.Bu).is_constant()
    if B_q:  # inputs by virtual power: B(q) printed entry by entry
        for i in range(n):
            for j in range(eom.Bu.shape[1]):
                if nz(eom.Bu[i, j]):
                    entries.append(("input matrix (inputs by virtual power)",
                                    "B(q) = \\partial w/\\partial \\dot{q}",
                                    f"B_{{{i + 1}{_sep(n)}{j + 1}}}", convert(eom.Bu[i, j])))
    for c in s.holonomic:
        entries.append(("holonomic constraints", "H(q) = 0", f"H_{{{symbol_latex(c.name)}}}",
                        convert(c.expression)))
    for c in s.nonholonomic:
        entries.append(("nonholonomic constraints", "N(q, \\dot{q}) = 0",
                        f"N_{{{symbol_latex(c.name)}}}", convert(c.expression)))

    entries = [(t, f, lhs, _simplify(_tidy(e))) for t, f, lhs, e in entries]
    entries = [x for x in entries if x[3] != 0 or x[0].endswith("constraints")]
    exprs = [e for *_, e in entries]
    w = sp.numbered_symbols("w_")
    replacements, reduced = sp.cse(exprs, symbols=w, optimizations="basic", order="none")
    subs, reduced = _shorten(replacements, reduced, w)

    kept = [(x, e) for x, e in zip(entries, reduced, strict=True)
            if e != 0 or x[0].endswith("constraints")]  # zero once the names are in
    entries, reduced = [x for x, _ in kept], [e for _, e in kept]

    # the equations of motion, one per coordinate
    have = {lhs for _, _, lhs, _ in entries}
    Bu = None if B_q else eom.Bu if isinstance(eom.Bu, ca.DM) else ca.evalf(eom.Bu)
    inputs = s.input_names
    motion, rows = [], []
    for i in range(n):
        left = [f"M_{{{min(i, j) + 1}{_sep(n)}{max(i, j) + 1}}}\\,{qdd[j]}" for j in range(n)
                if f"M_{{{min(i, j) + 1}{_sep(n)}{max(i, j) + 1}}}" in have]
        for sym in (f"(C\\dot{{q}})_{{{i + 1}}}", f"g_{{{i + 1}}}", f"(b\\dot{{q}})_{{{i + 1}}}"):
            if sym in have:
                left.append(sym)
        if Bu is None:
            right = [f"B_{{{i + 1}{_sep(n)}{j + 1}}}\\,{symbol_latex(inputs[j])}"
                     for j in range(len(inputs)) if f"B_{{{i + 1}{_sep(n)}{j + 1}}}" in have]
        else:
            right = [symbol_latex(inputs[j]) if float(Bu[i, j]) == 1.0 else
                     f"{_num(float(Bu[i, j]))}\\,{symbol_latex(inputs[j])}"
                     for j in range(Bu.shape[1]) if float(Bu[i, j]) != 0.0]
        right += [f"A_{{{k + 1}{_sep(n)}{i + 1}}}\\,\\lambda_{{{k + 1}}}" for k in range(n_lambda)
                  if f"A_{{{k + 1}{_sep(n)}{i + 1}}}" in have]
        lhs, rhs = " + ".join(left) or "0", " + ".join(right) or "0"
        if len(lhs) + len(rhs) + 3 > MAX_LINE:  # name the row sums, print them below
            mq, al = f"(M\\ddot{{q}})_{{{i + 1}}}", f"(A^{{T}}\\lambda)_{{{i + 1}}}"
            m_terms = [t for t in left if t.startswith("M_")]
            a_terms = [t for t in right if t.startswith("A_")]
            rows += _row_sum(mq, m_terms) + _row_sum(al, a_terms)
            lhs = " + ".join([mq] * bool(m_terms) + [t for t in left if t not in m_terms])
            rhs = " + ".join([t for t in right if t not in a_terms] + [al] * bool(a_terms))
        motion.append((lhs or "0", rhs or "0"))

    out = LatexEquations(model, list(names))
    out.groups.append(("equations of motion (2.29), one per coordinate",
                       "q = (" + ", ".join(q_sym) + ")", motion))
    if rows:
        out.groups.append(("row sums of the long equations", "(M\\ddot{q})_{i}, "
                           "(A^{T}\\lambda)_{i}", rows))
    groups: dict[tuple[str, str], list[tuple[str, str]]] = {}
    for (title, formula, lhs, _), e in zip(entries, reduced, strict=True):
        rhs = _latex(e)
        if title.endswith("constraints"):
            groups.setdefault((title, formula), []).append((lhs, f"{rhs} = 0"))
        else:
            groups.setdefault((title, formula), []).append((lhs, rhs))
    out.groups += [(t, f, items) for (t, f), items in groups.items()]
    if subs:
        out.groups.append(("common subexpressions", "w_{i}",
                           [(_latex(a), _latex(b)) for a, b in subs]))
    return out


def _row_sum(name: str, terms: list[str]) -> list[tuple[str, str]]:
    """``name = t1 + t2 + …``, cut into partial sums name^{(k)} where it is too long."""
    if not terms:
        return []
    if len(name) + 3 + len(" + ".join(terms)) <= MAX_LINE:
        return [(name, " + ".join(terms))]
    chunks, cur = [], []
    for t in terms:
        if cur and len(" + ".join([*cur, t])) > MAX_LINE - 40:
            chunks.append(cur)
            cur = []
        cur.append(t)
    chunks.append(cur)
    parts = [f"{name}^{{({k + 1})}}" for k in range(len(chunks))]
    return [(name, " + ".join(parts))] + [(p, " + ".join(c)) for p, c in
                                          zip(parts, chunks, strict=True)]


def _sep(n: int) -> str:
    return "," if n >= 10 else ""


def _num(v: float) -> str:
    return f"{v:g}"


def _tidy(e):
    """Cheap algebraic tidying: rational constants, like terms collected."""
    import sympy as sp

    floats = {f: _constant(float(f)) for f in e.atoms(sp.Float)}
    return e.xreplace(floats) if floats else e


SIMPLIFY_OPS = 80  # entries up to this many operations get sympy's trigsimp


def _simplify(e):
    """trigsimp for small entries (sin² + cos² = 1 of the six-point rims); larger ones are
    only tidied, the cost of trigsimp grows too fast with size."""
    import sympy as sp

    if sp.count_ops(e) > SIMPLIFY_OPS:
        return e
    return sp.factor_terms(sp.trigsimp(e))


def _latex(e) -> str:
    import sympy as sp

    names = {a: symbol_latex(a.name) for a in e.free_symbols if not a.name.startswith("w_")}
    names.update({a: f"w_{{{int(a.name[2:]) + 1}}}" for a in e.free_symbols
                  if a.name.startswith("w_")})
    return sp.latex(e, symbol_names=names, mul_symbol=None, fold_short_frac=False)


def _shorten(replacements, reduced, w):
    """Name terms of every equation whose LaTeX is longer than MAX_LINE until none is:
    the largest sub-term that fits, or the first half of a long sum or product (each
    step replaces part of the expression by a new symbol, so it ends)."""
    import sympy as sp

    budget = MAX_LINE - 24  # room for the left side, "(C\\dot{q})_{12} = " and " = 0"
    subs = list(replacements)

    est: dict = {}

    def size(e) -> int:
        return len(_latex(e))

    def estimate(e) -> int:
        """The length of e's LaTeX, estimated bottom-up (memoised: linear in the tree)."""
        if e in est:
            return est[e]
        if e.is_Symbol:
            n = len(symbol_latex(e.name)) if not e.name.startswith("w_") else 7
        elif e.is_Atom:
            n = len(str(e)) + 6
        else:
            inner = [estimate(a) + (13 if a.is_Add else 0) for a in e.args]
            n = sum(inner) + 3 * (len(inner) - 1) + (14 if e.is_Function else 2)
        est[e] = n
        return n

    def step(e):
        """(part, parent): a sub-term to name, or the first half of ``parent``'s terms."""
        terms = [a for a in sp.preorder_traversal(e) if a is not e and not a.is_Atom]
        fit = sorted((a for a in terms if MIN_NAMED <= estimate(a) <= 2 * budget),
                     key=estimate, reverse=True)
        for a in fit[:20]:  # the largest that really fits
            if MIN_NAMED <= size(a) <= budget:
                return a, None
        sums = [a for a in (e, *terms) if (a.is_Add or a.is_Mul) and len(a.args) > 2]
        for parent in sorted(sums, key=estimate, reverse=True):
            half = parent.func(*parent.args[: len(parent.args) // 2])
            if estimate(half) >= MIN_NAMED:
                return half, parent
        return e, None

    def shorten(e):
        n = size(e)
        while n > budget:
            part, parent = step(e)
            if part is e and parent is None:
                break
            sym = next(w)
            if parent is None:
                new = e.xreplace({part: sym})
            else:
                rest = parent.args[len(parent.args) // 2:]
                new = e.xreplace({parent: parent.func(sym, *rest)})
            n_new = size(new)
            if n_new >= n:  # no progress (a guard: every step names a longer term)
                break
            subs.append((sym, part))
            e, n = new, n_new
        return e

    reduced = [shorten(e) for e in reduced]
    i = 0
    while i < len(subs):  # subexpressions named here are shortened in turn
        sym, e = subs[i]
        subs[i] = (sym, shorten(e))
        i += 1
    return _define_before_use(subs), reduced


def _define_before_use(subs):
    """Order the named subexpressions so that each uses only names defined above it."""
    defs = dict(subs)
    done: dict = {}

    def visit(sym):
        if sym in done:
            return
        done[sym] = None  # mark first: the definitions form no cycle
        for dep in sorted(defs[sym].free_symbols & defs.keys(), key=lambda a: a.name):
            visit(dep)
        ordered.append((sym, defs[sym]))

    ordered: list = []
    for sym, _ in subs:
        visit(sym)
    return ordered


# --------------------------------------------------------------------------- output
def text(eqs: LatexEquations) -> str:
    """One equation per line, each group under a LaTeX comment (``dde equations --latex``)."""
    lines = [f"% {eqs.model}: M(q) \\ddot{{q}} + C(q, \\dot{{q}}) \\dot{{q}} + g(q) + b \\dot{{q}}"
             " = B \\tau + A^{T} \\lambda   (thesis 2.29)"]
    for title, formula, items in eqs.groups:
        lines.append(f"% {title}: {formula}")
        lines += [f"{lhs} = {rhs}" for lhs, rhs in items]
    return "\n".join(lines)


def document(eqs: LatexEquations) -> str:
    """A compilable LaTeX article (amsmath, geometry) holding every equation."""
    lines = ["\\documentclass[10pt]{article}", "\\usepackage[T1]{fontenc}",
             "\\usepackage{amsmath}", "\\usepackage[landscape,margin=1.5cm]{geometry}",
             "\\allowdisplaybreaks", "\\begin{document}",
             f"\\section*{{Equations of motion: \\texttt{{{_tex_text(eqs.model)}}}}}",
             "Matrix form (thesis 2.29), derived by dde:",
             "\\[ M(q)\\,\\ddot{q} + C(q,\\dot{q})\\,\\dot{q} + g(q) + b\\,\\dot{q} = B\\,\\tau"
             " + A^{T}\\lambda \\]"]
    for title, formula, items in eqs.groups:
        lines.append(f"\\subsection*{{{title[0].upper()}{title[1:]}: ${formula}$}}")
        for lhs, rhs in items:
            lines += ["\\begin{equation*}", f"{lhs} = {rhs}", "\\end{equation*}"]
    lines.append("\\end{document}")
    return "\n".join(lines) + "\n"


def _tex_text(s: str) -> str:
    return s.replace("_", "\\_")

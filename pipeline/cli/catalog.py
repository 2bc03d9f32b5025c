"""What ``dde list`` and ``dde equations`` print."""

from __future__ import annotations

import casadi as ca

LISTS = ("models", "terrains", "controllers", "formulations", "solvers")


def describe(what: str) -> str:
    if what not in LISTS:
        raise KeyError(what)
    return globals()[f"_{what}"]()


def _models() -> str:
    from pipeline.models import MODELS, model_names

    out = []
    for name in model_names():
        e = MODELS[name]
        s = e.build(_flat_terrain() if e.uses_terrain else None)
        origin = MODELS.origin(name)
        source = f"thesis {e.equations}" if origin == "dde" else f"plugin {origin}"
        out.append(f"{name}: {e.description} ({source})")
        out.append(f"  coordinates: {', '.join(s.coordinate_names)}")
        out.append(f"  inputs: {', '.join(s.input_names) or '-'};  default formulation "
                   f"{e.default_formulation}; terrain: {'yes' if e.uses_terrain else 'no'}")
        for p in s.parameters:
            if p.name.startswith("terrain_"):
                continue
            flag = "  [assumed]" if p.assumed else ""
            out.append(f"    {p.name:>18} = {p.default:<10g} {p.unit:<8} {p.description}"
                       f" ({p.source or 'thesis'}){flag}")
    for name, why in sorted(MODELS.broken.items()):
        out.append(f"{name}: BROKEN PLUGIN, not loaded: {why}")
    return "\n".join(out)


def _flat_terrain():
    from pipeline.terrain import terrain_from_spec

    return terrain_from_spec({"type": "flat"})


def _terrains() -> str:
    from pipeline.terrain import describe_types

    out = []
    for t in describe_types():
        out.append(f"{t['name']}: {t.get('description', '')} (thesis {t.get('equation', '-')})")
        for p in t.get("parameters", []):
            out.append(f"    {p.get('name')}: default {p.get('default')} {p.get('unit', '')}")
    return "\n".join(out)


def _controllers() -> str:
    from pipeline.controllers import CONTROLLERS

    out = []
    for name, cls in CONTROLLERS.items():
        doc = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
        origin = CONTROLLERS.origin(name)
        source = f"thesis {cls.equations}" if origin == "dde" else f"plugin {origin}"
        out.append(f"{name}: {doc} ({source})")
        for f in cls.describe():
            default = "required" if f["required"] else f"= {f['default']!r}"
            out.append(f"    {f['name']:>18} {default:<24} {f['unit']:<10} {f['description']}")
    return "\n".join(out)


def _formulations() -> str:
    from pipeline.mechanics.formulations import FORMULATION_DOCS, FORMULATIONS

    out = []
    for name, fn in FORMULATIONS.items():
        d = FORMULATION_DOCS[name]
        gains = ", ".join(f"{k}={v}" for k, v in d["gains"].items()) or "none"
        first = (fn.build.__doc__ or "").strip().splitlines()[0]
        out.append(f"{name}: {first} [thesis {d['equations']}; gains {gains}]")
    return "\n".join(out)


def _solvers() -> str:
    from pipeline.simulate.integrators import SOLVER_DOCS

    return "\n".join(f"{k}: {v}" for k, v in SOLVER_DOCS.items())


def equations(model: str, latex: bool = False, document: bool = False) -> str:
    """The derived equations of ``model`` as text; with ``latex`` one LaTeX equation per
    line in the matrix form 2.29 (:mod:`pipeline.mechanics.latex`), with ``document`` a
    compilable LaTeX article of them."""
    from pipeline.mechanics import derive
    from pipeline.models import get_model

    entry = get_model(model)
    s = entry.build(_flat_terrain() if entry.uses_terrain else None)
    e = derive(s)
    if latex or document:
        from pipeline.cli import latex as tex

        eqs = tex.matrix_form(e, model)
        return tex.document(eqs) if document else tex.text(eqs)
    fmt = _plain
    lines = [f"{model}: M(q) q̈ + C(q, q̇) q̇ + g(q) + ∂D/∂q̇ = B τ + Aᵀ λ   (thesis 2.29)"]
    lines.append(f"q = ({', '.join(s.coordinate_names)})")
    for i, c in enumerate(s.coordinate_names):
        lhs = " + ".join(f"[{fmt(e.M[i, j])}] {s.coordinate_names[j]}''"
                         for j in range(s.n) if not e.M[i, j].is_zero())
        lines.append(f"  ({c}) {lhs} + [{fmt(e.bias[i])}] = "
                     + (f"tau_{c}" if c in s.input_coordinates else "0")
                     + _constraint_force(e, i, fmt))
    for c in s.holonomic:
        lines.append(f"  H {c.name}: {fmt(c.expression)} = 0   {c.description}")
    for c in s.nonholonomic:
        lines.append(f"  N {c.name}: {fmt(c.expression)} = 0   {c.description}")
    return "\n".join(lines)


def _constraint_force(e, i: int, fmt) -> str:
    A = e.A
    terms = [f"[{fmt(A[k, i])}] lambda_{k + 1}" for k in range(A.shape[0]) if not A[k, i].is_zero()]
    return (" + " + " + ".join(terms)) if terms else ""


def _plain(expr) -> str:
    return str(ca.simplify(expr)).replace("sq(", "sqr(")



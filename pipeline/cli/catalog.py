"""What ``dde list`` and ``dde equations`` print."""

from __future__ import annotations

import casadi as ca

LISTS = ("models", "terrains", "controllers", "formulations", "solvers", "experiments")


def describe(what: str) -> str:
    if what not in LISTS:
        raise KeyError(what)
    return globals()[f"_{what}"]()


def _models() -> str:
    from dde.errors import SpecError
    from dde.models import MODELS, model_names

    out = []
    for name in model_names():
        origin = MODELS.origin(name)
        try:
            out += _model_lines(name, MODELS[name], origin)
        except SpecError as exc:  # a plugin's model file that does not declare a model
            out.append(f"{name}: BROKEN MODEL FILE, not usable: {exc}")
        except Exception as exc:  # noqa: BLE001 - a plugin's failure is listed, not fatal
            if origin == "dde":
                raise
            out.append(_broken(name, f"{origin}: {type(exc).__name__}: {exc}"))
    out += [_broken(name, why) for name, why in sorted(MODELS.broken.items())]
    return "\n".join(out)


def _broken(name: str, why: str) -> str:
    return f"{name}: BROKEN PLUGIN, not loaded: {' '.join(str(why).split())[:500]}"


def _model_lines(name: str, e, origin: str) -> list[str]:
    s = e.build(_flat_terrain() if e.uses_terrain else None)
    source = f"thesis {e.equations}" if origin == "dde" else f"plugin {origin}"
    if getattr(e, "source", ""):  # a model file (pipeline/models/declared.py)
        thesis = f"thesis {e.equations}, " if e.equations not in ("", "-") else ""
        source = (f"{thesis}model file {e.source}" if origin == "dde"
                  else f"plugin {origin}, model file {e.source}")
    out = [f"{name}: {e.description} ({source})",
           f"  coordinates: {', '.join(s.coordinate_names)}",
           f"  inputs: {', '.join(s.input_names) or '-'};  default formulation "
           f"{e.default_formulation}; terrain: {'yes' if e.uses_terrain else 'no'}"]
    if e.default_gains:  # they replace the formulations' defaults of the same name
        out.append("  default gains (any formulation that has them): " + ", ".join(
            f"{k} = {v:g}" for k, v in e.default_gains.items()))
    for p in s.parameters:
        if p.name.startswith("terrain_"):
            continue
        flag = "  [assumed]" if p.assumed else ""
        out.append(f"    {p.name:>18} = {p.default:<10g} {p.unit:<8} {p.description}"
                   f" ({p.source or 'thesis'}){flag}")
    return out


def _flat_terrain():
    from dde.terrain import terrain_from_spec

    return terrain_from_spec({"type": "flat"})


def _terrains() -> str:
    from dde.terrain import describe_types
    from dde.terrain.base import TERRAINS

    out = ["  (spec section terrain: {type: NAME, KEY: value}; every numeric parameter is a "
           "symbolic input of the compiled model)"]
    for t in describe_types():
        origin = f"thesis {t.get('equation', '-')}" if t.get("equation", "-") != "-" \
            else "not in the thesis"
        out.append(f"{t['name']}: {t.get('description', '')} ({origin})")
        if t.get("formula"):
            out.append(f"    {t['formula']}")
        for p in t.get("parameters", []):
            default = f"= {p.get('default')!r}"
            out.append(f"    {p.get('name'):>18} {default:<24} {p.get('unit') or '-':<10} "
                       f"{p.get('description', '')}")
    out += [_broken(name, why) for name, why in sorted(TERRAINS.broken.items())]
    return "\n".join(out)


def _controllers() -> str:
    from dde.controllers import CONTROLLERS

    out = []
    for name, cls in CONTROLLERS.items():
        origin = CONTROLLERS.origin(name)
        try:
            doc = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
            source = f"thesis {cls.equations}" if origin == "dde" else f"plugin {origin}"
            lines = [f"{name}: {doc} ({source})"]
            fields = cls.describe()
            for f in fields:
                default = "required" if f["required"] else f"= {f['default']!r}"
                lines.append(f"    {f['name']:>18} {default:<24} {f['unit']:<10} "
                             f"{f['description']}")
            if any(f["name"] == "reference" for f in fields):
                from dde.control.reference import describe_references

                lines += describe_references()
        except Exception as exc:  # noqa: BLE001 - a plugin's failure is listed, not fatal
            if origin == "dde":
                raise
            lines = [_broken(name, f"{origin}: {type(exc).__name__}: {exc}")]
        out += lines
    out += [_broken(name, why) for name, why in sorted(CONTROLLERS.broken.items())]
    return "\n".join(out)


GAIN_DOCS = {  # the stabilization gains of the formulations (all rates, 1/s)
    "alpha": ("1/s", "holonomic damping: Ḧ + 2αḢ + β²H = 0 (3.11)"),
    "beta": ("1/s", "holonomic stiffness: Ḧ + 2αḢ + β²H = 0 (3.11)"),
    "gamma": ("1/s", "nonholonomic: Ṅ + γN = 0 (3.12)"),
    "sigma": ("1/s", "holonomic at velocity level: Ċ + σC = 0 (3.17)"),
}


YUN_SARKAR_GAINS = {  # 3.17: sigma on H at velocity level, gamma on the whole set
    "sigma": "holonomic at velocity level: Ḣ + σH = 0 (3.17)",
    "gamma": "Baumgarte on the velocity-level set, holonomic ones included: "
             "Ḧ + (σ+γ)Ḣ + γσH = 0, Ṅ + γN = 0 (0: the pure method)",
}


def _formulations() -> str:
    from dde.mechanics.formulations import FORMULATION_DOCS, FORMULATIONS

    out = ["  (spec section formulation: {method: NAME, GAIN: value}; default: the model's "
           "formulation)",
           "  A gain's value: the spec's (formulation.GAIN), else the model's default gain of "
           "that name (dde list models), else the formulation's default below; run.json "
           "records each gain that acts, its value and where it came from "
           "(formulation_gains). yun_sarkar's gamma acts on the holonomic constraints too: "
           "with sigma = gamma = 5 (the pendulum's defaults) a holonomic system follows "
           "H'' + 10 H' + 25 H = 0, exactly Baumgarte's alpha = beta = 5."]
    for name, fn in FORMULATIONS.items():
        d = FORMULATION_DOCS[name]
        first = (fn.build.__doc__ or "").strip().splitlines()[0]
        solvers = "idas only (an implicit DAE)" if name == "gear" else "any (an ODE)"
        out.append(f"{name}: {first} [thesis {d['equations']}; solvers: {solvers}]")
        if not d["gains"]:
            out.append(f"    {'(no gains)':>18}")
        for gain, default in d["gains"].items():
            unit, what = GAIN_DOCS.get(gain, ("", ""))
            if name == "yun_sarkar":
                what = YUN_SARKAR_GAINS.get(gain, what)
            out.append(f"    {gain:>18} {'= ' + repr(default):<24} {unit:<10} {what}")
    return "\n".join(out)


SOLVER_KEYS = {  # solver: section keys -> (unit, meaning); defaults from the schema
    "method": ("-", "the integrator, one of the methods below"),
    "rtol": ("-", "relative tolerance, 0 < rtol < 1"),
    "atol": ("-", "absolute tolerance (state units), 0 < atol < 1"),
    "max_step": ("s", "largest step; 0 = no cap, else at least 1e-9 s"),
    "max_residual": ("-", "largest constraint residual |H|, |N| (their units) before "
                     "the run stops as failed (exit 3)"),
    "compile": ("-", "gcc-compiled right-hand side: auto (cached library, else the VM), "
                "always, never"),
}


def _solvers() -> str:
    from dde.simulate.integrators import SOLVER_DOCS
    from dde.spec.schema import SolverSection

    out = [f"{k}: {v}" for k, v in SOLVER_DOCS.items()]
    out.append("  (spec section solver: {KEY: value}, every key optional)")
    for key, field in SolverSection.model_fields.items():
        unit, what = SOLVER_KEYS.get(key, ("", field.description or ""))
        out.append(f"    {key:>18} {'= ' + repr(field.default):<24} {unit:<10} {what}")
    return "\n".join(out)


def _experiments() -> str:
    """The shipped thesis experiments, runnable from any folder as ``thesis:<name>``."""
    from dde.spec import load_spec
    from dde.spec.thesis import experiments, experiments_root

    root = experiments_root()
    out = []
    for name, path in experiments():
        data = load_spec(path)  # extends merged: the description may be the base's
        figure = str(data.get("figure") or "")
        where = ("no thesis figure" if not figure else f"thesis Fig. {figure}"
                 if figure[:1].isdigit() else f"thesis {figure}"
                 if figure.startswith("Table") else f"figure {figure}")
        out.append(f"{name}: {data.get('description', '')} ({where})")
        out.append(f"    thesis:{name}  ({path.relative_to(root).as_posix()})")
    out.append(f"  ({len(out) // 2} experiments in {root}; run one from any folder with "
               "dde run thesis:NAME, print it whole with dde show --resolved thesis:NAME)")
    return "\n".join(out)


def model_argument(arg: str):
    """The model a command argument names: a registered model, or a model file (a path
    ending in .yaml that exists; read with the spec loader). KeyError for neither; a
    model file that does not declare a model is a SpecError naming the field."""
    from pathlib import Path

    from dde.models import get_model

    path = Path(arg)
    if path.suffix.lower() in (".yaml", ".yml") and path.is_file():
        from dde.models.declared import entry_from_data
        from dde.spec.load import load_yaml

        data = load_yaml(path)
        return entry_from_data(data, str(path), str(path), path.stem)
    return get_model(arg)


def built(entry):
    """The entry's system on flat ground (its terrain's numbers as parameters)."""
    return entry.build(_flat_terrain() if entry.uses_terrain else None)


def equations(model: str, latex: bool = False, document: bool = False) -> str:
    """The derived equations of ``model`` (a name or a model file) as text; with ``latex``
    one LaTeX equation per line in the matrix form 2.29 (:mod:`dde.mechanics.latex`),
    with ``document`` a compilable LaTeX article of them. A model file that does not
    declare a model: its error on stderr, exit 2."""
    from dde.errors import SpecError
    from dde.mechanics import derive

    try:
        entry = model_argument(model)
        s = built(entry)
    except SpecError as exc:
        import typer

        for line in str(exc).splitlines():
            typer.echo(f"error: {line}", err=True)
        raise typer.Exit(2) from None
    e = derive(s)
    if latex or document:
        from dde.cli import latex as tex

        eqs = tex.matrix_form(e, entry.name)
        return tex.document(eqs) if document else tex.text(eqs)
    fmt = _plain
    lines = [f"{entry.name}: M(q) q̈ + C(q, q̇) q̇ + g(q) + ∂D/∂q̇ = B τ + Aᵀ λ   (thesis 2.29)"]
    lines.append(f"q = ({', '.join(s.coordinate_names)})")
    for i, c in enumerate(s.coordinate_names):
        lhs = " + ".join(f"[{fmt(e.M[i, j])}] {s.coordinate_names[j]}''"
                         for j in range(s.n) if not e.M[i, j].is_zero())
        lines.append(f"  ({c}) {lhs} + [{fmt(e.bias[i])}] = "
                     + (_input_force(e, i, fmt) or "0")
                     + _constraint_force(e, i, fmt))
    for c in s.holonomic:
        lines.append(f"  H {c.name}: {fmt(c.expression)} = 0   {c.description}")
    for c in s.nonholonomic:
        lines.append(f"  N {c.name}: {fmt(c.expression)} = 0   {c.description}")
    return "\n".join(lines)


def _input_force(e, i: int, fmt) -> str:
    """Row i of B τ: ``tau_x`` for a unit column, ``[B_ij] tau_j`` for an input by its
    virtual power."""
    names, B = e.system.input_names, ca.SX(e.Bu)
    terms = []
    for j, name in enumerate(names):
        b = B[i, j]
        if b.is_zero():
            continue
        terms.append(name if b.is_constant() and float(ca.evalf(b)) == 1.0
                     else f"[{fmt(b)}] {name}")
    return " + ".join(terms)


def _constraint_force(e, i: int, fmt) -> str:
    A = e.A
    terms = [f"[{fmt(A[k, i])}] lambda_{k + 1}" for k in range(A.shape[0]) if not A[k, i].is_zero()]
    return (" + " + " + ".join(terms)) if terms else ""


def _plain(expr) -> str:
    return str(ca.simplify(expr)).replace("sq(", "sqr(")



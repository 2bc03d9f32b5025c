"""``dde new model NAME``, ``dde check model NAME|FILE`` and ``dde linearize MODEL|FILE``:
writing, checking and linearizing a model of your own (docs/models-in-yaml.md).

Registered on the ``dde`` app by one line of pipeline/cli/main.py (``APP``'s commands
join the top level: ``new`` and ``check`` are groups, ``linearize`` a command).

Exit codes: 0 success, 1 a check failed (``dde check model``), 2 invalid input (a model
file that does not declare a model: the field, column and symbol named), 3 the model's
KKT matrix is singular at the initial state (the diagnosis printed).
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Annotated

import typer

APP = typer.Typer(add_completion=False)
NEW = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Write a commented template: dde new model NAME.")
CHECK = typer.Typer(add_completion=False, no_args_is_help=True,
                    help="Check a model through the whole engine: dde check model NAME|FILE.")
APP.add_typer(NEW, name="new")
APP.add_typer(CHECK, name="check")

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,63}$")
TEMPLATE = Path(__file__).with_name("model_template.yaml")


def _err(msg: str) -> None:
    typer.echo(msg, err=True)


def _spec_error(exc: Exception) -> None:
    for line in str(exc).splitlines() or [""]:
        _err(f"error: {line}")


@NEW.command("model")
def new_model(
    name: Annotated[str, typer.Argument(help="the model's name (letters, digits, _)")],
    out: Annotated[Path | None, typer.Option(help="the file to write (default "
                                             "models/NAME.yaml)")] = None,
    force: Annotated[bool, typer.Option(help="overwrite an existing file")] = False,
) -> None:
    """Write models/NAME.yaml: a commented template of every section of a model file (a
    planar pendulum in Cartesian coordinates, ready to run), to edit into your robot."""
    if not _NAME.match(name):
        _err(f"error: NAME: must start with a letter and hold only letters, digits and _ "
             f"(got {name!r})")
        raise typer.Exit(2)
    path = out if out is not None else Path("models") / f"{name}.yaml"
    if path.exists() and not force:
        _err(f"error: --out: {path} exists; use --force to overwrite it")
        raise typer.Exit(2)
    text = TEMPLATE.read_text(encoding="utf-8").replace("__NAME__", name)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    typer.echo(f"wrote {path}; next:\n  dde check model {path}\n  dde equations {path}\n"
               f"  a spec with  model: {{file: {path}}}  (relative to the spec's folder)")


@CHECK.command("model")
def check_model(
    model: Annotated[str, typer.Argument(help="a registered model or a model file (.yaml)")],
    formulation: Annotated[list[str] | None, typer.Option(
        "--formulation", "-f", help="only these formulations (default: every one)")] = None,
) -> None:
    """Energy balance, constraint residuals, formulations agreeing, M symmetric and the KKT
    matrix at the initial state, through the whole engine: each check passed, failed, or
    a note stating an assumption (no constraints, no inputs, a terrain, ...). Exit 0 all
    passed, 1 a check failed, 2 the model is invalid, 3 its KKT matrix is singular at
    the initial state."""
    from dde.cli.model_check import check_model as run_checks
    from dde.errors import SpecError
    from dde.mechanics.formulations import FORMULATIONS

    for f in formulation or []:
        if f not in FORMULATIONS:
            _err(f"error: --formulation: unknown formulation {f!r}; valid: "
                 f"{', '.join(FORMULATIONS.names())}")
            raise typer.Exit(2)
    try:
        section = model_section(model)
        report = run_checks(section, formulation or None)
    except SpecError as exc:
        _spec_error(exc)
        raise typer.Exit(2) from None
    typer.echo(report.text())
    if report.singular:
        raise typer.Exit(3)
    if report.failed:
        raise typer.Exit(1)


def model_section(arg: str) -> dict:
    """A spec's model section for a command argument: ``{name}`` for a registered model,
    ``{name, define}`` for a model file (read with the spec loader). A missing file or an
    unknown name is a SpecError naming the argument."""
    from dde.errors import SpecError
    from dde.models import MODELS

    path = Path(arg)
    if path.suffix.lower() in (".yaml", ".yml"):
        if not path.is_file():
            raise SpecError("MODEL", f"model file not found: {path}", arg)
        from dde.spec.load import load_yaml

        data = load_yaml(path)
        own = data.get("name") if isinstance(data, dict) else None
        return {"name": own if isinstance(own, str) else path.stem, "define": data,
                "file": str(path)}
    if arg not in MODELS:
        raise SpecError("MODEL", f"unknown model{MODELS.suggest(arg)}", arg, MODELS.names())
    return {"name": arg}


def _pairs(items: list[str] | None, what: str) -> dict[str, float]:
    from dde.errors import SpecError

    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not key.strip():
            raise SpecError(what, "must be NAME=NUMBER", item)
    return out


@APP.command("linearize")
def linearize(
    model: Annotated[str, typer.Argument(help="a registered model or a model file (.yaml)")],
    at: Annotated[list[str] | None, typer.Option(
        "--at", help="the equilibrium's coordinates, COORD=VALUE (default: the model's "
        "initial values; projected onto the constraints)")] = None,
    param: Annotated[list[str] | None, typer.Option(
        "--param", "-p", help="a parameter value, NAME=VALUE")] = None,
    formulation: Annotated[str | None, typer.Option(
        help="the formulation linearized (default: the model's)")] = None,
    lqr: Annotated[bool, typer.Option("--lqr", help="also an LQR gain K (u = ū − K (x − x̄))")]
    = False,
    q_weights: Annotated[list[str] | None, typer.Option(
        "--Q", help="LQR state weight NAME=W (default=W for the rest; default 1)")] = None,
    r_weights: Annotated[list[str] | None, typer.Option(
        "--R", help="LQR input weight NAME=W (default=W for the rest; default 1)")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print JSON")] = False,
) -> None:
    """The linearization ẋ ≈ A (x − x̄) + B (u − ū) of a model's formulated system about an
    equilibrium (x̄: the coordinates at rest, ū: the inputs that hold them), its
    eigenvalues and undamped oscillation frequencies, its controllability, and with --lqr
    the LQR gain and a controller section that applies it (type lqr, equilibrium)."""
    from dde.errors import SimulationFailure, SpecError

    try:
        out = linearization(model_section(model), _pairs(at, "--at"),
                            _pairs(param, "--param"), formulation,
                            _pairs(q_weights, "--Q") if lqr else None,
                            _pairs(r_weights, "--R") if lqr else None)
    except SpecError as exc:
        _spec_error(exc)
        raise typer.Exit(2) from None
    except SimulationFailure as exc:
        _err(f"simulation failed: {exc}")
        raise typer.Exit(3) from None
    if as_json:
        typer.echo(json.dumps(out, indent=1))
        return
    typer.echo(_text(out))


def linearization(section: dict, at: dict, params: dict, formulation: str | None,
                  Q: dict | None = None, R: dict | None = None) -> dict:
    """The linearization report of :func:`linearize` as plain data."""
    import numpy as np

    from dde.control.controllability import kalman_decomposition
    from dde.controllers.lqr import weight_matrix
    from dde.errors import SpecError
    from dde.run.control_api import equilibrium_linearization

    raw = {"name": "linearize", "model": {**section, "params": params},
           "initial": {"q": at}, "horizon": {"t_end": 1.0}}
    if formulation:
        raw["formulation"] = {"method": formulation}
    try:  # the engine of dde.linearize: build, project onto the constraints, linearize
        lin, exp, q = equilibrium_linearization(raw, {})
    except SpecError as exc:
        if exc.path == "formulation":  # the command line's name for it
            raise SpecError("--formulation", exc.message, exc.value) from None
        raise
    fos = exp.fos
    s = fos.eom.system
    coords = s.coordinate_names
    A, B, x, u = lin.A[0], lin.B[0], lin.x[0], lin.u[0]
    ev = np.linalg.eigvals(A)
    ev = ev[np.lexsort((ev.imag, ev.real))]
    scale = max(float(np.max(np.abs(ev))), 1.0) if ev.size else 1.0
    undamped: list[float] = []  # one per conjugate pair
    for w in sorted(abs(float(e.imag)) for e in ev
                    if e.imag > 1e-9 * scale and abs(e.real) <= 1e-9 * scale):
        if not undamped or w - undamped[-1] > 1e-9 * scale:
            undamped.append(w)
    names = fos.state_names
    dec = kalman_decomposition(A, B, state_names=names) if fos.nu else None
    out = {"model": s.name, "formulation": fos.formulation, "states": names,
           "inputs": list(fos.input_names), "x_bar": x.tolist(), "u_bar": u.tolist(),
           "equilibrium_residual": float(lin.residual[0]), "A": A.tolist(), "B": B.tolist(),
           "eigenvalues": [[float(e.real), float(e.imag)] for e in ev],
           "undamped_frequencies_rad_s": undamped,
           "controllable_dimension": int(dec.c) if dec is not None else 0,
           "parameters": {n: float(exp.params[n]) for n in s.parameter_names}}
    if Q is not None:
        if not fos.nu:
            raise SpecError("--lqr", "the model has no inputs")
        Qm = weight_matrix({"default": 1.0, **Q}, names, "--Q")
        Rm = weight_matrix({"default": 1.0, **(R or {})}, list(fos.input_names), "--R")
        if np.any(np.linalg.eigvalsh(Rm) <= 0):
            raise SpecError("--R", "must be positive definite", R)
        K = dec.lqr(Qm, Rm)
        K = np.asarray(K[0] if isinstance(K, tuple) else K, float)
        cl = np.linalg.eigvals(A - B @ K)
        out["K"] = K.tolist()
        out["closed_loop_eigenvalues"] = [[float(e.real), float(e.imag)]
                                          for e in cl[np.lexsort((cl.imag, cl.real))]]
        out["controller"] = {"type": "lqr", "flavour": "constant",
                             "equilibrium": {"q": dict(zip(coords, q.tolist(), strict=True))},
                             "Q": {"default": 1.0, **Q}, "R": {"default": 1.0, **(R or {})}}
    return out


def _text(out: dict) -> str:
    import numpy as np

    lines = [f"{out['model']} linearized about an equilibrium ({out['formulation']}): "
             f"ẋ ≈ A (x − x̄) + B (u − ū)"]
    lines.append("x̄: " + ", ".join(f"{n} = {v:.6g}" for n, v in
                                  zip(out["states"], out["x_bar"], strict=True)))
    if out["inputs"]:
        lines.append("ū: " + ", ".join(f"{n} = {v:.6g}" for n, v in
                                      zip(out["inputs"], out["u_bar"], strict=True))
                     + f"   (static residual {out['equilibrium_residual']:.2g}: "
                     + ("an equilibrium)" if out["equilibrium_residual"] < 1e-9 else
                        "NOT an equilibrium: no input holds it)"))
    np.set_printoptions(precision=6, suppress=True, linewidth=120)
    lines.append(f"A ({len(out['states'])} × {len(out['states'])}), rows and columns: "
                 f"{', '.join(out['states'])}")
    lines.append(str(np.array(out["A"])))
    if out["inputs"]:
        lines.append(f"B, columns: {', '.join(out['inputs'])}")
        lines.append(str(np.array(out["B"])))
    lines.append("eigenvalues: " + ", ".join(_complex(e) for e in out["eigenvalues"]))
    if out["undamped_frequencies_rad_s"]:
        lines.append("undamped oscillations: " + ", ".join(
            f"ω = {w:.10g} rad/s ({w / (2 * np.pi):.6g} Hz)"
            for w in out["undamped_frequencies_rad_s"]))
    if out["inputs"]:
        lines.append(f"controllable dimension: {out['controllable_dimension']} of "
                     f"{len(out['states'])} (the Kalman decomposition, thesis 3.38–3.42)")
    if "K" in out:
        lines.append(f"LQR gain K (rows: {', '.join(out['inputs'])}):")
        lines.append(str(np.array(out["K"])))
        lines.append("closed loop A − B K: " + ", ".join(
            _complex(e) for e in out["closed_loop_eigenvalues"]))
        import yaml

        lines.append("a controller section that applies it:")
        lines.append(yaml.safe_dump({"controller": out["controller"]}, sort_keys=False,
                                    allow_unicode=True).rstrip())
    return "\n".join(lines)


def _complex(e) -> str:
    re_, im = e
    return f"{re_:.6g}" if abs(im) < 1e-12 else f"{re_:.6g}{im:+.6g}i"

"""The model checker behind ``dde check model NAME|FILE`` (docs/models-in-yaml.md,
"Checking a model"), and the harness of tests/models/test_harness.py: a model through the
whole engine (spec → resolve → derive → formulate → close the loop → integrate), under
every formulation, from two starts at its default pose.

* ``rest``: the default state (default q, q̇ = 0) with zero input, as a spec that names
  only the model runs it. A model that rests there checks that its default state is
  consistent and stays so; its energy balance is 0 = 0 (stated, not failed).
* ``moving``: the same pose with q̇ = 0.5 (in each coordinate's unit per s) projected
  onto the constraints and a constant input of 0.5 on every input, so that the work of
  the inputs and of the dissipation enter the balance E(t) − E(0) = W_in − W_diss.

And, once per model: M symmetric at random states, the KKT matrix [M −Aᵀ; A 0]
invertible at the initial state (pipeline/analysis/kkt.py: singular is exit 3 with the
diagnosis), and the formulations agreeing on the moving start's final coordinates.

What a model does not have is stated as an assumption, never failed: no constraints (no
residual to check; every formulation is M q̈ = f), no inputs (W_in = 0), no dissipation,
a terrain (checked on flat ground), a default state that is not at rest.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

import numpy as np

T_END, DT = 1.0, 0.01
RTOL, ATOL = 1e-10, 1e-12
KICK = 0.5  # initial q̇ of every coordinate before the projection (moving start)
TAU = 0.5  # constant value of every input (moving start)
STARTS = ("rest", "moving")

# Relative closure of E(t) − E(0) − W_in(t) + W_diss(t). Measured (rtol 1e-10) on dde's
# models: rest ≤ 4e-16, moving ≤ 2.4e-9 (rolling_disk, baumgarte/yun_sarkar).
BALANCE_RTOL = 1e-6
# max |H|, |N| over the run. rest: the initial projection stops at 1e-13, measured
# ≤ 1.1e-14 after 1 s; moving: measured ≤ 2.2e-9 (rolling_disk, differentiated) for the
# ODE formulations and ≤ 1.0e-10 for gear (H, Ḣ, N are its algebraic equations).
RESIDUAL_BOUND = {"rest": 1e-12, "moving": 2e-8}
RESIDUAL_BOUND_GEAR = {"rest": 1e-12, "moving": 1e-9}
# the formulations' final coordinates of the moving start, relative to max(|q|, 1):
# they differ by the drift each lets through (≤ 2e-8 in 1 s, the residual bound)
AGREE_RTOL = 1e-6
SYMMETRY_RTOL = 1e-12
SAMPLES = 20  # random states of the symmetry check


@dataclass
class Finding:
    """One check of one case: ``ok`` True (passed), False (failed) or None (a note: an
    assumption stated, or a check that does not apply)."""

    case: str
    check: str
    ok: bool | None
    detail: str = ""

    def line(self) -> str:
        mark = {True: "ok  ", False: "FAIL", None: "note"}[self.ok]
        return f"{mark} {self.case:<22} {self.check}: {self.detail}".rstrip(": ")


@dataclass
class Report:
    model: str
    findings: list[Finding] = field(default_factory=list)
    singular: str | None = None  # the KKT diagnosis when singular at the initial state

    @property
    def failed(self) -> list[Finding]:
        return [f for f in self.findings if f.ok is False]

    def text(self) -> str:
        return "\n".join([f"dde check model {self.model}"] + [f.line() for f in self.findings]
                         + [f"{len(self.failed)} failed, "
                            f"{sum(f.ok is True for f in self.findings)} passed, "
                            f"{sum(f.ok is None for f in self.findings)} notes"])


def raw_spec(model: dict, method: str, start: str, system, name: str = "check") -> dict:
    """The spec of one case: ``model`` a spec's model section ({name} or {define})."""
    solver = {"method": "idas" if method == "gear" else "cvodes_bdf", "rtol": RTOL,
              "atol": ATOL,
              # RHS and Jacobian on CasADi's VM: 1 s runs are cheap, and gcc would make the
              # first run of a case cost seconds on a cold cache
              "compile": "never"}
    raw = {"name": f"{name}-{method}-{start}", "model": copy.deepcopy(model),
           "formulation": {"method": method}, "solver": solver,
           "horizon": {"t_end": T_END, "dt": DT}, "outputs": {"rerun": False}}
    if start == "moving":
        raw["initial"] = {"qdot": {c: KICK for c in system.coordinate_names}}
        if system.input_names:
            raw["controller"] = {"type": "constant",
                                 "inputs": {n: TAU for n in system.input_names}}
    return raw


def run_case(model: dict, method: str, start: str, system) -> tuple[list[Finding], Any]:
    """One formulation × start through the engine; the findings and the trajectory (None
    when it did not run)."""
    from dde.errors import SimulationFailure
    from dde.run.assemble import build
    from dde.simulate import simulate

    case = f"{method}/{start}"
    try:
        tr = simulate(build(raw_spec(model, method, start, system)).experiment)
    except SimulationFailure as exc:
        return [Finding(case, "runs", False, str(exc))], None
    out = []
    ok = tr.complete and np.all(np.isfinite(tr.state)) and len(tr.t) == round(T_END / DT) + 1
    out.append(Finding(case, "runs", bool(ok), "" if ok else f"stopped early: {tr.failure}"))
    if not ok:
        return out, None
    residuals = [r for r in (tr.residuals_holonomic, tr.residuals_nonholonomic)
                 if r is not None and np.size(r)]
    if residuals:
        worst = max(float(np.max(np.abs(r))) for r in residuals)
        bound = (RESIDUAL_BOUND_GEAR if method == "gear" else RESIDUAL_BOUND)[start]
        out.append(Finding(case, "constraint residuals", worst < bound,
                           f"max |H|, |N| = {worst:.3g} (bound {bound:g})"))
    balance = tr.energy_balance()
    if balance is None or not np.all(np.isfinite(balance)):
        out.append(Finding(case, "energy balance", False, "not computed"))
        return out, tr
    E, w_in, w_diss = tr.energy, tr.work_input, tr.work_dissipated
    # the largest of |E(0)|, the changes and the works sets the attainable closure
    # (each is integrated to rtol); 1 J floors the scale of a model at rest with E ≡ 0
    scale = max(abs(E[0]), np.max(np.abs(E - E[0])), np.max(np.abs(w_in)),
                np.max(np.abs(w_diss)), 1.0)
    closure = float(np.max(np.abs(balance))) / scale
    detail = (f"closure {closure:.2g} relative (scale {scale:.3g} J; ΔE {E[-1] - E[0]:.6g}, "
              f"W_in {w_in[-1]:.6g}, W_diss {w_diss[-1]:.6g}; bound {BALANCE_RTOL:g})")
    out.append(Finding(case, "energy balance", closure < BALANCE_RTOL, detail))
    if start == "moving" and np.max(np.abs(E - E[0])) <= 1e-3:
        out.append(Finding(case, "energy balance", None, "the moving start hardly changes "
                           "the energy: the balance says little"))
    return out, tr


def _static(entry, system, q0: dict, params: dict) -> list[Finding]:
    """M symmetric at random states; the KKT matrix at the (projected) initial state."""
    import casadi as ca

    from dde.mechanics import derive

    eom = derive(system)
    f = ca.Function("M", [system.q, system.qd, system.p], [eom.M])
    p = np.array([params[n] for n in system.parameter_names])
    rng = np.random.default_rng(0)
    worst, used = 0.0, 0
    for _ in range(SAMPLES):
        M = np.array(f(rng.normal(size=system.n), rng.normal(size=system.n), p), float)
        if not np.all(np.isfinite(M)):
            continue
        used += 1
        worst = max(worst, float(np.max(np.abs(M - M.T))) / max(np.max(np.abs(M)), 1e-300))
    out = [Finding("model", "M symmetric", worst <= SYMMETRY_RTOL if used else None,
                   f"max |M − Mᵀ| / max |M| = {worst:.2g} at {used} random states")]
    return out


def check_model(model: dict, formulations: list[str] | None = None,
                starts: tuple[str, ...] = STARTS) -> Report:
    """Every check of the model named by the spec model section ``model``."""
    from dde.errors import SimulationFailure
    from dde.mechanics.formulations import FORMULATIONS
    from dde.run.assemble import build, resolve

    b = resolve(raw_spec(model, "lambda_dot", "rest", _probe_system(model)))
    entry, system = b._parts["entry"], b._parts["system"]
    report = Report(entry.name)
    add = report.findings.append
    notes = []
    if entry.uses_terrain:
        notes.append(("terrain", "checked on flat ground (its terrain functions are 0)"))
    if not (system.holonomic or system.nonholonomic):
        notes.append(("constraints", "none: no residual to check; every formulation is "
                      "M q̈ = f"))
    if not system.input_names:
        notes.append(("inputs", "none: W_in = 0, the moving start has no input"))
    if system.dissipation.is_zero():
        notes.append(("dissipation", "none: W_diss = 0"))
    q0 = b._parts["q0"]
    notes.append(("starts", f"rest: the default state q0 = {_short(q0)}, q̇ = 0, zero input; "
                  f"moving: q̇ = {KICK} per coordinate projected onto the constraints, input "
                  f"{TAU} on every input; {T_END:g} s, rtol {RTOL:g}"))
    for what, text in notes:
        add(Finding("model", what, None, text))
    report.findings += _static(entry, system, q0, b._parts["params"])
    try:
        build(raw_spec(model, "lambda_dot", "rest", system))
    except SimulationFailure as exc:
        report.singular = str(exc)
        add(Finding("model", "KKT matrix at the initial state", False, str(exc)))
        return report
    add(Finding("model", "KKT matrix at the initial state", True, "invertible"))
    methods = formulations or FORMULATIONS.names()
    finals: dict[str, np.ndarray] = {}
    for method in methods:
        for start in starts:
            found, tr = run_case(model, method, start, system)
            report.findings += found
            if tr is not None and start == "rest":
                moved = float(np.max(np.abs(tr.state[:, :system.n] - tr.state[0, :system.n])))
                if moved > 1e-9:
                    add(Finding(f"{method}/{start}", "rest", None, f"the default state is "
                                f"not an equilibrium (q moves by {moved:.3g}): the rest start "
                                "is a free motion"))
            if tr is not None and start == "moving":
                finals[method] = tr.state[-1, :system.n]
    if len(finals) > 1:
        ref = next(iter(finals.values()))
        scale = max(float(np.max(np.abs(ref))), 1.0)
        worst = max(float(np.max(np.abs(v - ref))) for v in finals.values()) / scale
        add(Finding("formulations", "agree", worst < AGREE_RTOL,
                    f"final q of the moving start: {', '.join(finals)} within {worst:.2g} "
                    f"relative (bound {AGREE_RTOL:g})"))
    return report


def _probe_system(model: dict):
    """The model's system for the case specs (coordinate and input names)."""
    from dde.spec import validate_structure
    from dde.spec.model_file import model_entry

    spec = validate_structure({"name": "probe", "model": model, "horizon": {"t_end": 1.0}})
    entry = model_entry(spec.model, spec.limits)
    from dde.terrain import terrain_from_spec

    return entry.build(terrain_from_spec({"type": "flat"}) if entry.uses_terrain else None)


def _short(d: dict) -> str:
    return "{" + ", ".join(f"{k}: {v:.4g}" for k, v in d.items()) + "}" if d else "{} (all 0)"

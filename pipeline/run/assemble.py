"""From a validated spec to an :class:`~dde.simulate.experiment.Experiment`, in two phases.

1. ``resolve``: validate, fill in every default and compute the ``spec_hash``
   (cheap: no derivation, no controller design) — enough to know a run is up to date;
2. ``Built.experiment`` (on first access): derive the equations, formulate, design
   the controller and close the loop.

Model derivation, formulation and the closed loop are built once per process
for each structure (model, terrain type tree, formulation, controller structure);
parameter values are inputs of the compiled functions, so experiments that
differ only in numbers share one compiled closed loop.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dde.analysis.kkt import preflight  # a model file's singular KKT matrix: exit 3
from dde.controllers.base import CONTROLLERS, ModelNames, controller_type
from dde.errors import SpecError, SpecErrors, raise_all
from dde.identity import code_key, object_modules
from dde.mechanics import derive, formulate
from dde.models import MODELS, model_names
from dde.planners import PLANNERS, design_controller
from dde.simulate import compiled
from dde.simulate.closed_loop import ClosedLoop, close_loop
from dde.simulate.experiment import Disturbance, Experiment
from dde.simulate.integrators import SolverOptions
from dde.spec import Spec, default_gains, limits, spec_hash
from dde.spec.model_file import model_entry
from dde.spec.schema import sort_errors, validate_repairing
from dde.terrain import TERRAINS, terrain_from_spec

_SYSTEMS: dict[str, Any] = {}
_LOOPS: dict[str, ClosedLoop] = {}


@dataclass
class Built:
    """A resolved spec; its experiment is assembled on first access."""

    spec: Spec
    resolved: dict
    spec_hash: str
    _parts: dict = field(default_factory=dict, repr=False)
    _experiment: Experiment | None = field(default=None, repr=False)

    @property
    def experiment(self) -> Experiment:
        if self._experiment is None:
            self._experiment = _assemble(self)
        return self._experiment

    @property
    def structure(self) -> tuple[str, str]:
        """(model with its terrain's structure, formulation): what derivation and
        formulation are cached on (parameter values are not part of it)."""
        return (self._parts["sys_key"], self._parts["method"])

    @property
    def base_dir(self) -> Path | None:
        """The folder relative file names of the spec are read from (a ``table``
        controller's ``file``): the spec file's folder, else the working directory."""
        return self._parts.get("base_dir")


def _terrain(entry, spec: Spec):
    if not entry.uses_terrain:
        if spec.terrain and spec.terrain.get("type", "flat") != "flat":
            raise SpecError("terrain", f"model {entry.name} does not use a terrain",
                            spec.terrain.get("type"))
        return None
    return terrain_from_spec(spec.terrain or {"type": "flat"}, "terrain")


def _state_names(system, method: str) -> list[str]:
    """The formulation's state names without formulating (for validation)."""
    coords = system.coordinate_names
    names = coords + [f"{c}_dot" for c in coords]
    m = len(system.holonomic) + len(system.nonholonomic)
    if method == "lambda_dot":
        names += [f"lambda_{i + 1}" for i in range(m)]
    elif method == "gear":
        n_nu = 2 * len(system.holonomic) + len(system.nonholonomic)
        names += [f"nu_{i + 1}" for i in range(n_nu)]
    return names


class _OverBudget(Exception):
    """The spec's heightmap is beyond its budget (already reported): not built."""


def resolve(raw: dict, base_dir: Path | None = None) -> Built:
    """Validate ``raw`` (after extends/overrides), fill defaults, hash. Cheap.
    ``base_dir``: the folder the spec's relative file names are read from (its file's
    folder; the working directory when None)."""
    t_start = time.perf_counter()
    # every layer's errors in one pass (dde validate): the schema's first, then those of
    # the registries, parameters, terrain, controller and names, checked on the spec with
    # the schema's offending values removed (validate_repairing) and reported unless they
    # lie at or below a repaired field
    spec, schema_errors, repaired = validate_repairing(raw)
    if spec is None:
        raise_all(sort_errors(schema_errors, raw))
    errors: list[SpecError] = []  # every error of the layers below, in one pass

    def finish(found: list[SpecError]) -> None:
        raise_all(sort_errors(schema_errors + suggested(after_repair(found, repaired)), raw))

    cells = 0
    heightmap_over_budget = False  # then its terrain is never built (flat ground instead)
    for check, heightmaps in ((lambda: limits.check_horizon(spec), False),  # samples
                              (lambda: limits.check_heightmaps(spec), True)):  # cells
        try:
            cells = check() or cells
        except SpecError as exc:
            errors.append(exc)
            heightmap_over_budget = heightmap_over_budget or heightmaps
    try:  # a registered model, or a model file / inline define (pipeline/spec/model_file.py)
        entry = model_entry(spec.model, spec.limits, base_dir)
    except KeyError:
        why = MODELS.broken.get(spec.model.name)
        if why:
            raise SpecError("model.name", f"the plugin providing this model failed to load: "
                            f"{why}", spec.model.name) from None
        errors.append(SpecError("model.name", f"unknown model"
                                f"{MODELS.suggest(spec.model.name)}", spec.model.name,
                                model_names()))
        # the sections that need no model: their errors in the same pass
        for check in (lambda: terrain_from_spec(spec.terrain, "terrain"),
                      lambda: controller_type(spec.controller or {"type": "constant"})):
            try:
                check()
            except SpecError as exc:
                errors.append(exc)
        finish(errors)
    except SpecError as exc:  # a model file's own errors, with the rest of the spec's
        errors.append(exc)
        finish(errors)
    try:
        if heightmap_over_budget:  # checked on flat ground: nothing beyond the budget built
            raise _OverBudget
        terrain = _terrain(entry, spec)
    except _OverBudget:
        terrain = terrain_from_spec({"type": "flat"}) if entry.uses_terrain else None
    except SpecError as exc:  # reported with the others; flat ground to check them on
        errors.append(exc)
        errors += _as_suggested(spec.terrain, exc, "terrain", TERRAINS,
                                lambda s: terrain_from_spec(s, "terrain"))
        terrain = terrain_from_spec({"type": "flat"}) if entry.uses_terrain else None
    t_struct = json.dumps(terrain.structure(), sort_keys=True) if terrain is not None else "none"
    sys_key = f"{entry.name}:{entry.code_version()}:{t_struct}"
    if sys_key not in _SYSTEMS:
        _SYSTEMS[sys_key] = entry.build(terrain)
    system = _SYSTEMS[sys_key]

    # parameters
    own = [p for p in system.parameters if not p.name.startswith("terrain_")]
    own_names = [p.name for p in own]
    params: dict[str, float] = system.parameter_defaults()
    for k, v in spec.model.params.items():
        if k not in own_names:
            errors.append(SpecError(f"model.params.{k}", f"unknown parameter of {entry.name}"
                                    f"{_suggest(k, own_names)}", k, own_names))
        params[k] = float(v)
    for p in own:
        if p.positive and params[p.name] <= 0:
            errors.append(SpecError(f"model.params.{p.name}", "must be > 0", params[p.name]))
    if terrain is not None:
        for k, v in terrain.parameters().items():
            params[f"terrain_{k}"] = float(v)

    # formulation
    method = spec.formulation.method or entry.default_formulation
    gains_default = default_gains(method)
    gains = {k: float(entry.default_gains.get(k, v)) for k, v in gains_default.items()}
    used = used_gains(method, bool(system.holonomic), bool(system.nonholonomic))
    source = {k: (f"model default ({entry.name})" if k in entry.default_gains
                  else f"formulation default ({method})") for k in gains}
    for k in ("alpha", "beta", "gamma", "sigma"):
        val = getattr(spec.formulation, k)
        if val is not None:
            source[k] = f"spec (formulation.{k})"
            if k not in gains:
                errors.append(SpecError(f"formulation.{k}", f"not a gain of {method}", k,
                                        sorted(gains) or "none (it has no gains)"))
            elif k not in used:
                errors.append(SpecError(f"formulation.{k}", f"{method} does not use {k} for "
                                        f"{entry.name} ({_GAIN_ROLE[k]}); remove it", val,
                                        sorted(used) or "no gains"))
            gains[k] = float(val)
    if method == "gear" and spec.solver.method != "idas":
        errors.append(SpecError("solver.method", "the gear formulation is an implicit DAE: "
                                "use idas", spec.solver.method, ["idas"]))
    params.update(gains)

    # controller type (its design happens in phase 2)
    ctrl_spec = spec.controller or {"type": "constant"}
    names_spec = ctrl_spec  # the section whose names are checked (a misspelt type: as meant)
    try:
        kind = controller_type(ctrl_spec, "controller")
    except SpecError as exc:
        errors.append(exc)
        meant = _suggested_type(ctrl_spec, exc, "controller", CONTROLLERS)
        if meant is not None:
            names_spec = {**ctrl_spec, "type": meant}
            errors += _as_suggested(ctrl_spec, exc, "controller", CONTROLLERS,
                                    lambda s: controller_type(s, "controller"))

    # initial state and disturbances
    coords = system.coordinate_names
    try:
        q0 = dict(entry.initial(params)) if entry.initial else {}
    except Exception:  # noqa: BLE001 - only with the parameter errors above, reported
        if not errors:
            raise
        q0 = {}
    for section, values in (("q", spec.initial.q), ("qdot", spec.initial.qdot)):
        for k in values:
            if k not in coords:
                errors.append(SpecError(f"initial.{section}.{k}",
                                        f"unknown coordinate{_suggest(k, coords)}", k, coords))
    q0.update(spec.initial.q)
    lam0 = spec.initial.lambda_
    names = _state_names(system, method)
    n_extra = len(names) - 2 * len(coords)
    if lam0 is not None:
        if method != "lambda_dot":
            errors.append(SpecError("initial.lambda",
                                    f"only lambda_dot has multiplier states, not {method}"))
        elif len(lam0) != n_extra:
            errors.append(SpecError("initial.lambda", f"needs {n_extra} values", lam0))
    errors += _controller_names(names_spec, ModelNames(names, system.input_names, coords),
                                {e.path for e in errors})
    disturbances = []
    for i, d in enumerate(spec.disturbances):
        if d.state not in names:
            errors.append(SpecError(f"disturbances[{i}].state",
                                    f"unknown state{_suggest(d.state, names)}", d.state, names))
        if d.t > spec.horizon.t_end:
            errors.append(SpecError(f"disturbances[{i}].t", "after the end of the horizon",
                                    d.t))
        disturbances.append(Disturbance(d.t, d.state, d.impulse, d.consistent))
    if spec.horizon.dt > spec.horizon.t_end:
        errors.append(SpecError("horizon.dt", "larger than horizon.t_end", spec.horizon.dt))
    errors += _kind_names(spec, ModelNames(names, system.input_names, coords), ctrl_spec)
    if errors or schema_errors:
        finish(errors)
    has_constraints = bool(system.holonomic or system.nonholonomic)
    rates = {k: v for k, v in gains.items() if v > 0} if has_constraints else {}
    top = max(rates, key=rates.get) if rates else ""
    limits.check_run(spec, rates.get(top, 0.0), f"formulation.{top}", cells)

    resolved = spec.model_dump(by_alias=True, exclude_none=False)
    resolved["model"]["params"] = {k: params[k] for k in own_names}
    resolved["formulation"] = {"method": method, **gains}
    resolved["terrain"] = terrain.to_spec() if terrain is not None else None
    resolved["controller"] = ctrl_spec
    resolved["initial"]["q"] = q0
    # the terrain's structure carries a digest of the data it reads (a heightmap's grid):
    # an edited ground.npy reruns, although its path in the spec is the same
    code = (entry.code_version() + _controller_code(kind) + simulation_code()
            + _terrain_code(terrain) + t_struct)
    gains_record = {k: {"value": gains[k], "from": source[k],
                        "acts_on": gain_role(method, k) if k in used else
                        "nothing here (the model has no constraint it stabilizes)"}
                    for k in gains}
    parts = {"gains_record": gains_record,
             "entry": entry, "terrain": terrain, "system": system, "sys_key": sys_key,
             "method": method, "params": params, "q0": q0, "lam0": lam0,
             "disturbances": disturbances, "resolve_s": time.perf_counter() - t_start,
             "base_dir": base_dir}
    return Built(spec, resolved, spec_hash(resolved, code), parts)


def _suggested_type(section, exc: SpecError, path: str, registry) -> str | None:
    """The registered type a misspelt ``<path>.type`` was meant to be (the closest name),
    when ``exc`` reports it unknown; else None."""
    import difflib

    flat = exc.errors if isinstance(exc, SpecErrors) else [exc]
    if not isinstance(section, dict) or not any(e.path == f"{path}.type" for e in flat):
        return None
    kind = section.get("type")
    if not isinstance(kind, str) or kind in registry:
        return None
    close = difflib.get_close_matches(kind, registry.names(), n=1, cutoff=0.6)
    return close[0] if close else None


def _as_suggested(section, exc: SpecError, path: str, registry, check) -> list[SpecError]:
    """The other errors of a section whose type is misspelt, checked as the type it was
    meant to be (``type: sinusoidal`` → the keys of ``sinusoid``: ``wavelenght``), so that
    fixing the type reveals nothing new; its ``type`` error itself is reported already."""
    meant = _suggested_type(section, exc, path, registry)
    if meant is None:
        return []
    try:
        check({**section, "type": meant})
    except SpecError as again:
        flat = again.errors if isinstance(again, SpecErrors) else [again]
        return [e for e in flat if e.path != f"{path}.type"]
    return []


def after_repair(errors: list[SpecError], repaired: list[str]) -> list[SpecError]:
    """The errors of the layers after the schema that are not consequences of a repaired
    field (:func:`dde.spec.schema.validate_repairing`): none at or below a repaired path,
    and none in the section of a repaired ``type`` or ``method`` (its keys were checked
    against a default that the spec did not choose)."""
    roots = list(repaired) + [r.rsplit(".", 1)[0] for r in repaired
                              if r.endswith((".type", ".method")) and "." in r]
    flat: list[SpecError] = []
    for e in errors:
        flat += e.errors if isinstance(e, SpecErrors) else [e]
    return [e for e in flat if not any(
        (e.path or "") == r or (e.path or "").startswith((f"{r}.", f"{r}[")) for r in roots)]


def suggested(errors: list[SpecError]) -> list[SpecError]:
    """Each error naming an unknown name with its valid ones gets the closest valid name
    ("did you mean 'slope'?") when it has none yet."""
    out = []
    for e in errors:
        valid = e.valid if isinstance(e.valid, (list, tuple)) else None
        name = e.value if isinstance(e.value, str) else None
        if valid and name is not None and "did you mean" not in e.message and name not in valid:
            hint = _suggest(name, [str(v) for v in valid])
            if hint:
                e = SpecError(e.path, e.message + hint, e.value, e.valid)
        out.append(e)
    return out


def _kind_names(spec: Spec, names: ModelNames, ctrl_spec) -> list[SpecError]:
    """The names a run kind's section uses, checked against the model's (``optimize:``:
    its decision signals, terminal states, bounds), cheaply: each kind with a
    ``check_names(value, path, names, controller)`` method reports its own."""
    from dde.spec.kinds import sections

    out: list[SpecError] = []
    for key, value in spec.kind_sections.items():
        kind = sections().get(key)
        check = getattr(kind, "check_names", None)
        if check is not None:
            out += list(check(value, key, names, ctrl_spec))
    return out


def _controller_names(ctrl_spec, names: ModelNames, seen: set) -> list[SpecError]:
    """The errors of a controller section that the model's names reveal (Q/R/exclude of
    an LQR, a PD law's input and coordinate, ...), cheaply: nothing designed. Fields
    already reported by the section's schema are not reported twice."""
    kind = ctrl_spec.get("type", "constant") if isinstance(ctrl_spec, dict) else None
    if not isinstance(kind, str) or kind not in CONTROLLERS:
        return []
    try:
        found = CONTROLLERS.get(kind).check_section(ctrl_spec, "controller", names)
    except Exception:  # noqa: BLE001 - a value the schema refused; the constructor words it
        return []
    return [e for e in found if e.path not in seen]


_GAIN_ROLE = {"alpha": "it stabilizes holonomic constraints",
              "beta": "it stabilizes holonomic constraints",
              "sigma": "it stabilizes holonomic constraints",
              "gamma": "it stabilizes the velocity constraints"}


def gain_role(method: str, gain: str) -> str:
    """What a stabilization gain acts on in ``method`` (3.11-3.12, 3.17)."""
    if method == "yun_sarkar":
        return {"sigma": "holonomic constraints at velocity level, Ḣ + σH = 0 (3.17)",
                "gamma": "the velocity-level set, holonomic ones included: Ḧ + (σ + γ)Ḣ "
                         "+ γσH = 0 and Ṅ + γN = 0"}.get(gain, "")
    return {"alpha": "holonomic constraints, Ḧ + 2αḢ + β²H = 0 (3.11)",
            "beta": "holonomic constraints, Ḧ + 2αḢ + β²H = 0 (3.11)",
            "gamma": "nonholonomic constraints, Ṅ + γN = 0 (3.12)"}.get(gain, "")


def _suggest(name: str, valid: list[str]) -> str:
    """"; did you mean 'x'?" for the closest valid name (case first: ``X`` is ``x``)."""
    import difflib

    same_case = [v for v in valid if v.lower() == str(name).lower()]
    close = same_case or difflib.get_close_matches(str(name), valid, n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def used_gains(method: str, holonomic: bool, nonholonomic: bool) -> set[str]:
    """The stabilization gains ``method`` uses on a system with these constraints
    (3.11-3.12: alpha, beta act on holonomic H, gamma on nonholonomic N; 3.17: sigma
    and gamma on H, gamma also on N)."""
    if method in ("baumgarte", "lambda_dot"):
        return ({"alpha", "beta"} if holonomic else set()) | ({"gamma"} if nonholonomic
                                                               else set())
    if method == "yun_sarkar":
        return ({"sigma"} if holonomic else set()) | ({"gamma"} if holonomic or nonholonomic
                                                      else set())
    return set(default_gains(method))


SIMULATION_KIND = "dde.run.single"  # the simulation kind: its closure is the engine


def simulation_code() -> str:
    """The identity of the code every simulation runs: the simulation kind's module and
    every dde module it imports, transitively (derivation, formulations, integrators,
    terrains, writers, the spec handling: :func:`dde.identity.code_key`)."""
    return code_key([SIMULATION_KIND])


def _controller_code(kind: str) -> str:
    """The identity of a controller type's code: the modules of its class and bases and,
    if it is planned at build time, its planner's module, each with what it imports."""
    modules = object_modules(CONTROLLERS.get(kind))
    if kind in PLANNERS:
        modules += object_modules(PLANNERS.get(kind))
    return code_key(modules)


def _terrain_code(terrain) -> str:
    """The identity of the terrain types a spec uses (a plugin's too; dde's own are
    in the simulation's code already)."""
    if terrain is None:
        return ""
    types: set[str] = set()

    def walk(node) -> None:
        if isinstance(node, dict):
            if isinstance(node.get("type"), str):
                types.add(node["type"])
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    walk(terrain.to_spec())
    from dde.terrain import TERRAINS

    modules = [m for t in sorted(types) if t in TERRAINS for m in object_modules(TERRAINS[t])]
    return code_key(modules) if modules else ""


def _assemble(b: Built) -> Experiment:
    """Phase 2: derive, formulate, design the controller, close the loop."""
    spec, parts = b.spec, b._parts
    entry, system, terrain, method = parts["entry"], parts["system"], parts["terrain"], \
        parts["method"]
    params = dict(parts["params"])
    timings = {"resolve_s": parts.get("resolve_s", 0.0),
               **dict.fromkeys(("derive_s", "formulate_s", "design_s", "close_loop_s"), 0.0)}
    gcc0 = compiled.gcc_waited()
    clock = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        timings[name] += now - clock
        clock = now

    eom_key = f"{parts['sys_key']}:eom"
    if eom_key not in _SYSTEMS:
        _SYSTEMS[eom_key] = derive(system)
    eom = _SYSTEMS[eom_key]
    lap("derive_s")
    fos_key = f"{parts['sys_key']}:{method}"
    if fos_key not in _SYSTEMS:
        _SYSTEMS[fos_key] = formulate(eom, method)
    fos = _SYSTEMS[fos_key]
    lap("formulate_s")
    if getattr(entry, "kkt_preflight", False):  # model files (pipeline/analysis/kkt.py)
        preflight(fos, parts["q0"], dict(spec.initial.qdot), params, spec.initial.consistent)
    context = {"model": entry, "system": system, "eom": eom, "fos": fos, "terrain": terrain,
               "params": dict(params), "spec": spec, "base_dir": parts.get("base_dir")}
    controller = design_controller(spec.controller, fos, "controller", context)
    lap("design_s")
    loop_key = f"{fos_key}:{controller.structure()}"
    loop = _LOOPS.get(loop_key)
    if loop is None:
        loop = _LOOPS[loop_key] = close_loop(fos, controller)
    lap("close_loop_s")
    timings["compile_s"] = compiled.gcc_waited() - gcc0
    params.update(controller.parameters())
    missing = [n for n in loop.param_names if n not in params]
    if missing:  # pragma: no cover - structure/values mismatch would be a bug
        raise RuntimeError(f"parameters without values: {missing}")
    return Experiment(
        name=spec.name,
        model=entry,
        terrain=terrain,
        loop=loop,
        params={n: params[n] for n in loop.param_names},
        q0=parts["q0"],
        qd0=dict(spec.initial.qdot),
        lambda0=parts["lam0"],
        consistent=spec.initial.consistent,
        disturbances=parts["disturbances"],
        t_end=spec.horizon.t_end,
        dt=spec.horizon.dt,
        solver=SolverOptions(spec.solver.method, spec.solver.rtol, spec.solver.atol,
                             _max_step(spec.solver.max_step, controller.max_step(params)),
                             compile=getattr(spec.solver, "compile", "auto"),
                             max_total_steps=limits.step_budget(spec.limits, spec.horizon)),
        max_residual=spec.solver.max_residual,
        spec=b.resolved,
        controller=controller,
        timings=timings,
    )


def _max_step(from_spec: float, from_controller: float) -> float:
    """The tighter of the spec's step cap and the controller's (0 means none)."""
    caps = [c for c in (from_spec, from_controller) if c > 0]
    return min(caps) if caps else 0.0


def build(raw: dict, base_dir: Path | None = None) -> Built:
    """Resolve ``raw`` and assemble its experiment (validates everything)."""
    b = resolve(raw, base_dir)
    b.experiment  # noqa: B018 - force phase 2 so every error surfaces here
    return b

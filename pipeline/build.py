"""From a validated spec to an :class:`~pipeline.experiment.Experiment`.

Model derivation, formulation and the closed loop are built once per process
for each structure (model, terrain type tree, formulation, controller shape);
parameter values are inputs of the compiled functions, so experiments that
differ only in numbers share one compiled closed loop.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from pipeline.control.laws import controller_from_spec
from pipeline.errors import SpecError
from pipeline.experiment import Disturbance, Experiment
from pipeline.mechanics import derive, formulate
from pipeline.models import get_model, model_names
from pipeline.simulate.closed_loop import ClosedLoop, close_loop
from pipeline.simulate.integrators import SolverOptions
from pipeline.spec import Spec, default_gains, spec_hash, validate_structure

_SYSTEMS: dict[str, Any] = {}


def _source_hash(obj) -> str:
    """Hash of the source file defining ``obj`` (controller plugins join the spec_hash)."""
    import hashlib
    import inspect

    try:
        src = inspect.getsource(inspect.getmodule(obj))
    except (OSError, TypeError):
        return ""
    return hashlib.sha256(src.encode()).hexdigest()[:12]
_LOOPS: dict[str, ClosedLoop] = {}


@dataclass
class Built:
    spec: Spec
    resolved: dict
    spec_hash: str
    experiment: Experiment


def _terrain(entry, spec: Spec):
    if not entry.uses_terrain:
        if spec.terrain and spec.terrain.get("type", "flat") != "flat":
            raise SpecError("terrain", f"model {entry.name} does not use a terrain",
                            spec.terrain.get("type"))
        return None
    from pipeline.terrain import terrain_from_spec

    return terrain_from_spec(spec.terrain or {"type": "flat"}, "terrain")


def build(raw: dict) -> Built:
    """Validate ``raw`` (after extends/overrides) and build its experiment."""
    spec = validate_structure(raw)
    try:
        entry = get_model(spec.model.name)
    except KeyError:
        raise SpecError("model.name", "unknown model", spec.model.name, model_names()) from None
    terrain = _terrain(entry, spec)
    t_struct = json.dumps(terrain.structure(), sort_keys=True) if terrain is not None else "none"
    sys_key = f"{entry.name}:{entry.code_version()}:{t_struct}"
    if sys_key not in _SYSTEMS:
        system = entry.build(terrain)
        _SYSTEMS[sys_key] = (system, derive(system))
    system, eom = _SYSTEMS[sys_key]

    # parameters
    own = [p for p in system.parameters if not p.name.startswith("terrain_")]
    own_names = [p.name for p in own]
    params: dict[str, float] = system.parameter_defaults()
    for k, v in spec.model.params.items():
        if k not in own_names:
            raise SpecError(f"model.params.{k}", f"unknown parameter of {entry.name}", k,
                            own_names)
        params[k] = float(v)
    for p in own:
        if p.positive and params[p.name] <= 0:
            raise SpecError(f"model.params.{p.name}", "must be > 0", params[p.name])
    if terrain is not None:
        for k, v in terrain.parameters().items():
            params[f"terrain_{k}"] = float(v)

    # formulation
    method = spec.formulation.method or entry.default_formulation
    gains_default = default_gains(method)
    gains = {k: float(entry.default_gains.get(k, v)) for k, v in gains_default.items()}
    for k in ("alpha", "beta", "gamma", "sigma"):
        val = getattr(spec.formulation, k)
        if val is not None:
            if k not in gains:
                raise SpecError(f"formulation.{k}", f"not a gain of {method}", k, sorted(gains))
            gains[k] = float(val)
    if method == "gear" and spec.solver.method != "idas":
        raise SpecError("solver.method", "the gear formulation is an implicit DAE: use idas",
                        spec.solver.method, ["idas"])
    fos_key = f"{sys_key}:{method}"
    fos = _SYSTEMS.get(fos_key)
    if fos is None:
        fos = _SYSTEMS[fos_key] = formulate(eom, method)
    params.update(gains)

    # controller and closed loop
    context = {"model": entry, "system": system, "eom": eom, "fos": fos, "terrain": terrain,
               "params": dict(params), "spec": spec}
    controller = controller_from_spec(spec.controller, fos, "controller", context)
    loop_key = f"{fos_key}:{controller.structure()}"
    loop = _LOOPS.get(loop_key)
    if loop is None:
        loop = _LOOPS[loop_key] = close_loop(fos, controller)
    params.update(controller.parameters())
    missing = [n for n in loop.param_names if n not in params]
    if missing:  # pragma: no cover - structure/values mismatch would be a bug
        raise RuntimeError(f"parameters without values: {missing}")

    # initial state
    coords = system.coordinate_names
    q0 = dict(entry.initial(params)) if entry.initial else {}
    for section, values in (("q", spec.initial.q), ("qdot", spec.initial.qdot)):
        for k in values:
            if k not in coords:
                raise SpecError(f"initial.{section}.{k}", "unknown coordinate", k, coords)
    q0.update(spec.initial.q)
    lam0 = spec.initial.lambda_
    n_extra = fos.nx - 2 * fos.nq
    if lam0 is not None:
        if method != "lambda_dot":
            raise SpecError("initial.lambda",
                            f"only lambda_dot has multiplier states, not {method}")
        if len(lam0) != n_extra:
            raise SpecError("initial.lambda", f"needs {n_extra} values", lam0)

    disturbances = []
    for i, d in enumerate(spec.disturbances):
        if d.state not in fos.state_names:
            raise SpecError(f"disturbances[{i}].state", "unknown state", d.state, fos.state_names)
        if d.t > spec.horizon.t_end:
            raise SpecError(f"disturbances[{i}].t", "after the end of the horizon", d.t)
        disturbances.append(Disturbance(d.t, d.state, d.impulse, d.consistent))
    if spec.horizon.dt > spec.horizon.t_end:
        raise SpecError("horizon.dt", "larger than horizon.t_end", spec.horizon.dt)
    if spec.horizon.t_end / spec.horizon.dt > 5_000_000:
        raise SpecError("horizon.dt", "output grid longer than 5e6 points", spec.horizon.dt)

    resolved = spec.model_dump(by_alias=True, exclude_none=False)
    resolved["model"]["params"] = {k: params[k] for k in own_names}
    resolved["formulation"] = {"method": method, **gains}
    resolved["terrain"] = terrain.to_spec() if terrain is not None else None
    resolved["controller"] = spec.controller or {"type": "constant"}
    resolved["initial"]["q"] = q0
    code = entry.code_version() + _source_hash(type(controller))
    h = spec_hash(resolved, code)
    exp = Experiment(
        name=spec.name,
        model=entry,
        terrain=terrain,
        loop=loop,
        params={n: params[n] for n in loop.param_names},
        q0=q0,
        qd0=dict(spec.initial.qdot),
        lambda0=lam0,
        consistent=spec.initial.consistent,
        disturbances=disturbances,
        t_end=spec.horizon.t_end,
        dt=spec.horizon.dt,
        solver=SolverOptions(spec.solver.method, spec.solver.rtol, spec.solver.atol,
                             spec.solver.max_step),
        max_residual=spec.solver.max_residual,
        spec=resolved,
        controller=controller,
    )
    return Built(spec, resolved, h, exp)

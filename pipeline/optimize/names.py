"""The names an ``optimize:`` section uses, checked cheaply against the model's (issue 30:
``dde validate`` without ``--deep`` reports what ``dde optimize`` would reject, nothing
derived or designed). The problem's own checks (:func:`dde.optimize.problem.build_problem`)
stay; these report a subset of them, every one in the same pass as the spec's others.

A decision signal is a model input or a set-point ``<coordinate>_desired``: of the ``pd``
laws written in the controller section, or of any coordinate when the controller is
planned (its laws are known after its design only)."""

from __future__ import annotations

from typing import Any

from dde.errors import SpecError


def section_names(cfg: Any, path: str, names: Any, controller: dict | None) -> list[SpecError]:
    """Every unknown name of the validated section ``cfg`` (decision signals, effort
    weights, terminal targets, bounds)."""
    inputs, states, coords = list(names.inputs), list(names.states), list(names.coordinates)
    ctrl = controller if isinstance(controller, dict) else {}
    if ctrl.get("type", "constant") == "pd" and isinstance(ctrl.get("laws"), dict):
        setpoints = [f"{(law or {}).get('coordinate', str(n).removeprefix('tau_'))}_desired"
                     for n, law in ctrl["laws"].items() if isinstance(law, dict)]
    elif ctrl.get("type", "constant") in ("constant", "pd"):
        setpoints = []
    else:  # planned: its pd laws are known once designed
        setpoints = [f"{c}_desired" for c in coords]
    out = [SpecError(f"{path}.inputs.{n}", "not a model input nor a set-point "
                     "<coord>_desired of the controller's pd laws", n, inputs + setpoints)
           for n in cfg.inputs if n not in inputs + setpoints]
    effort = cfg.objective.effort if cfg.objective is not None else {}
    out += [SpecError(f"{path}.objective.effort.{n}", "neither a model input nor a decision "
                      "signal", n, inputs + list(cfg.inputs))
            for n in effort if n not in inputs and n not in cfg.inputs]
    rate = cfg.objective.rate if cfg.objective is not None else {}
    out += [SpecError(f"{path}.objective.rate.{n}", "not a decision signal", n,
                      list(cfg.inputs)) for n in rate if n not in cfg.inputs]
    for key, where in (("terminal", cfg.terminal), ("bounds", cfg.bounds)):
        out += [SpecError(f"{path}.{key}.{n}", "unknown state", n, states)
                for n in where if n not in states]
    return out

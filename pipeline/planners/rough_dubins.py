"""Build-time planning of ``rough_dubins`` (thesis 5.2.3): a short probe run of the model
(spin-up, then a steady turn) measures the speeds and the turning radius; the Dubins
schedule follows from them. Nothing is typed in."""

from __future__ import annotations

import json

import numpy as np

from dde.controllers.rough_dubins import MODEL, RoughDubinsController
from dde.controllers.sfeir_dubins import dubins_schedule
from dde.errors import SpecError
from dde.planners.build_runs import _CACHE, _columns, centre_path, simulate_design_run
from dde.planners.registry import register_planner
from dde.planners.sfeir_dubins import _probe_plan, _probe_speeds


def _require_model(context: dict, path: str, kind: str) -> None:
    model = context.get("model")
    if model is None or model.name != MODEL:
        raise SpecError(f"{path}.type", f"{kind} drives the {MODEL} model only",
                        getattr(model, "name", None), [MODEL])


def design(spec: dict, fos, path: str, context: dict) -> RoughDubinsController:
    """Validate a ``rough_dubins`` section, plan it on the model, return the law."""
    _require_model(context, path, "rough_dubins")
    options = RoughDubinsController.validate(spec, path)
    return RoughDubinsController(options, fos, path, context,
                                 design=plan(options, path, context, fos))


register_planner("rough_dubins", design)


def plan(options: dict, path: str, context: dict, fos) -> dict:
    """The plan of 5.2.3 from the probe's measured speeds and turning radius."""
    o, params = options, context["params"]
    if o["d_turn"] >= 0.5 * params["l"]:
        raise SpecError(f"{path}.d_turn", "must be inside the axle (< l/2)", o["d_turn"])
    spec = context.get("spec")
    q0 = dict(context["model"].initial(params))
    if spec is not None:
        q0.update(spec.initial.q)
    th0 = float(q0.get("theta", 0.0))
    start = (0.5 * (q0["x1"] + q0["x2"]), 0.5 * (q0["y1"] + q0["y2"]), th0)
    pr = probe(context, o, path, fos)
    v_s, v_t, rho = pr["v_straight"], pr["v_turn"], pr["rho_turn"]
    th = o["t_hold"]
    v_hold = (v_s * th - pr["lag"]) / th
    # d > 0 (towards wheel 1) turns right: the offset on a left arc is −d_turn
    return {**dubins_schedule(o, path, start, rho, v_hold, v_s, v_t, -o["d_turn"]),
            "v_pred": v_s, "phi_dot_pred": pr["phi_dot_straight"], "v_hold": v_hold,
            "v_straight": v_s, "v_turn": v_t, "probe": pr, "correction": "measured"}


def probe(context: dict, options: dict, path: str, fos) -> dict:
    """Straight speed, spin-up lag, steady turn speed and radius of the model (build time).

    Spin-up from rest with the disk centred for ``probe.t_straight`` seconds, then a steady
    left turn at d = −d_turn for ``probe.t_turn`` seconds, under the planned law. The left
    and right turns are mirror images (the model is symmetric under swapping the wheels).
    """
    o, params = options, context["params"]
    if o.get("probe_ground", "terrain") == "flat":  # calibrate on the relief levelled
        terrain = context.get("terrain")
        level = terrain.level_parameters() if terrain is not None else {}
        if level is None:
            raise SpecError(f"{path}.probe_ground", f"terrain type {terrain.type_name!r} "
                            "cannot be levelled for the probe", "flat", ["terrain"])
        params = {**params, **{f"terrain_{k}": float(v) for k, v in level.items()}}
        context = {**context, "params": params}
    key = ("probe", id(fos), json.dumps(params, sort_keys=True),
           json.dumps({k: o[k] for k in ("alpha_rate", "d_turn", "gains", "transition", "probe")},
                      sort_keys=True))
    if key in _CACHE:
        return _CACHE[key]
    pr = o["probe"]
    t_end = pr["t_straight"] + pr["t_turn"]
    probe_ctrl = RoughDubinsController(o, fos, path, context,
                                       design=_probe_plan(o, -o["d_turn"]))
    t, X, names, _ = simulate_design_run(context, probe_ctrl, t_end, pr["dt"])
    cx, cy = centre_path(X, names, params)
    vx, vy = np.gradient(cx, t), np.gradient(cy, t)
    v = np.hypot(vx, vy)
    (theta_dot, phi_dot) = _columns(X, names, "theta_dot", "phi_dot")
    straight, turn, v_s, lag, v_t = _probe_speeds(t, v, o, path, 3.0, 2e-3)
    out = {"v_straight": v_s, "lag": lag, "v_turn": v_t,
           "rho_turn": float(np.mean(v[turn] / theta_dot[turn])),
           "phi_dot_straight": float(np.mean(phi_dot[straight])),
           "phi_dot_turn": float(np.mean(phi_dot[turn])), "speed_gain": v_t / v_s}
    if out["rho_turn"] <= 0:
        raise SpecError(f"{path}.d_turn", "a negative offset did not turn left", o["d_turn"])
    _CACHE[key] = out
    return out

"""Build-time design of ``bump_correction`` (Fig. 5.13): d_d(t) = Σ_k c_k exp(−(t − t_k)²/2w²),
Gaussian pulses around the time the wheels meet the terrain's relief, with c computed by
simulating the model: the uncorrected run (c = 0, the same law and terrain) is simulated,
then a few Gauss–Newton steps minimise the heading error θ − θ(0) (and, weighted, the
lateral offset from the straight line of the start pose) from the bump on, each step one
simulation of the model. The step uses the quasi-static sensitivity of the yaw rate
to d, ∂θ̇/∂d = φ̇ ∂(sin β)/∂d from the model's own static tilt under the P law; the
simulations are exact, so the approximation only slows the convergence.
"""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np

from dde.controllers.bump_correction import REPORT, BumpCorrectionController
from dde.planners.build_runs import _CACHE, _columns, centre_path, simulate_design_run
from dde.planners.registry import register_planner
from dde.planners.rough_dubins import _require_model


def design(spec: dict, fos, path: str, context: dict) -> BumpCorrectionController:
    """Validate a ``bump_correction`` section, design its pulses on the model, return the law."""
    _require_model(context, path, "bump_correction")
    options = BumpCorrectionController.validate(spec, path)
    ctrl = BumpCorrectionController(options, fos, path, context, centres=[0.0],
                                    width=options["basis"]["spacing"])
    optimize(ctrl, context, fos)
    return ctrl


register_planner("bump_correction", design)


def optimize(ctrl: BumpCorrectionController, context: dict, fos) -> None:
    """Gauss–Newton on the pulse coefficients of ``ctrl`` (set in place), each step
    one simulation of the model from the bump on."""
    o, params = ctrl.options, context["params"]
    spec = context.get("spec")
    t_end = spec.horizon.t_end if spec is not None else 50.0
    dt = spec.horizon.dt if spec is not None else 0.02
    key = hashlib.sha256(json.dumps(
        [id(fos), params, o, t_end, dt, spec.model_dump(mode="json") if spec else None],
        sort_keys=True, default=str).encode()).hexdigest()
    if key in _CACHE:
        ctrl.centres, ctrl.coef, ctrl.report = _CACHE[key]
        return
    if not o["enabled"]:  # d_d = 0: nothing to compute (saves a whole build-time run)
        ctrl.centres, ctrl.coef, ctrl.report = [0.0], np.zeros(1), dict.fromkeys(REPORT, 0.0)
        _CACHE[key] = (ctrl.centres, ctrl.coef, ctrl.report)
        return
    # the uncorrected run: where do the wheels meet the relief?
    zero = BumpCorrectionController(o, fos, ctrl.path, centres=[0.0], width=ctrl.width)
    t, X, names, _ = simulate_design_run(context, zero, t_end, dt)
    d1, d2 = _columns(X, names, "delta1", "delta2")
    touched = np.nonzero(np.maximum(np.abs(d1), np.abs(d2)) > 1e-3)[0]
    report = dict.fromkeys(REPORT, 0.0)
    if touched.size == 0:
        ctrl.centres, ctrl.coef = [0.0], np.zeros(1)
        ctrl.report = report
        _CACHE[key] = (ctrl.centres, ctrl.coef, ctrl.report)
        return
    t_in, t_out = float(t[touched[0]]), float(t[touched[-1]])
    b = o["basis"]
    ctrl.centres = list(np.arange(t_in - b["lead"], t_out + b["tail"] + 1e-9, b["spacing"]))
    runner = BumpCorrectionController(o, fos, ctrl.path, centres=ctrl.centres,
                                      width=ctrl.width)
    gain = _yaw_gain(params, o["gains"]["kp_d"])
    # the desired motion: the straight line of the start pose
    cx, cy = centre_path(X, names, params)
    base = {"theta0": float(X[0, names.index("theta")]), "x0": float(cx[0]),
            "y0": float(cy[0])}
    opt = o["optimize"]
    lam = opt["regularization"]
    # the optimisation runs end once the vehicle has settled after the relief
    t_opt = min(t_end, dt * math.ceil((ctrl.centres[-1] + opt["settle"]) / dt))

    def evaluate(c):
        vals = {f"corr_c{k}": float(v) for k, v in enumerate(c)}
        tt, XX, nn, _ = simulate_design_run(context, runner, t_opt, dt, vals)
        return tt, XX, nn

    def weights(tt):
        return np.where(tt > t_out, 1.0, opt["during_weight"])[tt >= t_in]

    def residual(tt, XX, nn, c):
        th, phd = _columns(XX, nn, "theta", "phi_dot")
        px, py = centre_path(XX, nn, params)
        n0 = (-math.sin(base["theta0"]), math.cos(base["theta0"]))
        lat = (px - base["x0"]) * n0[0] + (py - base["y0"]) * n0[1]
        m = tt >= t_in
        wt = weights(tt)
        r = np.concatenate([wt * (th - base["theta0"])[m], wt * opt["lateral_weight"] * lat[m],
                            math.sqrt(lam) * np.asarray(c)])
        return r, th, phd, m

    def jacobian(tt, XX, nn, m):
        """Quasi-static sensitivities: θ̇ = φ̇ ∂(sin β)/∂d · d, ẏ_⊥ = V (θ − θ_0)."""
        (phd,) = _columns(XX, nn, "phi_dot")
        px, py = centre_path(XX, nn, params)
        v = np.hypot(np.gradient(px, tt), np.gradient(py, tt))
        B = _pulses(tt, ctrl.centres, ctrl.width)
        rate = phd[:, None] * gain * B
        J_th = _cumtrapz(rate, tt)
        J_y = _cumtrapz(v[:, None] * J_th, tt)
        wt = weights(tt)[:, None]
        return np.vstack([wt * J_th[m], wt * opt["lateral_weight"] * J_y[m],
                          math.sqrt(lam) * np.eye(len(ctrl.centres))])

    c = np.zeros(len(ctrl.centres))
    keep = t <= t_opt + 1e-9
    t, X = t[keep], X[keep]
    r, th, _, m = residual(t, X, names, c)
    J = jacobian(t, X, names, m)
    cost0 = cost = float(r @ r)
    history = [cost]
    for _ in range(int(opt["iterations"])):
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        for _half in range(4):  # backtracking on the true (simulated) cost
            c_new = c + step
            tt, XX, nn = evaluate(c_new)
            r_new, _, _, m_new = residual(tt, XX, nn, c_new)
            if float(r_new @ r_new) < cost:
                break
            step = 0.5 * step
        else:
            break
        c, r, cost = c_new, r_new, float(r_new @ r_new)
        history.append(cost)
        J = jacobian(tt, XX, nn, m_new)
    ctrl.coef = c
    report.update(t_in=t_in, t_out=t_out, cost_uncorrected=cost0, cost=cost,
                  iterations=len(history) - 1, yaw_gain=gain,
                  d_peak=float(np.max(np.abs(_pulses(t, ctrl.centres, ctrl.width) @ c))))
    ctrl.report = report
    _CACHE[key] = (ctrl.centres, ctrl.coef, ctrl.report)


def _pulses(t: np.ndarray, centres, width: float) -> np.ndarray:
    """The basis exp(−(t − t_k)²/2w²) on a time grid, shape (len(t), len(centres))."""
    return np.exp(-((np.asarray(t)[:, None] - np.asarray(centres)[None, :]) ** 2)
                  / (2 * width**2))


def _cumtrapz(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    out = np.zeros_like(y)
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t)[:, None], axis=0)
    return out


def _yaw_gain(params: dict, kp_d: float, h: float = 1e-3) -> float:
    """∂(sin β)/∂d at rest, disk centred, under the P law on d (static tilt, flat ground)."""
    from dde.models.rough_terrain_vehicle import static_state

    own = {k: v for k, v in params.items() if not k.startswith("terrain_")}
    bp = static_state(own, h, kp_d)["beta"]
    bm = static_state(own, -h, kp_d)["beta"]
    return float((math.sin(bp) - math.sin(bm)) / (2 * h))

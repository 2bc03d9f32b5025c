"""Open-loop laws for the rough-terrain vehicle (thesis 5.2.3, 5.43), planned at build time.

Two controllers for ``rough_terrain_vehicle``, both the PD laws 5.43 on α and d

    τ_d = f_d d̈_d + k_d,d (ḋ_d − ḋ) + k_p,d (d_d − d),
    τ_α = f_α α̈_d + k_d,α (α̇_d − α̇) + k_p,α (α_d − α),   α_d = α̇_d t,

(the thesis adds d̈_d and α̈_d unscaled by any inertia: f_d = f_α = 1 as printed),
which differ in how d_d(t) is chosen:

``rough_dubins`` (Figs. 5.11–5.12) — the circle–line–circle schedule of 5.2.3: disk
centred for ``t_hold`` while the speed settles, then −d_turn on a left arc (the disk
towards wheel 2 loads it, tilts the axle and turns left), 0 on the straight, +d_turn
on a right arc, centred after arrival. The plan is the Dubins path (``pipeline.paths``)
from the pose reached at ``t_hold`` to ``goal`` with the turning radius and speeds the
model actually has, measured by a short simulation of the model itself at build time
(spin-up on a straight line, then a steady turn at d_turn): nothing is typed in. The
vehicle's position is the axle centre P_c (5.23). Plan parameters and references are
those of ``sfeir_dubins`` (``plan_x``, ``plan_y``, ``plan_arrival``, ``plan_T1..3``, ...),
whose machinery is reused.

``bump_correction`` (Fig. 5.13) — d_d(t) = Σ_k c_k exp(−(t − t_k)²/2w²), Gaussian
pulses around the time the wheels meet the terrain's relief, with c computed at build
time: the uncorrected run (c = 0, the same law and terrain) is simulated, then a few
Gauss–Newton steps minimise the heading error θ − θ(0) (and, weighted, the lateral
offset from the straight line of the start pose) from the bump on, each step one
simulation of the model. The step uses the quasi-static sensitivity of the yaw rate
to d, ∂θ̇/∂d = φ̇ ∂(sin β)/∂d from the model's own static tilt under the P law; the
simulations are exact, so the approximation only slows the convergence.

Spec::

    controller:
      type: rough_dubins
      goal: [30.0, 30.0, 0.0]
      alpha_rate: -10.0     # α̇_d [rad/s]; negative drives forward
      d_turn: 1.0           # |d_d| on arcs [m]
      t_hold: 4.0           # disk centred while the speed settles [s]
      gains: {kp_alpha: 100, kd_alpha: 10, ff_alpha: 1, kp_d: 10000, kd_d: 100, ff_d: 1}
      transition: 1.0       # width of the tanh steps of d_d [s]
      word: null            # force a Dubins word (default: shortest)
      probe: {t_straight: 10.0, t_turn: 20.0, dt: 0.05}

    controller:
      type: bump_correction
      alpha_rate: -20.0
      gains: {...}                       # as above
      basis: {spacing: 0.25, lead: 1.0, tail: 2.0}
      optimize: {iterations: 3, lateral_weight: 0.2, during_weight: 0.02,
                 regularization: 1e-2, settle: 4.0}
      enabled: true                      # false: c = 0 (the uncorrected run)
"""

from __future__ import annotations

import hashlib
import json
import math

import casadi as ca
import numpy as np

from pipeline.control.ctrl_sfeir_dubins import (
    SfeirDubinsController,
    _goal,
    _mapping,
    _probe_plan,
    _probe_speeds,
    _word,
)
from pipeline.control.laws import Controller, PDController, _number, register_controller
from pipeline.errors import SpecError

GAINS = {"kp_alpha": 100.0, "kd_alpha": 10.0, "ff_alpha": 1.0, "kp_d": 10000.0, "kd_d": 100.0,
         "ff_d": 1.0}  # Table 5.3, 5.43 (feedforward as printed)
PROBE = {"t_straight": 10.0, "t_turn": 20.0, "dt": 0.05}
BASIS = {"spacing": 0.25, "lead": 1.0, "tail": 2.0}
OPTIMIZE = {"iterations": 3, "lateral_weight": 0.2, "during_weight": 0.02, "regularization": 1e-2,
            "settle": 4.0}
MODEL = "rough_terrain_vehicle"
REPORT = ("t_in", "t_out", "cost_uncorrected", "cost", "iterations", "yaw_gain", "d_peak")
_CACHE: dict = {}


# --------------------------------------------------------------------------- shared helpers
def _require_model(context: dict, path: str, kind: str) -> None:
    model = context.get("model")
    if model is None or model.name != MODEL:
        raise SpecError(f"{path}.type", f"{kind} drives the {MODEL} model only",
                        getattr(model, "name", None), [MODEL])


def _laws(gains: dict, alpha_rate: float, d_desired: dict) -> dict:
    return {"laws": {
        "tau_alpha": {"coordinate": "alpha", "kp": gains["kp_alpha"], "kd": gains["kd_alpha"],
                      "feedforward": gains["ff_alpha"],
                      "desired": {"type": "ramp", "slope": alpha_rate}},
        "tau_d": {"coordinate": "d", "kp": gains["kp_d"], "kd": gains["kd_d"],
                  "feedforward": gains["ff_d"], "desired": d_desired},
    }}


def _simulate(context: dict, controller, t_end: float, dt: float, values: dict | None = None,
              solver: dict | None = None):
    """Simulate the model under ``controller`` at build time: (t, X, state names, loop).

    Same initial state as the experiment (the model's defaults and the spec's
    initial.q), the spec's tolerances; ``values`` overrides controller parameters.
    """
    from pipeline.simulate.closed_loop import close_loop
    from pipeline.simulate.initial import initial_state
    from pipeline.simulate.integrators import SolverOptions, integrate_segment

    fos, params, spec = context["fos"], context["params"], context.get("spec")
    loop_key = ("loop", id(fos), controller.structure())
    loop = _CACHE.get(loop_key)
    if loop is None:
        loop = _CACHE[loop_key] = close_loop(fos, controller)
    s = fos.eom.system
    q0 = dict(context["model"].initial(params)) if context["model"].initial else {}
    qd0 = {}
    if spec is not None:
        q0.update(spec.initial.q)
        qd0.update(spec.initial.qdot)
    coords = s.coordinate_names
    p_sys = np.array([params[n] for n in s.parameter_names])
    x0 = initial_state(fos, np.array([q0.get(c, 0.0) for c in coords]),
                       np.array([qd0.get(c, 0.0) for c in coords]), p_sys)
    x0 = np.concatenate([x0, np.zeros(loop.x.numel() - x0.size)])
    cp = {**controller.parameters(), **(values or {})}
    p = np.array([params[n] if n in params else cp[n] for n in loop.param_names])
    grid = np.linspace(0.0, t_end, int(round(t_end / dt)) + 1)
    sv = solver or {}
    if spec is not None:
        sv = {"rtol": spec.solver.rtol, "atol": spec.solver.atol, **sv}
    # CasADi's VM: this model's Jacobian is far above the engine's COMPILE_MAX, and the
    # "auto" test would build the whole (t, x, p) Jacobian (~5 s) only to find that out
    opts = SolverOptions("cvodes_bdf", sv.get("rtol", 1e-8), sv.get("atol", 1e-10),
                         controller.max_step(values), compile="never")  # the law as run
    X, stats = integrate_segment(loop, x0, grid, p, opts)
    return grid, X, list(fos.state_names), stats


def _columns(X, names, *cols):
    return [X[:, names.index(c)] for c in cols]


def centre_path(X, names, params: dict) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal position of the axle centre P_c,1 (5.23) along a state history."""
    from pipeline.models.rough_terrain_vehicle import centre_xy

    q = dict(zip(("x1", "y1", "delta1", "theta", "beta", "r1"),
                 _columns(X, names, "x1", "y1", "delta1", "theta", "beta", "r1"), strict=True))
    return centre_xy(q, params["l"])


# --------------------------------------------------------------------------- rough_dubins
class RoughDubinsController(SfeirDubinsController):
    """5.43 with a Dubins disk-offset schedule planned on the model (5.2.3, Figs. 5.11–5.12)."""

    type_name = "rough_dubins"
    equations = "5.43, 5.2.3"
    keys = ("goal", "alpha_rate", "d_turn", "t_hold", "gains", "transition", "word", "probe")

    def __init__(self, spec: dict, fos, path: str = "controller", context: dict | None = None,
                 *, _plan: dict | None = None):
        context = context or {}
        self.context, self.path = context, path
        if _plan is None:
            _require_model(context, path, "rough_dubins")
            self.options = self._validate_rough(spec, path)
            self.plan = self._plan_rough(context, fos)
        else:
            self.options, self.plan = spec, _plan
        o, sched = self.options, self.plan["schedule"]
        PDController.__init__(self, _laws(o["gains"], o["alpha_rate"], {
            "type": "schedule", "initial": 0.0, "times": sched["times"],
            "values": sched["values"], "transition": o["transition"]}), fos, path)

    @staticmethod
    def _validate_rough(spec: dict, path: str) -> dict:
        out = {"goal": _goal(spec, path, [30.0, 30.0, 0.0]),
               "alpha_rate": _number(spec, "alpha_rate", path),
               "d_turn": _number(spec, "d_turn", path),
               "t_hold": _number(spec, "t_hold", path, 4.0),
               "transition": _number(spec, "transition", path, 1.0)}
        if out["alpha_rate"] == 0:
            raise SpecError(f"{path}.alpha_rate", "must be non-zero (the disk must spin)", 0)
        for k in ("d_turn", "t_hold", "transition"):
            if out[k] <= 0:
                raise SpecError(f"{path}.{k}", "must be > 0", out[k])
        out["word"] = _word(spec, path)
        out["gains"] = _mapping(spec, "gains", GAINS, path)
        out["probe"] = _mapping(spec, "probe", PROBE, path)
        for k, v in out["probe"].items():
            if v <= 0:
                raise SpecError(f"{path}.probe.{k}", "must be > 0", v)
        out["correction"] = "measured"
        return out

    def _plan_rough(self, context: dict, fos) -> dict:
        o, params = self.options, context["params"]
        if o["d_turn"] >= 0.5 * params["l"]:
            raise SpecError(f"{self.path}.d_turn", "must be inside the axle (< l/2)", o["d_turn"])
        spec = context.get("spec")
        q0 = dict(context["model"].initial(params))
        if spec is not None:
            q0.update(spec.initial.q)
        th0 = float(q0.get("theta", 0.0))
        start = (0.5 * (q0["x1"] + q0["x2"]), 0.5 * (q0["y1"] + q0["y2"]), th0)
        pr = probe(context, self, fos)
        v_s, v_t, rho = pr["v_straight"], pr["v_turn"], pr["rho_turn"]
        th = o["t_hold"]
        v_hold = (v_s * th - pr["lag"]) / th
        # d > 0 (towards wheel 1) turns right: the offset on a left arc is −d_turn
        return {**self._dubins_schedule(start, rho, v_hold, v_s, v_t, -o["d_turn"]),
                "v_pred": v_s, "phi_dot_pred": pr["phi_dot_straight"], "v_hold": v_hold,
                "v_straight": v_s, "v_turn": v_t, "probe": pr, "correction": "measured"}


register_controller(RoughDubinsController, set(RoughDubinsController.keys))


def probe(context: dict, ctrl: RoughDubinsController, fos) -> dict:
    """Straight speed, spin-up lag, steady turn speed and radius of the model (build time).

    Spin-up from rest with the disk centred for ``probe.t_straight`` seconds, then a steady
    left turn at d = −d_turn for ``probe.t_turn`` seconds, under the planned law. The left
    and right turns are mirror images (the model is symmetric under swapping the wheels).
    """
    o, params = ctrl.options, context["params"]
    key = ("probe", id(fos), json.dumps(params, sort_keys=True),
           json.dumps({k: o[k] for k in ("alpha_rate", "d_turn", "gains", "transition", "probe")},
                      sort_keys=True))
    if key in _CACHE:
        return _CACHE[key]
    pr = o["probe"]
    t_end = pr["t_straight"] + pr["t_turn"]
    probe_ctrl = RoughDubinsController(o, fos, ctrl.path, context,
                                       _plan=_probe_plan(o, -o["d_turn"]))
    t, X, names, _ = _simulate(context, probe_ctrl, t_end, pr["dt"])
    cx, cy = centre_path(X, names, params)
    vx, vy = np.gradient(cx, t), np.gradient(cy, t)
    v = np.hypot(vx, vy)
    (theta_dot, phi_dot) = _columns(X, names, "theta_dot", "phi_dot")
    straight, turn, v_s, lag, v_t = _probe_speeds(t, v, o, ctrl.path, 3.0, 2e-3)
    out = {"v_straight": v_s, "lag": lag, "v_turn": v_t,
           "rho_turn": float(np.mean(v[turn] / theta_dot[turn])),
           "phi_dot_straight": float(np.mean(phi_dot[straight])),
           "phi_dot_turn": float(np.mean(phi_dot[turn])), "speed_gain": v_t / v_s}
    if out["rho_turn"] <= 0:
        raise SpecError(f"{ctrl.path}.d_turn", "a negative offset did not turn left", o["d_turn"])
    _CACHE[key] = out
    return out


# --------------------------------------------------------------------------- bump_correction
class BumpCorrectionController(Controller):
    """5.43 with d_d(t) a sum of Gaussian pulses computed at build time (Fig. 5.13)."""

    type_name = "bump_correction"
    equations = "5.43, 5.2.3 (open-loop bump rejection)"
    keys = ("alpha_rate", "gains", "basis", "optimize", "enabled")

    def __init__(self, spec: dict, fos, path: str = "controller", context: dict | None = None,
                 *, _centres: list | None = None, _width: float | None = None):
        context = context or {}
        self.path = path
        if _centres is not None:  # an inner copy with given basis (build-time runs)
            self.options, self.centres, self.width = spec, list(_centres), float(_width)
            self.coef = np.zeros(len(self.centres))
            self.report = dict.fromkeys(REPORT, 0.0)
            return
        _require_model(context, path, "bump_correction")
        o = {"alpha_rate": _number(spec, "alpha_rate", path),
             "gains": _mapping(spec, "gains", GAINS, path),
             "basis": _mapping(spec, "basis", BASIS, path),
             "optimize": _mapping(spec, "optimize", OPTIMIZE, path)}
        enabled = spec.get("enabled", True)
        if not isinstance(enabled, bool):
            raise SpecError(f"{path}.enabled", "must be true or false", enabled)
        o["enabled"] = enabled
        if o["basis"]["spacing"] <= 0:
            raise SpecError(f"{path}.basis.spacing", "must be > 0", o["basis"]["spacing"])
        it = o["optimize"]["iterations"]
        if it < 0 or it != int(it):
            raise SpecError(f"{path}.optimize.iterations", "must be a whole number >= 0", it)
        self.options = o
        self.width = o["basis"]["spacing"]
        self._optimize(context, fos)

    # ---- controller protocol -------------------------------------------------------------
    def parameters(self) -> dict[str, float]:
        g, o = self.options["gains"], self.options
        out = {f"tau_alpha_{k}": g[f"{k}_alpha"] for k in ("kp", "kd")}
        out["tau_alpha_feedforward"] = g["ff_alpha"]
        out.update({f"tau_d_{k}": g[f"{k}_d"] for k in ("kp", "kd")})
        out["tau_d_feedforward"] = g["ff_d"]
        out["alpha_rate"] = o["alpha_rate"]
        out["corr_width"] = self.width
        for k, (tk, ck) in enumerate(zip(self.centres, self.coef, strict=True)):
            out[f"corr_t{k}"] = float(tk)
            out[f"corr_c{k}"] = float(ck)
        for k in REPORT:
            out[f"corr_{k}"] = float(self.report[k])
        return out

    def _shape(self) -> str:
        return f"pulses={len(self.centres)}"

    def max_step(self, values: dict | None = None) -> float:
        """Half a pulse width while any pulse is active, so no step skips one."""
        p = {**self.parameters(), **(values or {})}
        active = any(v != 0 for k, v in p.items() if k.startswith("corr_c"))
        return 0.5 * p["corr_width"] if active else 0.0

    def _desired(self, t, p):
        d = 0 * t
        w = p("corr_width")
        for k in range(len(self.centres)):
            d = d + p(f"corr_c{k}") * ca.exp(-((t - p(f"corr_t{k}")) ** 2) / (2 * w * w))
        return p("alpha_rate") * t, d

    def expression(self, t, fos, p):
        coords = fos.eom.system.coordinate_names
        a_d, d_d = self._desired(t, p)
        out = []
        for name in fos.input_names:
            coord = name.removeprefix("tau_")
            r = a_d if coord == "alpha" else d_d
            rd, i = ca.jacobian(r, t), coords.index(coord)
            out.append(p(f"{name}_feedforward") * ca.jacobian(rd, t)
                       + p(f"{name}_kp") * (r - fos.q[i]) + p(f"{name}_kd") * (rd - fos.qd[i]))
        return ca.vertcat(*out)

    def reference(self, t, fos, p):
        a_d, d_d = self._desired(t, p)
        return {"alpha_desired": a_d, "alpha_dot_desired": ca.jacobian(a_d, t),
                "d_desired": d_d, "d_dot_desired": ca.jacobian(d_d, t)}

    # ---- the build-time optimisation -------------------------------------------------------
    def _optimize(self, context: dict, fos) -> None:
        o, params = self.options, context["params"]
        spec = context.get("spec")
        t_end = spec.horizon.t_end if spec is not None else 50.0
        dt = spec.horizon.dt if spec is not None else 0.02
        key = hashlib.sha256(json.dumps(
            [id(fos), params, o, t_end, dt, spec.model_dump(mode="json") if spec else None],
            sort_keys=True, default=str).encode()).hexdigest()
        if key in _CACHE:
            self.centres, self.coef, self.report = _CACHE[key]
            return
        if not o["enabled"]:  # d_d = 0: nothing to compute (saves a whole build-time run)
            self.centres, self.coef, self.report = [0.0], np.zeros(1), dict.fromkeys(REPORT, 0.0)
            _CACHE[key] = (self.centres, self.coef, self.report)
            return
        # the uncorrected run: where do the wheels meet the relief?
        zero = BumpCorrectionController(o, fos, self.path, _centres=[0.0], _width=self.width)
        t, X, names, _ = _simulate(context, zero, t_end, dt)
        d1, d2 = _columns(X, names, "delta1", "delta2")
        touched = np.nonzero(np.maximum(np.abs(d1), np.abs(d2)) > 1e-3)[0]
        report = dict.fromkeys(REPORT, 0.0)
        if touched.size == 0:
            self.centres, self.coef = [0.0], np.zeros(1)
            self.report = report
            _CACHE[key] = (self.centres, self.coef, self.report)
            return
        t_in, t_out = float(t[touched[0]]), float(t[touched[-1]])
        b = o["basis"]
        self.centres = list(np.arange(t_in - b["lead"], t_out + b["tail"] + 1e-9, b["spacing"]))
        runner = BumpCorrectionController(o, fos, self.path, _centres=self.centres,
                                          _width=self.width)
        gain = _yaw_gain(params, o["gains"]["kp_d"])
        # the desired motion: the straight line of the start pose
        cx, cy = centre_path(X, names, params)
        base = {"theta0": float(X[0, names.index("theta")]), "x0": float(cx[0]),
                "y0": float(cy[0])}
        opt = o["optimize"]
        lam = opt["regularization"]
        # the optimisation runs end once the vehicle has settled after the relief
        t_opt = min(t_end, dt * math.ceil((self.centres[-1] + opt["settle"]) / dt))

        def evaluate(c):
            vals = {f"corr_c{k}": float(v) for k, v in enumerate(c)}
            tt, XX, nn, _ = _simulate(context, runner, t_opt, dt, vals)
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
            B = _pulses(tt, self.centres, self.width)
            rate = phd[:, None] * gain * B
            J_th = _cumtrapz(rate, tt)
            J_y = _cumtrapz(v[:, None] * J_th, tt)
            wt = weights(tt)[:, None]
            return np.vstack([wt * J_th[m], wt * opt["lateral_weight"] * J_y[m],
                              math.sqrt(lam) * np.eye(len(self.centres))])

        c = np.zeros(len(self.centres))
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
        self.coef = c
        report.update(t_in=t_in, t_out=t_out, cost_uncorrected=cost0, cost=cost,
                      iterations=len(history) - 1, yaw_gain=gain,
                      d_peak=float(np.max(np.abs(_pulses(t, self.centres, self.width) @ c))))
        self.report = report
        _CACHE[key] = (self.centres, self.coef, self.report)


register_controller(BumpCorrectionController, set(BumpCorrectionController.keys))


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
    from pipeline.models.rough_terrain_vehicle import static_state

    own = {k: v for k, v in params.items() if not k.startswith("terrain_")}
    bp = static_state(own, h, kp_d)["beta"]
    bm = static_state(own, -h, kp_d)["beta"]
    return float((math.sin(bp) - math.sin(bm)) / (2 * h))

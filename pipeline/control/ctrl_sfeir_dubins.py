"""Dubins path following for Sfeir's vehicle by a disk-offset schedule (thesis 5.1.2, 5.18).

The law is 5.18, a PD on α with α_d = α̇_d t (constant disk spin) and a P on d
whose set-point is a schedule: centre for ``t_hold``, then one value per Dubins
segment (+d_turn on a left arc, −d_turn on a right arc, 0 on a straight), then
centre to the end (the five steps of 5.1.2 for the word LSR).

The schedule is planned at build time from

- the start pose, which is the spec's initial pose (``initial.q`` x, y, θ), and
  the goal pose (``goal``, (10, 10, 0) in the thesis, implied by Table 5.2);
- the turning radius ρ that the offset ``d_turn`` produces: the static tilt β of
  the model under gravity, springs and τ_d = kp_d (d_turn − d) gives the curvature
  θ̇/(r φ̇) = sin β / (r cos²β) of the constraints 5.12 (speed independent);
- the vehicle speed, in one of two ways (``correction``):
  ``uncorrected`` — predicted from α̇ alone, as the thesis first did: the straight
  roll from rest conserves the momentum of the reduced (constrained) mass matrix,
  so φ̇ = −(m_φα / m_φφ) α̇ and V = r φ̇ at the static radius;
  ``corrected`` — the speeds the model actually reaches, measured by a short
  simulation of the model itself at build time (spin-up on a straight line, then a
  steady turn at d_turn): the straight speed, the distance lost while spinning up
  and the (higher) speed in a turn. Nothing is typed in.

The Dubins path runs from the pose predicted at ``t_hold`` (the vehicle rolls
straight while the disk is centred) to the goal; segment durations are the
segment lengths divided by the speed on them. The planned arrival time is the end
of the last segment; the summary's position and orientation errors are taken
there (``metrics`` of the model). The ideal pose along the plan is recorded as
references ``plan_x``, ``plan_y``, ``plan_theta``, ``plan_speed``.

Spec::

    controller:
      type: sfeir_dubins
      goal: [10.0, 10.0, 0.0]
      alpha_rate: -3.2      # α̇_d [rad/s]; negative drives forward (φ̇ ≈ −0.13 α̇)
      d_turn: 0.56          # |d_d| on arcs [m]
      t_hold: 50.0          # centred phase [s] (thesis 5.1.2)
      correction: corrected # or uncorrected
      gains: {kp_alpha: 5.0, kd_alpha: 1.0, ff_alpha: 1.0, kp_d: 10000.0, kd_d: 0.0}
      transition: 1.0       # width of the smooth (tanh) steps of d_d [s]
      word: null            # force a Dubins word, default the shortest
      probe: {t_straight: 15.0, t_turn: 25.0, dt: 0.05}
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from pipeline.control.laws import PDController, _number, register_controller
from pipeline.errors import SpecError
from pipeline.paths import WORDS, dubins_path

GAINS = {"kp_alpha": 5.0, "kd_alpha": 1.0, "ff_alpha": 1.0, "kp_d": 10000.0, "kd_d": 0.0}
PROBE = {"t_straight": 15.0, "t_turn": 25.0, "dt": 0.05}
N_SEG = 5  # hold straight, three Dubins segments, straight after arrival
_TURN = {"L": 1.0, "S": 0.0, "R": -1.0}
_PROBE_CACHE: dict = {}


# --------------------------------------------------------------------------- kinematics
def _advance(x, y, h, kappa, s):
    """Pose after arc length s at curvature kappa (chord form, exact for arcs)."""
    u = kappa * s
    w = 0.5 * u
    sinc = 1.0 - w * w / 6.0 if abs(w) < 1e-6 else math.sin(w) / w
    chord = s * sinc
    return x + chord * math.cos(h + w), y + chord * math.sin(h + w), h + u


def plan_pose(plan: dict, t: float) -> tuple[float, float, float]:
    """Ideal pose at time t along a plan (numeric twin of the ``plan_*`` references)."""
    seg = plan["segments"]
    j = max(i for i in range(len(seg)) if t >= seg[i]["t0"] or i == 0)
    s = seg[j]
    return _advance(s["x"], s["y"], s["h"], s["kappa"], s["v"] * max(t - s["t0"], 0.0))


def _sx_pose(t, p, j):
    tau = ca.fmax(t - p(f"plan_t{j}"), 0)
    s = p(f"plan_v{j}") * tau
    w = 0.5 * p(f"plan_k{j}") * s
    small = ca.fabs(w) < 1e-6
    w_safe = ca.if_else(small, 1.0, w)
    sinc = ca.if_else(small, 1 - w * w / 6, ca.sin(w_safe) / w_safe)
    h0 = p(f"plan_h{j}")
    return (p(f"plan_x{j}") + s * sinc * ca.cos(h0 + w),
            p(f"plan_y{j}") + s * sinc * ca.sin(h0 + w), h0 + 2 * w, p(f"plan_v{j}"))


# --------------------------------------------------------------------------- model numbers
def predicted_speed(context: dict, alpha_rate: float) -> dict:
    """V from α̇ alone: momentum balance of the straight roll from rest (reduced M)."""
    from pipeline.models.sfeir_flat import COORDS, static_radius

    eom, s, params = context["eom"], context["system"], context["params"]
    pv = [params[n] for n in s.parameter_names]
    q = np.zeros(len(COORDS))
    q[COORDS.index("r")] = static_radius(params)
    f = ca.Function("MA", [s.q, s.qd, s.p], [eom.M, eom.A_N])
    M, A = (np.array(v, float) for v in f(q, np.zeros(len(COORDS)), pv))
    dep = [COORDS.index(c) for c in ("x", "y", "theta")]
    i_phi, i_alpha = COORDS.index("phi"), COORDS.index("alpha")
    u_phi = np.zeros(len(COORDS))
    u_phi[i_phi] = 1.0
    u_phi[dep] = np.linalg.solve(A[:, dep], -A[:, i_phi])  # constrained velocity for φ̇ = 1
    u_alpha = np.zeros(len(COORDS))
    u_alpha[i_alpha] = 1.0
    m_pp, m_pa = u_phi @ M @ u_phi, u_phi @ M @ u_alpha
    phi_dot = -m_pa / m_pp * alpha_rate
    r = q[COORDS.index("r")]
    return {"phi_dot": float(phi_dot), "speed": float(r * phi_dot), "ratio": float(-m_pa / m_pp)}


def turning_radius(params: dict, d_turn: float, kp_d: float) -> dict:
    from pipeline.models.sfeir_flat import static_state

    return static_state(params, d_turn, kp_d)


# --------------------------------------------------------------------------- spec helpers
def _goal(spec: dict, path: str, default: list) -> list[float]:
    """The ``goal`` pose [x, y, theta] (also ``rough_dubins``')."""
    goal = spec.get("goal", default)
    if (not isinstance(goal, list) or len(goal) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in goal)):
        raise SpecError(f"{path}.goal", "must be a pose [x, y, theta] of 3 numbers", goal)
    return [float(v) for v in goal]


def _word(spec: dict, path: str) -> str | None:
    """A forced Dubins ``word`` (upper case) or None for the shortest path."""
    word = spec.get("word")
    if word is not None and (not isinstance(word, str) or word.upper() not in WORDS):
        raise SpecError(f"{path}.word", "unknown Dubins word", word, WORDS)
    return word.upper() if word else None


def _mapping(spec: dict, key: str, defaults: dict, path: str) -> dict:
    """The numbers of the sub-mapping ``key`` (gains, probe, ...), ``defaults`` filled in."""
    given = spec.get(key, {}) or {}
    if not isinstance(given, dict):
        raise SpecError(f"{path}.{key}", "must be a mapping", given)
    for k in given:
        if k not in defaults:
            raise SpecError(f"{path}.{key}.{k}", "unknown key", k, sorted(defaults))
    return {k: _number(given, k, f"{path}.{key}", v) for k, v in defaults.items()}


# --------------------------------------------------------------------------- the controller
class SfeirDubinsController(PDController):
    """5.18 with a Dubins disk-offset schedule planned at build time (5.1.2)."""

    type_name = "sfeir_dubins"
    equations = "5.18, 5.1.2"
    keys = ("goal", "alpha_rate", "d_turn", "t_hold", "correction", "gains", "transition",
            "word", "probe")

    def __init__(self, spec: dict, fos, path: str = "controller", context: dict | None = None,
                 *, _plan: dict | None = None):
        context = context or {}
        self.context = context
        self.path = path
        if _plan is None:
            model = context.get("model")
            if model is None or model.name != "sfeir_flat":
                raise SpecError(f"{path}.type", "sfeir_dubins drives the sfeir_flat model only",
                                getattr(model, "name", None), ["sfeir_flat"])
            self.options = self._validate(spec, path)
            self.plan = self._plan(context)
        else:
            self.options, self.plan = spec, _plan
        o, plan = self.options, self.plan
        g = o["gains"]
        sched = plan["schedule"]
        PDController.__init__(self, {"laws": {
            "tau_alpha": {"coordinate": "alpha", "kp": g["kp_alpha"], "kd": g["kd_alpha"],
                          "feedforward": g["ff_alpha"],
                          "desired": {"type": "ramp", "slope": o["alpha_rate"]}},
            "tau_d": {"coordinate": "d", "kp": g["kp_d"], "kd": g["kd_d"], "feedforward": 0.0,
                      "desired": {"type": "schedule", "initial": 0.0, "times": sched["times"],
                                  "values": sched["values"], "transition": o["transition"]}},
        }}, fos, path)

    # ---- spec ---------------------------------------------------------------------------
    @staticmethod
    def _validate(spec: dict, path: str) -> dict:
        out = {"goal": _goal(spec, path, [10.0, 10.0, 0.0])}
        out["alpha_rate"] = _number(spec, "alpha_rate", path)
        if out["alpha_rate"] == 0:
            raise SpecError(f"{path}.alpha_rate", "must be non-zero (the disk must spin)", 0)
        out["d_turn"] = _number(spec, "d_turn", path)
        if out["d_turn"] <= 0:
            raise SpecError(f"{path}.d_turn", "must be > 0 (the offset on a left arc)",
                            out["d_turn"])
        out["t_hold"] = _number(spec, "t_hold", path, 50.0)
        if out["t_hold"] <= 0:
            raise SpecError(f"{path}.t_hold", "must be > 0", out["t_hold"])
        out["transition"] = _number(spec, "transition", path, 1.0)
        if out["transition"] <= 0:
            raise SpecError(f"{path}.transition", "must be > 0", out["transition"])
        corr = spec.get("correction", "corrected")
        if corr not in ("corrected", "uncorrected"):
            raise SpecError(f"{path}.correction", "unknown correction", corr,
                            ["corrected", "uncorrected"])
        out["correction"] = corr
        out["word"] = _word(spec, path)
        out["gains"] = _mapping(spec, "gains", GAINS, path)
        out["probe"] = _mapping(spec, "probe", PROBE, path)
        for k in ("t_straight", "t_turn", "dt"):
            if out["probe"][k] <= 0:
                raise SpecError(f"{path}.probe.{k}", "must be > 0", out["probe"][k])
        return out

    # ---- planning -----------------------------------------------------------------------
    def _plan(self, context: dict) -> dict:
        o, params = self.options, context["params"]
        spec = context.get("spec")
        q0 = dict(spec.initial.q) if spec is not None else {}
        start = (float(q0.get("x", 0.0)), float(q0.get("y", 0.0)), float(q0.get("theta", 0.0)))
        pred = predicted_speed(context, o["alpha_rate"])
        if pred["speed"] <= 0:
            raise SpecError(f"{self.path}.alpha_rate",
                            f"drives the vehicle backwards (predicted speed {pred['speed']:.4g} "
                            f"m/s; φ̇ = −{pred['ratio']:.4g} α̇): use the opposite sign",
                            o["alpha_rate"])
        static = turning_radius(params, o["d_turn"], o["gains"]["kp_d"])
        rho = static["turning_radius"]
        probe = measure(context, self) if o["correction"] == "corrected" else None
        if probe is None:
            v_hold = v_straight = v_turn = pred["speed"]
        else:
            v_straight, v_turn = probe["v_straight"], probe["v_turn"]
            v_hold = (v_straight * o["t_hold"] - probe["lag"]) / o["t_hold"]
        return {
            **self._dubins_schedule(start, rho, v_hold, v_straight, v_turn, o["d_turn"]),
            "v_pred": pred["speed"], "phi_dot_pred": pred["phi_dot"],
            "v_hold": v_hold, "v_straight": v_straight, "v_turn": v_turn,
            "static_turn": static, "probe": probe, "correction": o["correction"],
        }

    def _dubins_schedule(self, start, rho: float, v_hold: float, v_straight: float,
                         v_turn: float, d_left: float) -> dict:
        """The plan's poses and offset schedule (also ``rough_dubins``'): straight from
        ``start`` for ``t_hold`` at ``v_hold``, the Dubins path of radius ``rho`` from the
        pose reached (p1) to ``goal`` at ``v_straight`` / ``v_turn``, straight after
        arrival. The offset set-point is ``d_left`` on a left arc, −``d_left`` on a right
        arc and 0 on a straight, centred after arrival.

        Returns the plan's ``start``, ``goal``, ``p1``, ``word``, ``rho``, ``lengths``,
        ``durations``, ``arrival``, ``segments`` (N_SEG) and ``schedule``.
        """
        o = self.options
        th = o["t_hold"]
        p1 = (start[0] + v_hold * th * math.cos(start[2]),
              start[1] + v_hold * th * math.sin(start[2]), start[2])
        try:
            path = dubins_path(p1, o["goal"], rho, o["word"])
        except ValueError as exc:
            raise SpecError(f"{self.path}.word", str(exc), o["word"]) from None
        segments = [{"t0": 0.0, "x": start[0], "y": start[1], "h": start[2], "kappa": 0.0,
                     "v": v_hold}]
        t, pose = th, p1
        times, values, durations = [], [], []
        for letter, length in zip(path.word, path.segment_lengths, strict=True):
            v = v_straight if letter == "S" else v_turn
            dur = max(length / v, 1e-6)  # strictly increasing schedule times
            kappa = _TURN[letter] / rho
            segments.append({"t0": t, "x": pose[0], "y": pose[1], "h": pose[2],
                             "kappa": kappa, "v": v})
            times.append(t)
            values.append(_TURN[letter] * d_left)
            durations.append(dur)
            pose = _advance(*pose, kappa, length)
            t += dur
        goal = o["goal"]
        segments.append({"t0": t, "x": goal[0], "y": goal[1], "h": goal[2], "kappa": 0.0,
                         "v": v_straight})
        times.append(t)
        values.append(0.0)
        assert len(segments) == N_SEG
        return {"start": start, "goal": tuple(goal), "p1": p1, "word": path.word, "rho": rho,
                "lengths": tuple(path.segment_lengths), "durations": tuple(durations),
                "arrival": t, "segments": segments,
                "schedule": {"times": times, "values": values}}

    # ---- controller protocol ------------------------------------------------------------
    def parameters(self) -> dict[str, float]:
        out = PDController.parameters(self)
        plan = self.plan
        for j, s in enumerate(plan["segments"]):
            for k, key in (("t", "t0"), ("x", "x"), ("y", "y"), ("h", "h"), ("k", "kappa"),
                           ("v", "v")):
                out[f"plan_{k}{j}"] = float(s[key])
        out["plan_arrival"] = float(plan["arrival"])
        for c, v in zip(("x", "y", "theta"), plan["goal"], strict=True):
            out[f"plan_goal_{c}"] = float(v)
        out["plan_rho"] = float(plan["rho"])
        out["plan_v_pred"] = float(plan["v_pred"])
        out["plan_v_straight"] = float(plan["v_straight"])
        out["plan_v_turn"] = float(plan["v_turn"])
        out["plan_corrected"] = 1.0 if plan["correction"] == "corrected" else 0.0
        out["plan_word"] = float(WORDS.index(plan["word"]))
        for i, dur in enumerate(plan["durations"]):
            out[f"plan_T{i + 1}"] = float(dur)
        return out

    def reference(self, t, fos, p):
        out = PDController.reference(self, t, fos, p)
        poses = [_sx_pose(t, p, j) for j in range(N_SEG)]
        x, y, h, v = poses[-1]
        for j in range(N_SEG - 2, -1, -1):
            before = t < p(f"plan_t{j + 1}")
            xj, yj, hj, vj = poses[j]
            x, y = ca.if_else(before, xj, x), ca.if_else(before, yj, y)
            h, v = ca.if_else(before, hj, h), ca.if_else(before, vj, v)
        out.update({"plan_x": x, "plan_y": y, "plan_theta": h, "plan_speed": v,
                    "plan_arrival": p("plan_arrival") + 0 * t})
        for c in ("x", "y", "theta"):
            out[f"plan_goal_{c}"] = p(f"plan_goal_{c}") + 0 * t
        return out

    def summary(self) -> str:
        """Human-readable plan (for reports and the CLI)."""
        pl = self.plan
        T = pl["durations"]
        return (f"{pl['correction']}: word {pl['word']}, rho {pl['rho']:.4f} m, "
                f"V_pred {pl['v_pred']:.5f}, V_straight {pl['v_straight']:.5f}, "
                f"V_turn {pl['v_turn']:.5f} m/s; durations {T[0]:.4f}, {T[1]:.4f}, "
                f"{T[2]:.4f} s; arrival {pl['arrival']:.3f} s")


register_controller(SfeirDubinsController, set(SfeirDubinsController.keys))


# --------------------------------------------------------------------------- build-time probe
def _probe_plan(options: dict, d_left: float) -> dict:
    """A schedule of the controller's own shape: straight, then one steady left turn at
    the offset ``d_left`` (also ``rough_dubins``' probe)."""
    pr = options["probe"]
    t_a = pr["t_straight"]
    end = t_a + pr["t_turn"]
    seg = [{"t0": 0.0, "x": 0.0, "y": 0.0, "h": 0.0, "kappa": 0.0, "v": 0.0}] * N_SEG
    return {"schedule": {"times": [t_a, end + 1.0, end + 2.0, end + 3.0],
                         "values": [d_left] * 3 + [0.0]},
            "segments": seg, "arrival": end + 3.0, "goal": (0.0, 0.0, 0.0), "rho": 0.0,
            "v_pred": 0.0, "v_straight": 0.0, "v_turn": 0.0, "correction": "probe",
            "word": "LSL", "durations": (1.0, 1.0, 1.0)}


def _probe_speeds(t, v, options: dict, path: str, window: float, spread_tol: float):
    """Straight speed, spin-up lag and steady turn speed from a probe's speed history v(t).

    The straight is measured over ``window`` seconds ending three transition widths
    before the turn's step at ``probe.t_straight``; the lag is V_s t − s(t) at its end
    (s the distance rolled); the turn over the last 5 s, whose relative spread must stay
    below ``spread_tol``. Returns the (straight, turn) masks, V_s, the lag and V_t.
    """
    pr, w = options["probe"], options["transition"]
    t_a, t_end = pr["t_straight"], pr["t_straight"] + pr["t_turn"]
    s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    straight = (t > t_a - 3 * w - window) & (t < t_a - 3 * w)
    if straight.sum() < 3:
        raise SpecError(f"{path}.probe.t_straight", "too short to measure the straight "
                        f"speed (needs > {3 * w + window:g} s)", pr["t_straight"])
    v_s = float(np.mean(v[straight]))
    i1 = int(np.nonzero(straight)[0][-1])
    lag = float(v_s * t[i1] - s[i1])
    turn = t > t_end - 5.0
    v_t = float(np.mean(v[turn]))
    spread = float(np.ptp(v[turn]) / v_t)
    if spread > spread_tol or t[turn][0] < t_a + 3 * w:
        raise SpecError(f"{path}.probe.t_turn", f"the turn speed has not settled "
                        f"(relative spread {spread:.2g} over the last 5 s): lengthen the probe",
                        pr["t_turn"])
    return straight, turn, v_s, lag, v_t


def measure(context: dict, ctrl: SfeirDubinsController) -> dict:
    """Speeds the model actually reaches: a short simulation of the model at build time.

    Spin-up from rest with the disk centred for ``probe.t_straight`` seconds, then a
    steady left turn at ``d_turn`` for ``probe.t_turn`` seconds, under the same law
    (gains, transition width) as the planned run. Returns the straight speed, the
    distance lost while spinning up (``lag``: V_s t − s(t) on the straight), the
    speed and the radius of the steady turn. Cached per parameter set.
    """
    from pipeline.simulate.closed_loop import close_loop
    from pipeline.simulate.initial import initial_state
    from pipeline.simulate.integrators import SolverOptions, integrate_segment

    fos, params, o = context["fos"], context["params"], ctrl.options
    key = (id(fos), tuple(sorted(params.items())), o["alpha_rate"], o["d_turn"],
           tuple(sorted(o["gains"].items())), o["transition"], tuple(sorted(o["probe"].items())))
    if key in _PROBE_CACHE:
        return _PROBE_CACHE[key]
    probe_opts = dict(o, correction="probe")
    probe = SfeirDubinsController(probe_opts, fos, ctrl.path, context,
                                  _plan=_probe_plan(o, o["d_turn"]))
    loop = close_loop(fos, probe)
    from pipeline.models.sfeir_flat import COORDS, static_radius

    q0 = np.zeros(len(COORDS))
    q0[COORDS.index("r")] = static_radius(params)
    p_sys = np.array([params[n] for n in fos.eom.system.parameter_names])
    x0 = initial_state(fos, q0, np.zeros(len(COORDS)), p_sys)
    n_int = loop.x.numel() if hasattr(loop, "x") else fos.nx  # engine quadratures, if any
    x0 = np.concatenate([x0, np.zeros(n_int - x0.size)])
    cp = probe.parameters()
    p = np.array([params[n] if n in params else cp[n] for n in loop.param_names])
    pr = o["probe"]
    t_end = pr["t_straight"] + pr["t_turn"]
    grid = np.linspace(0.0, t_end, int(round(t_end / pr["dt"])) + 1)
    X, _ = integrate_segment(loop, x0, grid, p,
                             SolverOptions("cvodes_bdf", 1e-9, 1e-11, probe.max_step()))
    names = fos.state_names
    col = {n: X[:, names.index(n)] for n in ("x", "y", "theta", "x_dot", "y_dot", "theta_dot")}
    v = col["x_dot"] * np.cos(col["theta"]) + col["y_dot"] * np.sin(col["theta"])
    _straight, turn, v_s, lag, v_t = _probe_speeds(grid, v, o, ctrl.path, 5.0, 1e-3)
    rho = float(np.mean(v[turn] / col["theta_dot"][turn]))
    out = {"v_straight": v_s, "lag": lag, "v_turn": v_t, "rho_turn": rho,
           "speed_gain": v_t / v_s, "t": grid, "speed": v}
    _PROBE_CACHE[key] = out
    return out


# --------------------------------------------------------------------------- choosing numbers
def fit_to_durations(context: dict, goal, t_hold: float, T_c: float, T_l: float,
                     kp_d: float = GAINS["kp_d"]) -> dict:
    """α̇_d and d_turn for which the uncorrected plan has arcs T_c and straight T_l.

    From the start pose (the spec's initial pose, heading equal to the goal's) the
    uncorrected LSR plan with equal arcs reaches the goal when
    Δy = 2ρ(1 − cos ψ) + V T_l sin ψ and Δx = V t_hold + 2ρ sin ψ + V T_l cos ψ with
    ψ = V T_c / ρ (in the goal's frame). Solve for V and ρ, then invert V(α̇) and
    ρ(d_turn) on the model.
    """
    from scipy.optimize import brentq, fsolve

    spec = context.get("spec")
    q0 = dict(spec.initial.q) if spec is not None else {}
    sx, sy, sh = (float(q0.get(c, 0.0)) for c in ("x", "y", "theta"))
    c, s = math.cos(goal[2]), math.sin(goal[2])
    dx, dy = goal[0] - sx, goal[1] - sy
    ex, ey = c * dx + s * dy, -s * dx + c * dy

    def eqs(z):
        v, rho = z
        psi = v * T_c / rho
        return [2 * rho * (1 - math.cos(psi)) + v * T_l * math.sin(psi) - ey,
                v * t_hold + 2 * rho * math.sin(psi) + v * T_l * math.cos(psi) - ex]

    guess = (math.hypot(ex, ey) / (t_hold + 2 * T_c + T_l), 0.2 * math.hypot(ex, ey))
    (v, rho), info, ier, msg = fsolve(eqs, guess, full_output=True)
    if ier != 1 or v <= 0 or rho <= 0:
        raise ValueError(f"no LSR plan with these durations: {msg}")
    ratio = predicted_speed(context, -1.0)["speed"]  # V per unit −α̇
    alpha_rate = -v / ratio
    params = context["params"]
    L = params["L"]
    d_turn = brentq(lambda d: turning_radius(params, d, kp_d)["turning_radius"] - rho,
                    1e-6, 0.999 * L)
    return {"alpha_rate": float(alpha_rate), "d_turn": float(d_turn), "speed": float(v),
            "rho": float(rho), "psi": float(v * T_c / rho)}

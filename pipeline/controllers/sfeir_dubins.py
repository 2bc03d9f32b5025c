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

from dde.config import (
    ComponentConfig,
    choice,
    mapping_config,
    number,
    param,
    positive,
    typed,
)
from dde.controllers.base import _number, register_controller
from dde.controllers.pd import PDController
from dde.errors import SpecError
from dde.paths import WORDS, dubins_path

GAINS = {"kp_alpha": 5.0, "kd_alpha": 1.0, "ff_alpha": 1.0, "kp_d": 10000.0, "kd_d": 0.0}
PROBE = {"t_straight": 15.0, "t_turn": 25.0, "dt": 0.05}
N_SEG = 5  # hold straight, three Dubins segments, straight after arrival
_TURN = {"L": 1.0, "S": 0.0, "R": -1.0}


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


def pose(v, path: str) -> list[float]:
    """A pose [x, y, theta] of 3 numbers."""
    if (not isinstance(v, list) or len(v) != 3
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
        raise SpecError(path, "must be a pose [x, y, theta] of 3 numbers", v)
    return [float(x) for x in v]


def dubins_word(v, path: str) -> str | None:
    """A Dubins word (any case) or null for the shortest path."""
    if v is not None and (not isinstance(v, str) or v.upper() not in WORDS):
        raise SpecError(path, "unknown Dubins word", v, WORDS)
    return v


# --------------------------------------------------------------------------- the plan
def dubins_schedule(options: dict, path: str, start, rho: float, v_hold: float, v_straight: float,
                     v_turn: float, d_left: float) -> dict:
    """The plan's poses and offset schedule (also ``rough_dubins``'): straight from
    ``start`` for ``t_hold`` at ``v_hold``, the Dubins path of radius ``rho`` from the
    pose reached (p1) to ``goal`` at ``v_straight`` / ``v_turn``, straight after
    arrival. The offset set-point is ``d_left`` on a left arc, −``d_left`` on a right
    arc and 0 on a straight, centred after arrival.

    Returns the plan's ``start``, ``goal``, ``p1``, ``word``, ``rho``, ``lengths``,
    ``durations``, ``arrival``, ``segments`` (N_SEG) and ``schedule``.
    """
    o = options
    th = o["t_hold"]
    p1 = (start[0] + v_hold * th * math.cos(start[2]),
          start[1] + v_hold * th * math.sin(start[2]), start[2])
    try:
        path = dubins_path(p1, o["goal"], rho, o["word"])
    except ValueError as exc:
        raise SpecError(f"{path}.word", str(exc), o["word"]) from None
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


# --------------------------------------------------------------------------- the controller
class SfeirDubinsController(PDController):
    """5.18 with a Dubins disk-offset schedule planned at build time (5.1.2)."""

    type_name = "sfeir_dubins"
    equations = "5.18, 5.1.2"

    class Config(ComponentConfig):
        goal: typed(pose) = param([10.0, 10.0, 0.0], "m, m, rad", "goal pose [x, y, theta]")
        alpha_rate: typed(number) = param(..., "rad/s", "disk spin α̇_d (negative drives "
                                          "forward)")
        d_turn: typed(positive) = param(..., "m", "|d_d| on arcs")
        t_hold: typed(positive) = param(50.0, "s", "centred phase before the path")
        correction: typed(choice, ["corrected", "uncorrected"]) = param(
            "corrected", "-", "speeds measured on the model (corrected) or predicted from α̇")
        gains: mapping_config("SfeirGains", GAINS, "-", "PD gains of 5.18") = param(
            GAINS, "-", "kp_alpha, kd_alpha, ff_alpha, kp_d, kd_d")
        transition: typed(positive) = param(1.0, "s", "width of the smooth steps of d_d")
        word: typed(dubins_word) = param(None, "-", "force a Dubins word (default: shortest)")
        probe: mapping_config("SfeirProbe", PROBE, "s", "build-time probe run") = param(
            PROBE, "s", "t_straight, t_turn, dt of the build-time probe run")

    def __init__(self, spec: dict, fos, path: str = "controller", context: dict | None = None,
                 *, design: dict | None = None):
        """The law for the validated options ``spec`` and the plan ``design`` (made by
        :func:`dde.planners.sfeir_dubins.design` from the raw spec section)."""
        if design is None:
            raise SpecError(f"{path}.type", "sfeir_dubins is planned at build time: build it "
                            "with dde.planners.sfeir_dubins.design", "sfeir_dubins")
        self.context = context or {}
        self.path = path
        self.options, self.plan = spec, design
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
    def validate(spec: dict, path: str) -> dict:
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


register_controller(SfeirDubinsController)

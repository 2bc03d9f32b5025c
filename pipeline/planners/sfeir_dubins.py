"""Build-time planning of the ``sfeir_dubins`` law (thesis 5.1.2): the vehicle speed
predicted from α̇ or measured by a short simulation of the model, the turning radius of
the static tilt, and the Dubins schedule of the disk offset.

:func:`design` turns a ``sfeir_dubins`` spec section into the law
(:class:`dde.controllers.sfeir_dubins.SfeirDubinsController`) with its plan.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from dde.controllers.sfeir_dubins import GAINS, N_SEG, SfeirDubinsController, dubins_schedule
from dde.errors import SpecError
from dde.planners.registry import register_planner

_PROBE_CACHE: dict = {}


def design(spec: dict, fos, path: str, context: dict) -> SfeirDubinsController:
    """Validate a ``sfeir_dubins`` section, plan it on the model, return the law."""
    model = context.get("model")
    if model is None or model.name != "sfeir_flat":
        raise SpecError(f"{path}.type", "sfeir_dubins drives the sfeir_flat model only",
                        getattr(model, "name", None), ["sfeir_flat"])
    options = SfeirDubinsController.validate(spec, path)
    return SfeirDubinsController(options, fos, path, context, design=plan(options, path, context))


register_planner("sfeir_dubins", design)


# --------------------------------------------------------------------------- model numbers
def predicted_speed(context: dict, alpha_rate: float) -> dict:
    """V from α̇ alone: momentum balance of the straight roll from rest (reduced M)."""
    from dde.models.sfeir_flat import COORDS, static_radius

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
    from dde.models.sfeir_flat import static_state

    return static_state(params, d_turn, kp_d)


# --------------------------------------------------------------------------- planning
def plan(options: dict, path: str, context: dict) -> dict:
    """The plan of 5.1.2: start pose, turning radius and speeds (predicted, or measured by
    :func:`measure`), then the Dubins schedule."""
    o, params = options, context["params"]
    spec = context.get("spec")
    q0 = dict(spec.initial.q) if spec is not None else {}
    start = (float(q0.get("x", 0.0)), float(q0.get("y", 0.0)), float(q0.get("theta", 0.0)))
    pred = predicted_speed(context, o["alpha_rate"])
    if pred["speed"] <= 0:
        raise SpecError(f"{path}.alpha_rate",
                        f"drives the vehicle backwards (predicted speed {pred['speed']:.4g} "
                        f"m/s; φ̇ = −{pred['ratio']:.4g} α̇): use the opposite sign",
                        o["alpha_rate"])
    static = turning_radius(params, o["d_turn"], o["gains"]["kp_d"])
    rho = static["turning_radius"]
    probe = measure(context, o, path) if o["correction"] == "corrected" else None
    if probe is None:
        v_hold = v_straight = v_turn = pred["speed"]
    else:
        v_straight, v_turn = probe["v_straight"], probe["v_turn"]
        v_hold = (v_straight * o["t_hold"] - probe["lag"]) / o["t_hold"]
    return {
        **dubins_schedule(o, path, start, rho, v_hold, v_straight, v_turn, o["d_turn"]),
        "v_pred": pred["speed"], "phi_dot_pred": pred["phi_dot"],
        "v_hold": v_hold, "v_straight": v_straight, "v_turn": v_turn,
        "static_turn": static, "probe": probe, "correction": o["correction"],
    }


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


def measure(context: dict, options: dict, path: str) -> dict:
    """Speeds the model actually reaches: a short simulation of the model at build time.

    Spin-up from rest with the disk centred for ``probe.t_straight`` seconds, then a
    steady left turn at ``d_turn`` for ``probe.t_turn`` seconds, under the same law
    (gains, transition width) as the planned run. Returns the straight speed, the
    distance lost while spinning up (``lag``: V_s t − s(t) on the straight), the
    speed and the radius of the steady turn. Cached per parameter set.
    """
    from dde.simulate.closed_loop import close_loop
    from dde.simulate.initial import initial_state
    from dde.simulate.integrators import SolverOptions, integrate_segment

    fos, params, o = context["fos"], context["params"], options
    key = (id(fos), tuple(sorted(params.items())), o["alpha_rate"], o["d_turn"],
           tuple(sorted(o["gains"].items())), o["transition"], tuple(sorted(o["probe"].items())))
    if key in _PROBE_CACHE:
        return _PROBE_CACHE[key]
    probe_opts = dict(o, correction="probe")
    probe = SfeirDubinsController(probe_opts, fos, path, context,
                                  design=_probe_plan(o, o["d_turn"]))
    loop = close_loop(fos, probe)
    from dde.models.sfeir_flat import COORDS, static_radius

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
    _straight, turn, v_s, lag, v_t = _probe_speeds(grid, v, o, path, 5.0, 1e-3)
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

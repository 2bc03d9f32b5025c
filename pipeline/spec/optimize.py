"""The ``optimize:`` spec section (``dde optimize``), typed like every component section.

    optimize:
      scheme: radau            # or legendre (collocation points)
      degree: 3                # collocation points per interval
      intervals: 120           # uniform mesh over [0, T]
      mesh: [[0.02, 8], [1.0, 100]]   # or piecewise uniform: [end fraction of T, intervals]
      inputs:                  # decision signals by name: model inputs (tau_d) or
        d_desired:             # set-points <coord>_desired of the controller's pd laws
          shape: polynomial    # or constant (piecewise)
          degree: 1            # polynomial degree per interval
          continuous: true     # continuous across mesh points
          lower: -0.5
          upper: 0.5
      objective:
        effort: {tau_d: 1.0}   # ∫ w τ² dt per model input (or decision signal: d_desired)
        rate: {d_desired: 1.0} # ∫ w ṙ² dt per decision signal (its rate: a regularization)
        time: 0.0              # weight of T (minimum time with a free final time)
        tracking: {weight: 0.0, x: plan_x, y: plan_y, theta: plan_theta}
      terminal: {x: 10.0, y: 10.0, theta: 0.0}   # state name -> target at T
      terminal_tolerance: 0.0  # |x(T) − target| ≤ tolerance (0: equality)
      final_time: {free: false, lower: 1.0, upper: 500.0}   # fixed: horizon.t_end
      bounds: {d: [-0.5, 0.5]} # state bounds at every collocation point
      back_off: {d: 1.0e-3}    # the NLP keeps d this far inside its bounds (the replay is
                               # held to the bounds: a margin for what the mesh misses)
      residual_bound: null     # |H|, |N| ≤ bound at every collocation point
      guess: controller        # the spec's controller run, initial (x0 held, inputs 0), or
                               # {run: results/<name>/replay}: a finished run's states
      window: {start: 3.0, end: 14.0}   # optimize over [start, end] of the horizon only
      correction: {tolerance: 1.0e-4, rounds: 4}   # shift the targets by the replay's miss
      transcription: implicit  # or explicit (the formulated ODE)
      refine: {tolerance: 1.0e-3, rounds: 3}   # split intervals until the replay meets it
      ipopt: {max_iter: 500, tol: 1.0e-8}
"""

from __future__ import annotations

from typing import Any

from dde.config import (
    ComponentConfig,
    boolean,
    choice,
    mapping,
    number,
    param,
    positive,
    typed,
    validate_config,
)
from dde.errors import SpecError

SCHEMES = ["radau", "legendre"]
GUESSES = ["controller", "initial"]
# optimize.quick may set
QUICK_KEYS = ("intervals", "mesh", "degree", "ipopt", "final_time", "correction", "refine")


def _count(v: Any, path: str, low: int, high: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not low <= v <= high:
        raise SpecError(path, f"must be an integer from {low} to {high}", v)
    return v


def _degree(v: Any, path: str) -> int:
    return _count(v, path, 1, 9)


def _intervals(v: Any, path: str) -> int:
    return _count(v, path, 1, 5000)


def _signal_degree(v: Any, path: str) -> int:
    return _count(v, path, 0, 9)


def _rounds(v: Any, path: str) -> int:
    return _count(v, path, 0, 20)


def _weights(v: Any, path: str) -> dict[str, float]:
    out = {}
    for k, w in mapping(v, path).items():
        f = number(w, f"{path}.{k}")
        if f < 0:
            raise SpecError(f"{path}.{k}", "must be ≥ 0 (a weight)", w)
        out[str(k)] = f
    return out


def _targets(v: Any, path: str) -> dict[str, float]:
    return {str(k): number(w, f"{path}.{k}") for k, w in mapping(v, path).items()}


def _bounds(v: Any, path: str) -> dict[str, tuple[float, float]]:
    out = {}
    for k, pair in mapping(v, path).items():
        p = f"{path}.{k}"
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise SpecError(p, "must be [lower, upper]", pair)
        lo, hi = (number(x, f"{p}[{i}]") for i, x in enumerate(pair))
        if lo > hi:
            raise SpecError(p, "lower bound above upper bound", pair)
        out[str(k)] = (lo, hi)
    return out


def _mesh(v: Any, path: str) -> list[tuple[float, int]]:
    """Piecewise-uniform mesh: [[fraction of T where the piece ends, intervals], ...]."""
    if v is None:
        return []
    if not isinstance(v, list) or not v:
        raise SpecError(path, "must be a list of [end fraction of T, intervals] pieces", v)
    out, last = [], 0.0
    for i, piece in enumerate(v):
        p = f"{path}[{i}]"
        if not isinstance(piece, (list, tuple)) or len(piece) != 2:
            raise SpecError(p, "must be [end fraction of T, intervals]", piece)
        end = number(piece[0], f"{p}[0]")
        if not last < end <= 1.0:
            raise SpecError(f"{p}[0]", f"must increase, in ({last:g}, 1]", piece[0])
        out.append((end, _intervals(piece[1], f"{p}[1]")))
        last = end
    if out[-1][0] != 1.0:
        raise SpecError(f"{path}[{len(out) - 1}][0]", "the last piece must end at 1 (T)",
                        out[-1][0])
    return out


def _guess(v: Any, path: str) -> Any:
    """``controller``, ``initial`` or ``{run: <result folder>}`` (a finished run's states)."""
    if v in GUESSES:
        return v
    if isinstance(v, dict) and set(v) == {"run"} and isinstance(v["run"], str) and v["run"]:
        return {"run": v["run"]}
    if isinstance(v, dict) and set(v) == {"optimum"} and isinstance(v["optimum"], str) \
            and v["optimum"]:  # issue 29: another optimization's optimization.h5
        return {"optimum": v["optimum"]}
    raise SpecError(path, "must be controller, initial, {run: <result folder with a "
                    "trajectory.h5>} or {optimum: <optimization folder>}", v,
                    [*GUESSES, "{run: ...}", "{optimum: ...}"])


def _nonneg(v: Any, path: str) -> float:
    f = number(v, path)
    if f < 0:
        raise SpecError(path, "must be ≥ 0", v)
    return f


def _bound_or_none(v: Any, path: str) -> float | None:
    return None if v is None else positive(v, path)


# ---- issue 31: IPOPT options by allow-list (dde.spec.ipopt), not passed through ----------
def _ipopt(v: Any, path: str) -> dict:
    from dde.spec.ipopt import validate_ipopt

    return validate_ipopt(v, path)
# ---- end issue 31 --------------------------------------------------------------------------


class DecisionSignal(ComponentConfig):
    """One decision signal: its shape on each mesh interval and its bounds."""

    shape: typed(choice, ["constant", "polynomial"]) = param(
        "constant", "-", "piecewise constant, or a polynomial per interval")
    degree: typed(_signal_degree) = param(1, "-", "polynomial degree (shape polynomial)")
    continuous: typed(boolean) = param(False, "-", "continuous across mesh points "
                                       "(shape polynomial)")
    smooth: typed(_signal_degree) = param(0, "-", "continuous: its first derivatives "
                                          "continuous too (1: C¹, needs degree ≥ 2)")
    lower: typed(number) = param(-1e20, "signal unit", "lower bound of the signal")
    upper: typed(number) = param(1e20, "signal unit", "upper bound of the signal")
    initial: typed(number) = param(None, "signal unit", "constant initial guess (default: "
                                   "the guess run's value, else 0)")


class Tracking(ComponentConfig):
    """∫ weight · e² dt, e the cross-track error to a reference pose of the controller."""

    weight: typed(_nonneg) = param(0.0, "1/(m²·s)", "weight of the squared cross-track error")
    x: str = param("plan_x", "-", "reference signal of the path's x")
    y: str = param("plan_y", "-", "reference signal of the path's y")
    theta: str = param("plan_theta", "-", "reference signal of the path's heading")
    state_x: str = param("x", "-", "state compared with x")
    state_y: str = param("y", "-", "state compared with y")


class Objective(ComponentConfig):
    effort: typed(_weights) = param({}, "1/(input unit²·s)", "∫ w τ² dt per model input, or "
                                    "∫ w r² dt per decision signal (a set-point r)")
    # issue 29: a penalty on the rate of a decision signal (the minimum-time problem's
    # regularization, docs/optimize.md)
    rate: typed(_weights) = param({}, "1/(signal unit²/s)", "∫ w ṙ² dt per decision "
                                  "signal r (its rate)")
    time: typed(_nonneg) = param(0.0, "1/s", "weight of the final time T")
    tracking: Tracking = param(None, "-", "cross-track error to a reference path")


class FinalTime(ComponentConfig):
    """Fixed (``horizon.t_end``) or free T. A free T is a decision of one NLP
    (``search: direct``), or found by bisection (``search: bisection``): fixed-T problems
    from ``horizon.t_end`` (which must be feasible) down towards ``lower``, each
    warm-started from the last optimum, until the bracket is below ``tolerance``."""

    free: typed(boolean) = param(False, "-", "the final time T is a decision")
    lower: typed(positive) = param(1e-3, "s", "lower bound of a free T")
    upper: typed(positive) = param(1e6, "s", "upper bound of a free T")
    search: typed(choice, ["direct", "bisection"]) = param(
        "direct", "-", "free T: one NLP with T a decision, or bisection on fixed-T problems")
    tolerance: typed(positive) = param(1.0, "s", "bisection: width of the final bracket")
    # issue 29: the free-T NLP starts from the fixed-T optimum at horizon.t_end; the
    # bisection only when it fails (optimize.json says so)
    warm_start: typed(boolean) = param(True, "-", "direct: solve the fixed-T problem at "
                                       "horizon.t_end first and start from its optimum")
    fallback: typed(choice, ["bisection", "none"]) = param(
        "bisection", "-", "direct: what runs when the free-T NLP fails")


class Window(ComponentConfig):
    """Optimize over [start, end] of the horizon only: the state at ``start`` is that of
    a run of the spec's controller (which acts before it), the mesh covers [start, end],
    terminal conditions hold at ``end``; the replay runs the whole horizon with the
    spec's controller outside the window (``table`` with ``outside: base``)."""

    start: typed(_nonneg) = param(0.0, "s", "window start (the spec's controller before)")
    end: typed(positive) = param(None, "s", "window end, terminal conditions here (default: "
                                 "horizon.t_end)")


class Correction(ComponentConfig):
    """Terminal targets corrected by the replay (dde.optimize.correction): the
    NLP is solved again with its targets shifted by the replay's miss until the replay
    ends within ``tolerance`` of every terminal target."""

    tolerance: typed(positive) = param(1e-3, "state unit", "largest |replay end − target| "
                                       "accepted")
    rounds: typed(_rounds) = param(4, "-", "most NLPs solved again (0: the replay is only "
                                   "checked)")


# ---- issue 29: mesh refinement and the transcription (dde.optimize.solve)
class Refinement(ComponentConfig):
    """Mesh refinement by the replay: while the replay (CVODES) of the optimum misses a
    terminal target by more than ``tolerance`` (or passes a state bound), the intervals
    whose integrated defect (dde.control.collocation.interval_defects) contributes most
    to the miss are split and the NLP is solved again, warm-started, at most ``rounds``
    times."""

    tolerance: typed(positive) = param(1e-3, "state unit", "largest |replay end − target| "
                                       "accepted")
    rounds: typed(_rounds) = param(3, "-", "most refinements (0: the replay only checked)")
    factor: typed(positive) = param(0.5, "-", "split the intervals that hold this fraction "
                                    "of the predicted miss (largest first)")
    max_intervals: typed(_intervals) = param(2000, "-", "no refinement beyond this many "
                                             "intervals")


TRANSCRIPTIONS = ["implicit", "explicit"]
# ---- end issue 29


class OptimizeConfig(ComponentConfig):
    """The ``optimize:`` section."""

    method: typed(choice, ["collocation"]) = param("collocation", "-", "transcription")
    transcription: typed(choice, TRANSCRIPTIONS) = param(
        "implicit", "-", "implicit: the mass-matrix DAE with accelerations (derivatives) "
        "and multipliers as NLP variables; explicit: the formulated ODE (its KKT solve "
        "inside)")
    refine: Refinement = param(None, "-", "refine the mesh until the replay meets the "
                               "terminal targets")
    scheme: typed(choice, SCHEMES) = param("radau", "-", "collocation points")
    degree: typed(_degree) = param(3, "-", "collocation points per interval")
    intervals: typed(_intervals) = param(50, "-", "mesh intervals (uniform)")
    mesh: typed(_mesh) = param(None, "-", "piecewise-uniform mesh instead of intervals: "
                               "[[end fraction of T, intervals], ...]")
    inputs: dict[str, DecisionSignal] = param(..., "-", "decision signals by name")
    objective: Objective = param(None, "-", "effort, time, tracking")
    terminal: typed(_targets) = param({}, "state unit", "state name -> target at T")
    terminal_tolerance: typed(_nonneg) = param(0.0, "state unit", "allowed |x(T) − target|")
    final_time: FinalTime = param(None, "-", "fixed (horizon.t_end) or free final time")
    bounds: typed(_bounds) = param({}, "state unit", "state name -> [lower, upper]")
    # issue 29: a margin inside the bounds for the NLP; the replay is held to ``bounds``
    back_off: typed(_weights) = param({}, "state unit", "state name -> margin: the NLP keeps "
                                      "the state this far inside its bounds (the replay, "
                                      "refinement and correction check the bounds)")
    residual_bound: typed(_bound_or_none) = param(None, "constraint unit",
                                                  "|H|, |N| ≤ bound at collocation points")
    guess: typed(_guess) = param("controller", "-", "initial guess: controller (a run of "
                                 "the spec's controller), initial, or {run: <result folder>}")
    window: Window = param(None, "-", "optimize over [start, end] of the horizon only")
    correction: Correction = param(None, "-", "shift the terminal targets by the replay's "
                                   "miss and solve again (needs terminal)")
    ipopt: typed(_ipopt) = param({}, "-", "IPOPT options (max_iter, tol, ...)")
    quick: typed(mapping) = param({}, "-", "keys replaced in QUICK mode (make reproduce "
                                  "QUICK=1), e.g. {intervals: 40}")


def validate_optimize(section: Any, path: str = "optimize") -> OptimizeConfig:
    """The validated section (SpecError naming the field, exit 2)."""
    cfg = validate_config(OptimizeConfig, section, path, "the optimize section")
    if not cfg.inputs:
        raise SpecError(f"{path}.inputs", "needs at least one decision signal")
    for name, sig in cfg.inputs.items():
        if sig.lower > sig.upper:
            raise SpecError(f"{path}.inputs.{name}.lower", "above upper", sig.lower)
        if sig.smooth and not (sig.continuous and sig.shape == "polynomial"
                               and sig.smooth < sig.degree):
            raise SpecError(f"{path}.inputs.{name}.smooth", "needs continuous: true and a "
                            "polynomial of a higher degree", sig.smooth)
    for name, margin in cfg.back_off.items():
        if name not in cfg.bounds:
            raise SpecError(f"{path}.back_off.{name}", "backs off a state bound: set "
                            f"bounds.{name} too", margin)
        lo, hi = cfg.bounds[name]
        if not 2 * margin < hi - lo:
            raise SpecError(f"{path}.back_off.{name}", f"must be below half the bounds' "
                            f"width ({(hi - lo) / 2:g})", margin)
    ft = cfg.final_time
    if ft is not None and ft.lower > ft.upper:
        raise SpecError(f"{path}.final_time.lower", "above final_time.upper", ft.lower)
    if ft is not None and ft.search == "bisection" and not ft.free:
        raise SpecError(f"{path}.final_time.search", "bisection searches a free final time: "
                        "set final_time.free: true", ft.search)
    w = cfg.window
    if w is not None and w.end is not None and not w.start < w.end:
        raise SpecError(f"{path}.window.end", f"must be above window.start ({w.start:g} s)",
                        w.end)
    if w is not None and ft is not None and ft.free:
        raise SpecError(f"{path}.window", "a window needs a fixed final time (final_time.free: "
                        "false)", section.get("window"))
    if cfg.refine is not None and not cfg.terminal:
        raise SpecError(f"{path}.refine", "refines until the replay meets the terminal "
                        "targets: set terminal too", section.get("refine"))
    if cfg.correction is not None and not cfg.terminal:
        raise SpecError(f"{path}.correction", "corrects terminal targets: set terminal too",
                        section.get("correction"))
    if cfg.quick:
        for k in cfg.quick:
            if k not in QUICK_KEYS:
                raise SpecError(f"{path}.quick.{k}", "only intervals, mesh, degree, ipopt, "
                                "final_time, correction and refine may be replaced in QUICK "
                                "mode",
                                k, list(QUICK_KEYS))
        validate_config(OptimizeConfig, {**section, "quick": {}, **cfg.quick}, path,
                        "the optimize section")
    return cfg


def quick_section(section: Any) -> Any:
    """The section of a QUICK run (``make reproduce QUICK=1``, ``dde optimize --quick``):
    its own ``quick`` keys replace theirs (a coarser mesh, fewer iterations)."""
    if not isinstance(section, dict):
        return section
    out = dict(section)
    quick = out.pop("quick", None) or {}
    out.update(quick)
    return out

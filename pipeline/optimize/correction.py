"""Terminal targets and state bounds corrected by the replay (``optimize.correction``).

The collocation model and the replay (CVODES at the spec's tolerances) differ by the
transcription's error. Where the mesh cannot resolve a mode of the model that the
optimum excites (the Sfeir vehicle's wheel-radius mode, −0.71 ± 10.8j rad/s, on 2 s
intervals: docs/optimize.md, "Minimum time"), the optimum meets its terminal pose
exactly while its replay ends millimetres away. The correction solves
miss(target) = replay end − goal = 0 for the targets the NLP is given, by Broyden's
method (J. E. Dennis & R. B. Schnabel, Numerical Methods for Unconstrained
Optimization and Nonlinear Equations, 8.1):

    target_(k+1) = target_k − A_k⁻¹ miss_k,   A_0 = I,
    A_(k+1) = A_k + (Δmiss − A_k Δtarget) Δtargetᵀ / (Δtargetᵀ Δtarget)

each round one fixed-T NLP warm-started from the last optimum and one replay, until
every terminal state of the replay is within ``tolerance`` of the goal. Where the
transcription's error changes little with the optimum, A ≈ I and the first round
already removes the miss (the minimum-time replay: 2.46e-3 m to 1.5e-5 m); where the
replay end depends linearly on the targets, Broyden's method finds them in at most 2n
rounds for n targets (D. M. Gay, SIAM J. Numer. Anal. 16, 1979). State bounds hold at
the collocation points only, and the replay may pass them in between (the minimum-time
replay's |d| by 0.8 mm): each round also tightens a bound by the replay's excursion
beyond it (a back-off), until the replay stays inside. A round whose NLP fails ends
the correction with the best optimum. The answer stays
an optimum of the collocation problem, for targets within the transcription's error of
the goal (optimal for the transcription, not exactly for the integrated model: the
replay's own effort is reported beside the optimizer's objective), and the replay that
`dde run` reproduces is the one that reaches the goal.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from dde.control import collocation


@dataclasses.dataclass(frozen=True)
class ReplayCheck:
    """What the correction reads from one replay: the terminal states (the order of the
    problem's targets) and the lowest and highest value of every state, (nx,) each, over
    the optimized span."""

    end: np.ndarray
    low: np.ndarray
    high: np.ndarray


def _excursion(check: ReplayCheck, lower: np.ndarray, upper: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """How far the replay goes below ``lower`` and above ``upper`` (≥ 0; 0 where it
    stays inside or the state is unbounded)."""
    with np.errstate(invalid="ignore"):
        below = np.where(np.isfinite(lower), np.maximum(lower - check.low, 0.0), 0.0)
        above = np.where(np.isfinite(upper), np.maximum(check.high - upper, 0.0), 0.0)
    return below, above


def correct_by_replay(problem: collocation.Problem, mesh: np.ndarray, degree: int,
                      scheme: str, sol: collocation.Solution,
                      replay: Callable[[collocation.Solution], ReplayCheck],
                      tolerance: float, rounds: int, ipopt: dict, bounds=None
                      ) -> tuple[collocation.Solution, list[dict]]:
    """Shift ``problem``'s terminal targets by the replay's miss (Broyden) and tighten its
    state bounds by the replay's excursion beyond them, until the replay of the optimum
    ends within ``tolerance`` of the goal and stays within the bounds (at most
    ``rounds`` NLPs).

    ``replay(sol)`` integrates the optimum as ``dde run`` does. A bound is tightened by
    1.1 × the excursion (so that the next replay lands inside rather than on it). Returns
    the optimum whose replay was best (accepted, else the smallest of miss and excursion)
    and one record per replay: the targets and bounds the NLP was given, the replay's miss
    and excursion, the NLP's status and iterations (``chosen``: the one returned).
    ``bounds`` (lower, upper): what the replay is held to, when the NLP's own are backed
    off inside them (``optimize.back_off``; default: the NLP's)."""
    goal = np.asarray(problem.terminal_target, float)
    lower, upper = _nlp_bounds(problem)
    lower0, upper0 = (lower, upper) if bounds is None else (np.asarray(bounds[0], float),
                                                            np.asarray(bounds[1], float))
    fixed = dataclasses.replace(problem, free_time=False, t_final=float(sol.t_final))
    target, lower, upper = goal.copy(), lower.copy(), upper.copy()
    best, best_score, best_round, history = sol, (True, np.inf), 0, []
    current = sol
    jac = np.eye(len(goal))  # Broyden's estimate of d miss / d target
    last = None
    for k in range(rounds + 1):
        check = replay(current)
        miss = np.asarray(check.end, float) - goal
        below, above = _excursion(check, lower0, upper0)
        if last is not None and np.any(target != last[0]):
            d_target, d_miss = target - last[0], miss - last[1]
            jac = jac + np.outer(d_miss - jac @ d_target, d_target) / (d_target @ d_target)
        last = (target.copy(), miss)
        worst, excursion = float(np.max(np.abs(miss))), float(max(below.max(), above.max()))
        accepted = worst <= tolerance and excursion <= 0.0
        history.append({"round": k, "target": target.tolist(),
                        "bounds_tightened": _tightened(lower, upper, lower0, upper0),
                        "replay_miss": miss.tolist(), "replay_miss_max": worst,
                        "replay_excursion_max": excursion, "accepted": accepted,
                        "status": current.status, "iterations": current.iterations})
        score = (not accepted, max(worst, excursion))
        if score < best_score:
            best, best_score, best_round = current, score, len(history) - 1
        if accepted or k == rounds:
            break
        if worst > tolerance:
            try:
                target = target - np.linalg.solve(jac, miss)
            except np.linalg.LinAlgError:
                target = target - miss
        lower, upper = lower + 1.1 * below, upper - 1.1 * above
        gx, gw = collocation.warm_start(current)
        nxt = collocation.solve(dataclasses.replace(fixed, terminal_target=target,
                                                    x_lower=lower, x_upper=upper),
                                mesh, degree, scheme, gx, gw, ipopt)
        if not nxt.success:
            history.append({"round": k + 1, "target": target.tolist(),
                            "bounds_tightened": _tightened(lower, upper, lower0, upper0),
                            "replay_miss": None, "replay_miss_max": None,
                            "replay_excursion_max": None, "accepted": False,
                            "status": nxt.status, "iterations": nxt.iterations})
            break
        current = nxt
    for i, rec in enumerate(history):
        rec["chosen"] = i == best_round
    return best, history


def _nlp_bounds(problem: collocation.Problem) -> tuple[np.ndarray, np.ndarray]:
    """The NLP's state bounds (±inf where there are none)."""
    nx = problem.nx
    lower = np.full(nx, -np.inf) if problem.x_lower is None else np.asarray(problem.x_lower)
    upper = np.full(nx, np.inf) if problem.x_upper is None else np.asarray(problem.x_upper)
    return np.asarray(lower, float), np.asarray(upper, float)


def _tightened(lower, upper, lower0, upper0) -> dict[int, list[float | None]]:
    """The state bounds that differ from the spec's: state index → [lower, upper]
    (None: unbounded)."""
    def num(v):
        return float(v) if np.isfinite(v) else None

    return {int(i): [num(lower[i]), num(upper[i])]
            for i in np.flatnonzero((lower != lower0) | (upper != upper0))}

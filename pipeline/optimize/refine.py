"""Mesh refinement by the replay (``optimize.refine``, docs/optimize.md).

An optimum meets its terminal targets on the collocation model; its replay (CVODES, as
``dde run`` integrates it) misses them by the transcription's error, which is the sum of
each interval's local defect carried to the end by the dynamics. The refinement
measures both: the local defect of every interval (its ODE integrated by CVODES from
the optimum's mesh state, :func:`dde.control.collocation.interval_defects`) and, by the
adjoint of the linearized collocation equations, how much of it reaches each terminal
target (:func:`dde.control.collocation.propagated_defects`: the sum predicts the
replay's miss, to first order). While the replay misses by more than ``tolerance``,
the intervals with the largest shares are split (largest first, until the predicted
miss of the rest is below ``factor`` × ``tolerance``; each into enough pieces for
Radau's h⁵ to bring its share there), and the NLP is solved again on the finer mesh,
warm-started from the last optimum (a free final time stays free). The pieces of a split
interval keep its signal polynomial (equalities of every derivative where they meet,
``collocation.solve(groups=...)``): the refinement resolves the state, it does not give
the signals more freedom, so the refined optimum is the same problem's, more accurately
integrated (a minimum-time optimum otherwise buys time with set-point swings the next
mesh cannot resolve either: measured, T fell to the bound while the miss stayed 1 cm). A
state bound the
replay passes between collocation points is tightened by 1.1 × the excursion (the
back-off of ``dde.optimize.correction``). Every round is recorded: mesh size, the
replay's miss and the predicted one, the NLP's status.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from dde.control import collocation
from dde.optimize.correction import ReplayCheck, _excursion, _nlp_bounds, _tightened
from dde.optimize.solve import normalized_mesh, record

ORDER = 3  # a local defect shrinks as h^5 for Radau IIA (degree 3) on smooth solutions,
# as h^4 on stiff components; assumed h^3 here, so that one split is enough more often
# than not (measured on the minimum-time slalom: h^5 took four rounds)


def split_plan(contrib: np.ndarray, tolerance: float, factor: float,
               order: int = ORDER) -> dict[int, int]:
    """interval → pieces: the intervals whose shares (``contrib``, (N, m)) make up the
    predicted miss beyond ``factor`` × ``tolerance``, largest first, each split so that
    its share drops below the margin left to it."""
    share = np.abs(contrib)
    score = share.max(axis=1)
    order_k = np.argsort(-score)
    target = factor * tolerance
    rest = share.sum(axis=0)  # what the unsplit intervals still contribute
    chosen: list[int] = []
    for k in order_k:
        if np.all(rest <= target) or score[k] <= 0:
            break
        chosen.append(int(k))
        rest = rest - share[k]
    if not chosen:
        return {}
    per = target / (2 * len(chosen))  # each split interval's allowance
    return {k: int(np.clip(np.ceil((score[k] / per) ** (1.0 / order)), 2, 16))
            for k in chosen}


def split_mesh(mesh: np.ndarray, plan: dict[int, int], groups: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """Normalized breaks with interval k cut into ``plan[k]`` equal pieces, and each new
    interval's signal group (its parent's: the pieces keep one polynomial)."""
    groups = np.arange(len(mesh) - 1) if groups is None else np.asarray(groups)
    out, grp = [mesh[0]], []
    for k in range(len(mesh) - 1):
        n = plan.get(k, 1)
        out += list(np.linspace(mesh[k], mesh[k + 1], n + 1)[1:])
        grp += [int(groups[k])] * n
    return np.array(out), np.array(grp, int)


def refine_by_replay(problem: collocation.Problem, degree: int, scheme: str,
                     sol: collocation.Solution,
                     replay: Callable[[collocation.Solution], ReplayCheck],
                     tolerance: float, rounds: int, factor: float, max_intervals: int,
                     ipopt: dict, bounds=None) -> tuple[collocation.Solution, list[dict]]:
    """Refine the mesh of ``sol`` until its replay ends within ``tolerance`` of every
    terminal target and inside the state bounds (at most ``rounds`` NLPs). Returns the
    accepted optimum (else the one whose replay missed least) and one record per
    replay. ``bounds`` (lower, upper): what the replay is held to, when the NLP's own are
    backed off inside them (``optimize.back_off``; default: the NLP's)."""
    goal = np.asarray(problem.terminal_target, float)
    lower, upper = _nlp_bounds(problem)
    lower0, upper0 = (lower, upper) if bounds is None else (np.asarray(bounds[0], float),
                                                            np.asarray(bounds[1], float))
    lower, upper = lower.copy(), upper.copy()
    best, best_score, best_round, history = sol, (True, np.inf), 0, []
    current = sol
    for k in range(rounds + 1):
        check = replay(current)
        miss = np.asarray(check.end, float) - goal
        below, above = _excursion(check, lower0, upper0)
        worst, excursion = float(np.max(np.abs(miss))), float(max(below.max(), above.max()))
        accepted = worst <= tolerance and excursion <= 0.0
        rec = {"round": k, **record(current), "replay_miss": miss.tolist(),
               "replay_miss_max": worst, "replay_excursion_max": excursion,
               "bounds_tightened": _tightened(lower, upper, lower0, upper0),
               "accepted": accepted}
        history.append(rec)
        score = (not accepted, max(worst, excursion))
        if score < best_score:
            best, best_score, best_round = current, score, len(history) - 1
        if accepted or k == rounds:
            break
        mesh = normalized_mesh(current)
        plan: dict[int, int] = {}
        if worst > tolerance:
            fixed = dataclasses.replace(problem, free_time=False,
                                        t_final=float(current.t_final))
            defects = collocation.interval_defects(fixed, current)
            predicted, contrib = collocation.propagated_defects(fixed, current, defects)
            plan = split_plan(contrib, tolerance, factor)
            rec["predicted_miss"] = predicted.tolist()
            rec["split"] = {str(i): n for i, n in sorted(plan.items())}
        lower, upper = lower + 1.1 * below, upper - 1.1 * above
        new_mesh, groups = split_mesh(mesh, plan, current.groups)
        if len(new_mesh) - 1 > max_intervals:
            rec["stopped"] = f"the refined mesh would have {len(new_mesh) - 1} intervals " \
                             f"(max_intervals {max_intervals})"
            break
        if not plan and excursion <= 0.0:
            rec["stopped"] = "no interval to split (the miss is not the mesh's)"
            break
        nxt = collocation.solve(dataclasses.replace(problem, x_lower=lower, x_upper=upper),
                                new_mesh, degree, scheme, ipopt=ipopt, warm=current,
                                groups=groups)
        if not nxt.success:
            history.append({"round": k + 1, **record(nxt), "replay_miss": None,
                            "replay_miss_max": None, "replay_excursion_max": None,
                            "bounds_tightened": _tightened(lower, upper, lower0, upper0),
                            "accepted": False})
            break
        current = nxt
    for i, rec in enumerate(history):
        rec["chosen"] = i == best_round
    return best, history

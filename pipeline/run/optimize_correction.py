"""Terminal targets corrected by the replay (``optimize.correction``).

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
already removes the miss (the minimum-time replay: 2.46e-3 m to 7e-6 m); where the
replay end depends linearly on the targets, Broyden's method finds them in at most 2n
rounds for n targets (D. M. Gay, SIAM J. Numer. Anal. 16, 1979). A round whose NLP
fails ends it with the best optimum. The answer stays
an optimum of the collocation problem, for targets within the transcription's error of
the goal (optimal for the transcription, not exactly for the integrated model: the
replay's own effort is reported beside the optimizer's objective), and the replay that
`dde run` reproduces is the one that reaches the goal.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from pipeline.run import collocation


def warm_guess(sol: collocation.Solution):
    """(state guess, signal guesses) continuing ``sol`` on the same [t_start, T]."""
    def gx(t):
        return sol.state(np.clip(np.atleast_1d(t), sol.breaks[0], sol.breaks[-1]))

    gw = {n: (lambda t, n=n: sol.signal(n, np.clip(np.atleast_1d(t), sol.breaks[0],
                                                  sol.breaks[-1])))
          for n in sol.coefficients}
    return gx, gw


def correct_terminal(problem: collocation.Problem, mesh: np.ndarray, degree: int,
                     scheme: str, sol: collocation.Solution,
                     replay_end: Callable[[collocation.Solution], np.ndarray],
                     tolerance: float, rounds: int, ipopt: dict
                     ) -> tuple[collocation.Solution, list[dict]]:
    """Shift ``problem``'s terminal targets by the replay's miss until the replay of the
    optimum ends within ``tolerance`` of the goal (at most ``rounds`` NLPs).

    ``replay_end(sol)`` integrates the optimum as ``dde run`` does and returns its
    terminal states (the order of ``problem.terminal_target``). Returns the optimum
    whose replay missed least and one record per replay: the targets the NLP was given,
    the replay's miss, the NLP's status and iterations (``chosen``: the one returned)."""
    goal = np.asarray(problem.terminal_target, float)
    fixed = dataclasses.replace(problem, free_time=False, t_final=float(sol.t_final))
    target = goal.copy()
    best, best_miss, best_round, history = sol, np.inf, 0, []
    current = sol
    jac = np.eye(len(goal))  # Broyden's estimate of d miss / d target
    last = None
    for k in range(rounds + 1):
        miss = np.asarray(replay_end(current), float) - goal
        if last is not None:
            d_target, d_miss = target - last[0], miss - last[1]
            jac = jac + np.outer(d_miss - jac @ d_target, d_target) / (d_target @ d_target)
        last = (target.copy(), miss)
        worst = float(np.max(np.abs(miss)))
        history.append({"round": k, "target": target.tolist(), "replay_miss": miss.tolist(),
                        "replay_miss_max": worst, "status": current.status,
                        "iterations": current.iterations})
        if worst < best_miss:
            best, best_miss, best_round = current, worst, len(history) - 1
        if worst <= tolerance or k == rounds:
            break
        try:
            target = target - np.linalg.solve(jac, miss)
        except np.linalg.LinAlgError:
            target = target - miss
        gx, gw = warm_guess(current)
        nxt = collocation.solve(dataclasses.replace(fixed, terminal_target=target), mesh,
                                degree, scheme, gx, gw, ipopt)
        if not nxt.success:
            history.append({"round": k + 1, "target": target.tolist(), "replay_miss": None,
                            "replay_miss_max": None, "status": nxt.status,
                            "iterations": nxt.iterations})
            break
        current = nxt
    for i, rec in enumerate(history):
        rec["chosen"] = i == best_round
    return best, history

"""Solving the problem: one NLP, or minimum time by bisection over fixed-T problems
(``final_time.search``), on the mesh of the ``optimize:`` section (docs/optimize.md)."""

from __future__ import annotations

import numpy as np

from dde.control import collocation
from dde.spec.optimize import OptimizeConfig


def mesh_breaks(cfg: OptimizeConfig) -> np.ndarray:
    """Normalized mesh breaks 0 … 1: uniform (``intervals``) or piecewise (``mesh``)."""
    if not cfg.mesh:
        return np.linspace(0.0, 1.0, cfg.intervals + 1)
    out, start = [0.0], 0.0
    for end, n in cfg.mesh:
        out += list(np.linspace(start, end, n + 1)[1:])
        start = end
    return np.array(out)


def ipopt_options(cfg: OptimizeConfig) -> dict:
    """IPOPT's options: dde's defaults (500 iterations, tolerance 1e-8), then the spec's."""
    return {"max_iter": 500, "tol": 1e-8, **cfg.ipopt}


def solve(problem: collocation.Problem, cfg: OptimizeConfig, gx, gw
          ) -> tuple[collocation.Solution, list[dict]]:
    """The optimum of ``problem`` from the guesses (``gx`` states, ``gw`` signals), and
    the bisection's probes (empty unless ``final_time.search: bisection``)."""
    ft = cfg.final_time
    mesh = mesh_breaks(cfg)
    if ft is not None and ft.free and ft.search == "bisection":
        return bisect_final_time(problem, mesh, cfg, gx, gw, ipopt_options(cfg))
    return collocation.solve(problem, mesh, cfg.degree, cfg.scheme, gx, gw,
                             ipopt_options(cfg)), []


def bisect_final_time(problem: collocation.Problem, mesh: np.ndarray, cfg: OptimizeConfig,
                      gx, gw, ipopt: dict) -> tuple[collocation.Solution, list[dict]]:
    """Minimum time as a sequence of fixed-T problems (``final_time.search: bisection``).

    T_hi = ``horizon.t_end`` is solved first (from the spec's guess; it must succeed),
    T_lo = ``final_time.lower``; each probe T = (T_lo + T_hi)/2 is the fixed-T problem
    (terminal constraints, bounds, the other objective terms) warm-started from the last
    optimum compressed in time to [0, T]. A probe that IPOPT solves becomes T_hi, any
    other status (infeasible, iteration limit) T_lo, until T_hi − T_lo ≤ ``tolerance``.
    Returns the optimum at the final T_hi (the shortest T solved) and every probe."""
    import dataclasses

    fixed = dataclasses.replace(problem, free_time=False)
    ft = cfg.final_time

    def at(t_final, guess_x, guess_w):
        return collocation.solve(dataclasses.replace(fixed, t_final=float(t_final)), mesh,
                                 cfg.degree, cfg.scheme, guess_x, guess_w, ipopt)

    def probe(s: collocation.Solution) -> dict:
        return {"t_final": s.t_final, "status": s.status, "success": s.success,
                "iterations": s.iterations, "objective": s.objective,
                "constraint_violation": s.constraint_violation}

    best = at(problem.t_final, gx, gw)
    probes = [probe(best)]
    lo, hi = ft.lower, problem.t_final
    while best.success and hi - lo > ft.tolerance:
        mid = 0.5 * (lo + hi)
        s = at(mid, *collocation.warm_start(best, best.t_final / mid))
        probes.append(probe(s))
        if s.success:
            hi, best = mid, s
        else:
            lo = mid
    return best, probes



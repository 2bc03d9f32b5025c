"""Solving the problem: one NLP; minimum time as one NLP with T a decision, warm-started
from the fixed-T optimum, with the bisection over fixed-T problems as its fallback
(``final_time.search``), on the mesh of the ``optimize:`` section (docs/optimize.md)."""

from __future__ import annotations

import dataclasses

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


def normalized_mesh(sol: collocation.Solution) -> np.ndarray:
    """An optimum's mesh as normalized breaks 0 … 1 (a refined mesh, for the next NLP)."""
    b = np.asarray(sol.breaks, float)
    out = (b - b[0]) / (b[-1] - b[0])
    out[0], out[-1] = 0.0, 1.0
    return out


def ipopt_options(cfg: OptimizeConfig) -> dict:
    """IPOPT's options: dde's defaults (500 iterations, tolerance 1e-8; MUMPS with the
    METIS ordering, measured 10 % faster than its automatic choice on the Table 5.2 NLP;
    the initial point pushed at most 1e-6 inside its bounds, so that a guess on a bound,
    the thesis' schedule at |d| = d_turn, stays the guess: 31 iterations, not 65), then
    the spec's."""
    return {"max_iter": 500, "tol": 1e-8, "mumps_pivot_order": 5, "bound_push": 1e-6,
            "bound_frac": 1e-6, **cfg.ipopt}


def record(s: collocation.Solution) -> dict:
    """One NLP's line of ``optimize.json``: T, status, iterations, objective, violation,
    seconds in IPOPT."""
    return {"t_final": s.t_final, "status": s.status, "success": s.success,
            "iterations": s.iterations, "objective": s.objective,
            "constraint_violation": s.constraint_violation,
            "intervals": len(s.breaks) - 1, "ipopt_s": s.stats.get("ipopt_s")}


def solve(problem: collocation.Problem, cfg: OptimizeConfig, start
          ) -> tuple[collocation.Solution, dict]:
    """The optimum of ``problem`` from ``start`` (a :class:`dde.optimize.problem.Guess`:
    state and signal guesses, or a previous optimum), and the record of the search for a
    free final time (empty for a fixed T):

    - ``search: direct`` (default): with ``warm_start``, the fixed-T problem at
      ``horizon.t_end`` first (or the start itself when it is an optimum at that T on
      this mesh), then the NLP with T a decision from its optimum (else from the guess);
      if that NLP fails and ``fallback: bisection``, the bisection from the fixed-T
      optimum (``method: bisection``, ``fallback_from: direct``);
    - ``search: bisection``: the bisection from the guess.
    """
    ft = cfg.final_time
    mesh = mesh_breaks(cfg)
    opts = ipopt_options(cfg)
    warm = getattr(start, "solution", None)
    gx, gw = start

    def first(pb: collocation.Problem) -> collocation.Solution:
        if warm is not None:
            return collocation.solve(pb, mesh, cfg.degree, cfg.scheme, ipopt=opts, warm=warm,
                                     warm_scale=warm.t_final / pb.t_final)
        return collocation.solve(pb, mesh, cfg.degree, cfg.scheme, gx, gw, opts)

    if ft is None or not ft.free:
        return first(problem), {}
    if ft.search == "bisection":
        best, probes = bisect_final_time(problem, mesh, cfg, gx, gw, opts)
        return best, {"method": "bisection", "probes": probes}
    fixed = None
    rec: dict = {"method": "direct"}
    if ft.warm_start:
        if warm is not None and abs(warm.t_final - problem.t_final) <= 1e-9 * problem.t_final \
                and len(warm.breaks) == len(mesh):  # an optimum at T = horizon.t_end already
            fixed = warm
            rec["warm_start"] = {"from": getattr(start, "source", "guess"),
                                 "t_final": warm.t_final, "success": True, "iterations": 0}
        else:
            fixed = first(dataclasses.replace(problem, free_time=False))
            rec["warm_start"] = record(fixed)
    if fixed is not None and fixed.success:
        free = collocation.solve(problem, mesh, cfg.degree, cfg.scheme, ipopt=opts, warm=fixed)
    else:
        free = first(problem)
    rec["direct"] = record(free)
    if free.success or ft.fallback == "none":
        return free, rec
    # the free-T NLP failed: the bisection, from the fixed-T optimum when there is one
    ok = fixed is not None and fixed.success and fixed.status != "guess"
    best, probes = bisect_final_time(problem, mesh, cfg, gx, gw, opts,
                                     first=fixed if ok else None)
    rec.update({"method": "bisection", "fallback_from": "direct", "probes": probes})
    return best, rec


def bisect_final_time(problem: collocation.Problem, mesh: np.ndarray, cfg: OptimizeConfig,
                      gx, gw, ipopt: dict, first: collocation.Solution | None = None
                      ) -> tuple[collocation.Solution, list[dict]]:
    """Minimum time as a sequence of fixed-T problems (``final_time.search: bisection``,
    or the fallback of a failed free-T NLP).

    T_hi = ``horizon.t_end`` is solved first (from the spec's guess, or ``first``, its
    optimum already solved; it must succeed), T_lo = ``final_time.lower``; each probe
    T = (T_lo + T_hi)/2 is the fixed-T problem (terminal constraints, bounds, the other
    objective terms) warm-started from the last optimum compressed in time to [0, T]. A
    probe that IPOPT solves becomes T_hi, any other status (infeasible, iteration limit)
    T_lo, until T_hi − T_lo ≤ ``tolerance``. Returns the optimum at the final T_hi (the
    shortest T solved) and every probe."""
    fixed = dataclasses.replace(problem, free_time=False)
    ft = cfg.final_time

    def at(t_final, **guess):
        return collocation.solve(dataclasses.replace(fixed, t_final=float(t_final)), mesh,
                                 cfg.degree, cfg.scheme, ipopt=ipopt, **guess)

    best = first if first is not None else at(problem.t_final, guess_x=gx, guess_w=gw)
    probes = [record(best)]
    lo, hi = ft.lower, problem.t_final
    while best.success and hi - lo > ft.tolerance:
        mid = 0.5 * (lo + hi)
        s = at(mid, warm=best, warm_scale=best.t_final / mid)
        probes.append(record(s))
        if s.success:
            hi, best = mid, s
        else:
            lo = mid
    return best, probes

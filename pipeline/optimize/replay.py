"""The replay of an optimum by ``dde run`` (CVODES) and what it verifies: the spec it
runs (the optimum's table over the base law), its end state, the terminal errors and the
objective recomputed along it (docs/optimize.md, "Verification by replay")."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np

from dde.control import collocation
from dde.controllers.table import write_table
from dde.errors import SimulationFailure
from dde.optimize.correction import ReplayCheck
from dde.optimize.quadrature import simpson
from dde.run.assemble import build
from dde.spec.optimize import OptimizeConfig

TABLE = "inputs.csv"  # the optimum's table, beside the replay spec that names it


def replay_spec(raw: dict, name: str, table: Path, digest: str, base_spec: dict,
                 t_final: float, windowed: bool = False) -> dict:
    """The spec ``dde run`` replays: the table of the optimum over the base law; up to
    T, or (an optimization over a window) the whole horizon, the base law outside it."""
    spec = copy.deepcopy(raw)
    spec.pop("optimize", None)
    spec.pop("extends", None)
    spec.pop("sweep", None)
    spec["name"] = f"{name}-replay"
    spec["description"] = f"replay of the optimum of {name} (dde optimize) by dde run"
    spec["controller"] = {"type": "table", "file": str(table), "digest": digest,
                          "base": base_spec}
    if windowed:
        spec["controller"]["outside"] = "base"
    else:
        spec.setdefault("horizon", {})["t_end"] = float(t_final)
    return spec


def replay_check(raw: dict, name: str, base_spec: dict, cfg: OptimizeConfig,
                  windowed: bool, scratch: Path):
    """A function: optimum → its replay's :class:`ReplayCheck` (CVODES, as ``dde run``
    integrates it; nothing written but a scratch table), for the correction."""
    from dde.simulate.run import simulate

    def check(sol: collocation.Solution) -> ReplayCheck:
        table = scratch / "correction-inputs.csv"
        digest = write_table(table, sol.breaks, sol.coefficients)
        spec = replay_spec(raw, name, table, digest, base_spec, sol.t_final, windowed)
        traj = simulate(build(spec).experiment)
        if not traj.complete:
            raise SimulationFailure(f"the replay of {name}'s optimum failed during the "
                                    "correction", dict(traj.failure or {}))
        return check_of(traj, sol, cfg, windowed)

    return check


def check_of(traj, sol: collocation.Solution, cfg: OptimizeConfig, windowed: bool
             ) -> ReplayCheck:
    """What the correction and the refinement read from a replay: its terminal states and
    every state's range over the optimized span."""
    t0, t1 = float(sol.breaks[0]), float(sol.breaks[-1])
    end = replay_end(traj, sol, windowed)
    span = traj.state[(traj.t >= t0 - 1e-9) & (traj.t <= t1 + 1e-9), :len(sol.states[0])]
    return ReplayCheck(np.array([end[traj.state_names.index(n)] for n in cfg.terminal]),
                       span.min(axis=0), span.max(axis=0))


def replay_end(traj, sol: collocation.Solution, windowed: bool) -> np.ndarray:
    """The replay's state where the optimized span ends: the window's end, else its last
    sample."""
    return _at(traj, float(sol.breaks[-1])) if windowed else traj.state[-1]


def _at(traj, t: float) -> np.ndarray:
    """The replay's state at ``t``: its sample there (a window end on the output grid),
    else linear interpolation between samples."""
    k = int(np.argmin(np.abs(traj.t - t)))
    if abs(traj.t[k] - t) <= 1e-9 * max(1.0, abs(t)):
        return traj.state[k]
    return np.array([np.interp(t, traj.t, traj.state[:, j]) for j in range(traj.state.shape[1])])


def interval_quadrature(traj, sol: collocation.Solution, problem: collocation.Problem,
                        integrand) -> float:
    """∫ integrand dt along the replay over the optimized span, mesh interval by mesh
    interval: the replay's input jumps at every mesh point (a set-point's rate, fed
    forward, changes there), so a rule across them is first order; between them it is
    smooth. On interval k the nodes are its ends and the output samples inside; the
    state at an end is the replay's sample there, else extrapolated from the interval's
    own last (first) two samples by the cubic Hermite polynomial of the collocated ODE
    (the replay's law on that interval); Simpson's rule on those nodes (error O(dt⁴)
    where the old rule on the output grid was off by 0.8 % on the Table 5.2 optimum).
    ``integrand(t, X, k)`` (X: (n, nx), k the interval of every row) → values."""
    nx = problem.nx
    tt, X = traj.t, traj.state[:, :nx]
    br = np.asarray(sol.breaks, float)
    N = len(br) - 1
    eps = 1e-9 * max(1.0, abs(br[-1]))
    coef = np.hstack([sol.coefficients[s.name] for s in problem.signals]) \
        if problem.signals else np.zeros((N, 0))
    f = problem.ode
    P = np.asarray(problem.p, float)

    def rates(t, x, k):
        t = np.atleast_1d(t)
        out = f.map(len(t))(t.reshape(1, -1), x.T, coef[k].T, br[k].reshape(1, -1),
                            np.diff(br)[k].reshape(1, -1), np.tile(P[:, None], len(t)))
        return np.array(out, float).T

    def at(t_end, i0, i1, k):
        """x(t_end) from samples i0, i1 of interval k (cubic Hermite, extrapolated)."""
        t0, t1 = tt[i0], tt[i1]
        d = rates(np.array([t0, t1]), X[[i0, i1]], np.array([k, k]))
        hh = t1 - t0
        s = (t_end - t0) / hh
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        return h00 * X[i0] + h10 * hh * d[0] + h01 * X[i1] + h11 * hh * d[1]

    total = 0.0
    for k in range(N):
        a, b = br[k], br[k + 1]
        inner = np.flatnonzero((tt > a + eps) & (tt < b - eps))
        ends = []
        for t_end, near in ((a, inner[:2]), (b, inner[-2:][::-1])):
            hit = np.flatnonzero(np.abs(tt - t_end) <= eps)
            if len(hit):
                ends.append(X[hit[0]])
            elif len(near) == 2:
                ends.append(at(t_end, near[0], near[1], k))
            else:  # fewer than two samples inside: the interpolant of the samples
                ends.append(np.array([np.interp(t_end, tt, X[:, j]) for j in range(nx)]))
        nodes = np.concatenate([[a], tt[inner], [b]])
        states = np.vstack([ends[0], X[inner], ends[1]])
        vals = integrand(nodes, states, np.full(len(nodes), k))
        total += simpson(vals, nodes)
    return total


def effort_integrand(problem: collocation.Problem, sol: collocation.Solution, cfg,
                     u_fun, input_names: list[str]):
    """Σ w·(signal)² of ``objective.effort`` at (t, X, k): a model input by the law
    (``u_fun``: the table's polynomial on interval k over the base controller, feedback
    included), a decision signal by its polynomial."""
    br = np.asarray(sol.breaks, float)
    N = len(br) - 1
    coef = np.hstack([sol.coefficients[s.name] for s in problem.signals]) \
        if problem.signals else np.zeros((N, 0))
    P = np.asarray(problem.p, float)
    weights = cfg.objective.effort

    def integrand(t, X, k):
        U = None
        out = np.zeros(len(t))
        for name, w in weights.items():
            if name in sol.coefficients:
                c = sol.coefficients[name][k]
                s = (t - br[k]) / np.diff(br)[k]
                v = sum(c[:, j] * s**j for j in range(c.shape[1]))
            else:
                if U is None:
                    U = np.array(u_fun.map(len(t))(
                        t.reshape(1, -1), X.T, coef[k].T, br[k].reshape(1, -1),
                        np.diff(br)[k].reshape(1, -1), np.tile(P[:, None], len(t))), float)
                v = U[input_names.index(name)]
            out += w * v**2
        return out

    return integrand


def verify(sol, problem, cfg, traj, windowed: bool = False, helpers: dict | None = None
           ) -> dict:
    """The replay (CVODES) against the optimizer: terminal states, objective. With a
    window, at the window's end (and the terminal targets once more at the horizon's
    end: ``replay_horizon_terminal_error_max``), the effort over the window.
    ``replay_effort`` is integrated interval by interval (:func:`interval_quadrature`,
    with ``helpers``' input function), else by Simpson's rule on the output grid."""
    out: dict[str, Any] = {}
    names = traj.state_names
    t_stop = float(sol.breaks[-1])
    end_state = replay_end(traj, sol, windowed)
    if cfg.terminal:
        rep = np.array([end_state[names.index(n)] for n in cfg.terminal])
        opt = np.array([sol.states[-1, names.index(n)] for n in cfg.terminal])
        tgt = np.array(list(cfg.terminal.values()))
        out["replay_terminal_error_max"] = float(np.max(np.abs(rep - tgt)))
        out["optimizer_terminal_error_max"] = float(np.max(np.abs(opt - tgt)))
        out["replay_vs_optimizer_terminal_max"] = float(np.max(np.abs(rep - opt)))
        if "x" in cfg.terminal and "y" in cfg.terminal:
            out["replay_position_error"] = float(np.hypot(rep[0] - tgt[0], rep[1] - tgt[1])) \
                if list(cfg.terminal)[:2] == ["x", "y"] else float("nan")
            ix, iy = list(cfg.terminal).index("x"), list(cfg.terminal).index("y")
            out["replay_position_error"] = float(np.hypot(rep[ix] - tgt[ix], rep[iy] - tgt[iy]))
            out["optimizer_position_error"] = float(np.hypot(opt[ix] - tgt[ix],
                                                             opt[iy] - tgt[iy]))
        if windowed:
            last = np.array([traj.state[-1, names.index(n)] for n in cfg.terminal])
            out["replay_horizon_terminal_error_max"] = float(np.max(np.abs(last - tgt)))
    final = sol.states[-1]
    out["replay_vs_optimizer_state_max"] = float(np.max(np.abs(end_state[:len(final)] - final)))
    # the objective recomputed along the replay (Simpson's rule on the output grid; over
    # the window with one)
    obj = cfg.objective
    m = (traj.t >= sol.breaks[0] - 1e-9) & (traj.t <= t_stop + 1e-9)
    if obj is not None and obj.effort:
        if helpers is not None and problem.ode is not None:
            out["replay_effort"] = interval_quadrature(traj, sol, problem, effort_integrand(
                problem, sol, cfg, helpers["u"], helpers["inputs"]))
            out["replay_effort_method"] = "Simpson per mesh interval"
        else:
            effort = sum(w * simpson(traj.column(n)[m] ** 2, traj.t[m])
                         for n, w in obj.effort.items())
            out["replay_effort"] = float(effort)
            out["replay_effort_method"] = "Simpson on the output grid"
    tr = obj.tracking if obj is not None else None
    if tr is not None and tr.weight > 0 and all(k in traj.reference for k in (tr.x, tr.y,
                                                                            tr.theta)):
        # the reference the replay recorded (the table's base law: pd set-points)
        th = traj.column(tr.theta)
        e = (-(traj.column(tr.state_x) - traj.column(tr.x)) * np.sin(th)
             + (traj.column(tr.state_y) - traj.column(tr.y)) * np.cos(th))
        out["replay_tracking"] = float(tr.weight * simpson(e[m] ** 2, traj.t[m]))
    return out



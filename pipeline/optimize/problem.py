"""``dde optimize SPEC``: optimal open-loop inputs by direct collocation, verified by replay.

The spec is an ordinary experiment spec plus an ``optimize:`` section
(:mod:`pipeline.spec.optimize`). The experiment is assembled as ``dde run`` does
(derive, formulate, plan the controller); the optimal-control problem is the formulated
first-order system of the model (λ states included for ``lambda_dot``) with the
spec's controller as *base*: decision signals replace model inputs (``tau_d``, open
loop) or set-points of its PD laws (``d_desired``: 5.18 around an optimized d_d(t)).
A planned PD controller (``sfeir_dubins``) is replayed as the ``pd`` law it planned.

Outputs in ``results/<name>/`` (or ``--out``):

- ``optimization.h5``: IPOPT's statistics as root attributes (``status``,
  ``success``, ``iterations``, ``objective``, ``constraint_violation``, ``complete``),
  the mesh and collocation states, the decision coefficients, the replay's check;
- ``inputs.csv``: the optimal signals as a ``table`` controller file;
- ``replay.yaml``: the spec with ``controller: {type: table, ...}`` and no
  ``optimize:``, run at once by the ordinary path (CVODES) into ``replay/``;
- ``optimize.json``: hash, status, and the verification numbers (last: a folder
  without it is not a finished optimization).

An IPOPT failure (infeasible, iteration limit) keeps the best iterate (``complete =
false``) and raises :class:`~pipeline.errors.SimulationFailure` (exit 3).
"""

from __future__ import annotations

import copy
import hashlib
import inspect
import json
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from pipeline.control import collocation
from pipeline.controllers.base import controller_from_spec
from pipeline.controllers.pd import PDController
from pipeline.controllers.table import (
    base_signals,
    combined_inputs,
    polynomial,
    signal_names,
    write_table,
)
from pipeline.errors import SimulationFailure, SpecError
from pipeline.optimize.correction import ReplayCheck, correct_by_replay
from pipeline.run.assemble import build
from pipeline.spec.optimize import OptimizeConfig, validate_optimize

RESULTS_ROOT = Path("results")


@dataclass
class OptimizeResult:
    name: str
    folder: Path
    skipped: bool
    info: dict


# --------------------------------------------------------------------------- the base law
def base_section(controller, resolved: dict | None) -> dict | None:
    """The replayable (unplanned) controller section of the spec's controller: a PD
    law (planned or not) as ``pd``; other unplanned types as written."""
    from pipeline.planners import PLANNERS

    if isinstance(controller, PDController):
        laws = {}
        for name, law in controller.laws.items():
            laws[name] = {k: law[k] for k in ("coordinate", "kp", "kd", "feedforward", "offset")}
            laws[name]["desired"] = dict(law["desired"])
        return {"type": "pd", "laws": laws}
    section = resolved or {"type": "constant"}
    if section.get("type", "constant") in PLANNERS:
        raise SpecError("controller.type", "dde optimize replays planned controllers only when "
                        "they are pd laws", section.get("type"))
    return section


def _opt(cfg: OptimizeConfig, quick: bool) -> OptimizeConfig:
    if not quick or not cfg.quick:
        return cfg
    data = cfg.model_dump(exclude_none=True)
    data.update(cfg.quick)
    data["quick"] = {}
    return OptimizeConfig.model_validate(data)


def code_version() -> str:
    from pipeline.controllers import table

    h = hashlib.sha256()
    for mod in (collocation, table, inspect.getmodule(validate_optimize),
                inspect.getmodule(code_version)):
        h.update(inspect.getsource(mod).encode())
    return h.hexdigest()[:16]


# --------------------------------------------------------------------------- the problem
def build_problem(raw: dict, quick: bool = False):
    """(built, cfg, problem, base, base spec, decision names, helpers) of a raw spec."""
    raw = copy.deepcopy(raw)
    if "optimize" not in raw:
        raise SpecError("optimize", "is required for dde optimize (the section describing the "
                        "optimal-control problem)")
    section = raw.pop("optimize")
    cfg = _opt(validate_optimize(section), quick)
    built = build(raw)
    exp = built.experiment
    fos = exp.fos
    if fos.kind != "ode" or fos.rhs is None:
        raise SpecError("formulation.method", "dde optimize needs an explicit ODE formulation",
                        fos.formulation, ["baumgarte", "lambda_dot", "differentiated",
                                          "yun_sarkar"])
    base_spec = base_section(exp.controller, built.resolved.get("controller"))
    context = {"model": exp.model, "fos": fos, "params": dict(exp.params)}
    base = controller_from_spec(base_spec, fos, "controller", context)
    inputs, setpoints = signal_names(fos, base)
    states = list(fos.state_names)
    for name in cfg.inputs:
        if name not in inputs + setpoints:
            raise SpecError(f"optimize.inputs.{name}", "not a model input nor a set-point "
                            "<coord>_desired of the controller's pd laws", name,
                            inputs + setpoints)
    obj = cfg.objective
    for name in (obj.effort if obj else {}):
        if name not in inputs and name not in cfg.inputs:
            raise SpecError(f"optimize.objective.effort.{name}", "neither a model input nor a "
                            "decision signal", name, inputs + list(cfg.inputs))
    for key, where in (("terminal", cfg.terminal), ("bounds", cfg.bounds)):
        for name in where:
            if name not in states:
                raise SpecError(f"optimize.{key}.{name}", "unknown state", name, states)
    if cfg.final_time is not None and cfg.final_time.free and not (obj and obj.time > 0) \
            and not (obj and (obj.effort or (obj.tracking and obj.tracking.weight > 0))):
        raise SpecError("optimize.objective", "a free final time needs an objective")

    # symbols: (t, x, c, t0, h, p); base parameters enter as their numbers
    base_values = base.parameters()
    t = ca.SX.sym("t")
    t0 = ca.SX.sym("t0")
    h = ca.SX.sym("h")
    signals = []
    for name, s in cfg.inputs.items():
        deg = 0 if s.shape == "constant" else s.degree
        signals.append(collocation.Signal(name, deg, s.lower, s.upper,
                                          bool(s.continuous and deg > 0)))
    nc = sum(s.degree + 1 for s in signals)
    c = ca.SX.sym("c", nc)
    exprs, i = {}, 0
    for s in signals:
        exprs[s.name] = polynomial(t, c[i:i + s.degree + 1], t0, h)
        i += s.degree + 1
    u = combined_inputs(base, fos, t, lambda n: base_values[n], exprs)
    xdot = ca.substitute(fos.rhs, fos.u, u)
    args = [t, fos.x, c, t0, h, fos.p]
    ode = ca.Function("ode", args, [xdot])
    u_fun = ca.Function("u", args, [u])

    running = 0 * t
    if obj is not None:
        for name, w in obj.effort.items():  # a model input (feedback included) or a
            sig = u[fos.input_names.index(name)] if name in fos.input_names else exprs[name]
            running = running + w * sig**2  # decision signal (a set-point) squared
        tr = obj.tracking
        if tr is not None and tr.weight > 0:
            ref = exp.controller.reference(t, fos, lambda n: exp.params[n])
            for key in (tr.x, tr.y, tr.theta):
                if key not in ref:
                    raise SpecError("optimize.objective.tracking", f"the controller has no "
                                    f"reference {key!r}", key, sorted(ref))
            for key in (tr.state_x, tr.state_y):
                if key not in states:
                    raise SpecError("optimize.objective.tracking", "unknown state", key, states)
            ex = fos.x[states.index(tr.state_x)] - ref[tr.x]
            ey = fos.x[states.index(tr.state_y)] - ref[tr.y]
            e_ct = -ex * ca.sin(ref[tr.theta]) + ey * ca.cos(ref[tr.theta])
            running = running + tr.weight * e_ct**2
    running_fun = ca.Function("L", args, [running])

    path_fun = lower = upper = None
    if cfg.residual_bound is not None:
        outs = fos.outputs()
        res = ca.vertcat(outs["holonomic"], outs["nonholonomic"])
        if res.numel():
            path_fun = ca.Function("residuals", args, [res])
            lower = np.full(res.numel(), -cfg.residual_bound)
            upper = np.full(res.numel(), cfg.residual_bound)

    terminal = target = None
    if cfg.terminal:
        X, T = ca.SX.sym("X", fos.nx), ca.SX.sym("T")
        idx = [states.index(n) for n in cfg.terminal]
        terminal = ca.Function("terminal", [X, T], [ca.vertcat(*[X[j] for j in idx])])
        target = np.array(list(cfg.terminal.values()), float)
    xl, xu = np.full(fos.nx, -np.inf), np.full(fos.nx, np.inf)
    for name, (lo, hi) in cfg.bounds.items():
        xl[states.index(name)], xu[states.index(name)] = lo, hi

    t_start, t_stop = window(cfg, exp.t_end)
    x0 = start_state(exp, t_start)
    start_join = end_join = None
    joined = [s for s in signals if s.continuous]
    if joined and (t_start > 0 or t_stop < exp.t_end):
        # continuous signals join the base law where the window hands over to it
        own = base_signals(base, fos, t, lambda n: base_values[n])
        gap = ca.vertcat(*[exprs[s.name] - own[s.name] for s in joined])
        if t_start > 0:
            start_join = ca.Function("start_join", args, [gap])
        if t_stop < exp.t_end:
            end_join = ca.Function("end_join", args, [gap])
    p_num = np.array([exp.params[n] for n in fos.parameter_names], float)
    ft = cfg.final_time
    problem = collocation.Problem(
        ode=ode, nx=fos.nx, signals=signals, x0=x0, p=p_num, t_final=t_stop,
        free_time=bool(ft and ft.free), t_bounds=(ft.lower, ft.upper) if ft else (0, np.inf),
        time_weight=obj.time if obj else 0.0, running=running_fun, path=path_fun,
        path_lower=lower, path_upper=upper, terminal=terminal, terminal_target=target,
        terminal_tol=cfg.terminal_tolerance, x_lower=xl, x_upper=xu, t_start=t_start,
        start_join=start_join, end_join=end_join, threads=evaluation_threads())
    helpers = {"u": u_fun, "running": running_fun, "states": states,
               "window": (t_start, t_stop), "windowed": t_start > 0 or t_stop < exp.t_end,
               "t_end": exp.t_end}
    return built, cfg, problem, base, base_spec, helpers


def evaluation_threads() -> int:
    """Threads for the NLP's function evaluations: the cores this process may use, or 1
    in a worker process (a sweep's pool or a Dask worker already keeps every core busy
    with one point each)."""
    import multiprocessing
    import os

    if multiprocessing.parent_process() is not None:
        return 1
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def window(cfg: OptimizeConfig, t_end: float) -> tuple[float, float]:
    """The optimized part [start, end] of the horizon [0, ``t_end``] (``optimize.window``;
    the whole horizon without it)."""
    w = cfg.window
    if w is None:
        return 0.0, float(t_end)
    stop = float(t_end) if w.end is None else float(w.end)
    if stop > t_end * (1 + 1e-12):
        raise SpecError("optimize.window.end", f"must be ≤ horizon.t_end ({t_end:g} s)", w.end)
    if not w.start < stop:
        raise SpecError("optimize.window.start", f"must be below the window's end ({stop:g} s)",
                        w.start)
    return float(w.start), stop


def start_state(exp, t_start: float) -> np.ndarray:
    """The state at ``t_start``: the initial state, or (t_start > 0) the end of a run of
    the spec's own controller over [0, t_start] (the law the replay applies there)."""
    import dataclasses

    from pipeline.simulate.run import initial_vector, simulate

    if t_start <= 0:
        return initial_vector(exp)[: exp.fos.nx]
    # a disturbance at t_start acts on the last sample, as on the replay's state there
    traj = simulate(dataclasses.replace(exp, t_end=float(t_start), disturbances=[
        d for d in exp.disturbances if d.t <= t_start]))
    if not traj.complete:
        raise SimulationFailure(f"the run to the window start t = {t_start:g} s failed",
                                dict(traj.failure or {}))
    return np.asarray(traj.state[-1, : exp.fos.nx], float)


def mesh_breaks(cfg: OptimizeConfig) -> np.ndarray:
    """Normalized mesh breaks 0 … 1: uniform (``intervals``) or piecewise (``mesh``)."""
    if not cfg.mesh:
        return np.linspace(0.0, 1.0, cfg.intervals + 1)
    out, start = [0.0], 0.0
    for end, n in cfg.mesh:
        out += list(np.linspace(start, end, n + 1)[1:])
        start = end
    return np.array(out)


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


def _constant(value: float):
    return lambda t: np.full(len(np.atleast_1d(t)), float(value))


def _guess(built, cfg: OptimizeConfig):
    """(state guess, signal guesses) from a run of the spec's own controller, or None."""
    if cfg.guess == "initial":
        return None, {n: _constant(s.initial) for n, s in cfg.inputs.items()
                      if s.initial is not None}
    if isinstance(cfg.guess, dict):  # a finished run (e.g. the replay of another optimum)
        from pipeline.io.hdf5 import read_trajectory

        file = Path(cfg.guess["run"]) / "trajectory.h5"
        if not file.is_file():
            raise SpecError("optimize.guess.run", "no trajectory.h5 there (run or optimize "
                            "that spec first)", cfg.guess["run"])
        traj, _ = read_trajectory(file)
        if traj.state_names != list(built.experiment.fos.state_names):
            raise SpecError("optimize.guess.run", "the run's states are not this model's",
                            cfg.guess["run"], list(built.experiment.fos.state_names))
    else:
        from pipeline.simulate.run import simulate

        traj = simulate(built.experiment)
        if not traj.complete:
            raise SimulationFailure(f"the guess run of {built.spec.name} failed",
                                    dict(traj.failure or {}))
    tt = traj.t

    def gx(t):
        t = np.atleast_1d(t)
        return np.stack([np.interp(t, tt, traj.state[:, j]) for j in range(traj.state.shape[1])],
                        axis=1)

    gw = {}
    for name, s in cfg.inputs.items():
        if s.initial is not None:
            gw[name] = _constant(s.initial)
            continue
        try:
            series = traj.column(name)
        except KeyError:
            continue
        gw[name] = (lambda y: (lambda t: np.interp(np.atleast_1d(t), tt, y)))(series)
    return gx, gw


# --------------------------------------------------------------------------- outputs
def _write_h5(path: Path, sol: collocation.Solution, problem, cfg, helpers, built,
              info: dict) -> None:
    import h5py

    with h5py.File(path, "w") as f:
        for k in ("status", "success", "iterations", "objective", "constraint_violation",
                  "t_final", "scheme", "degree"):
            f.attrs[k] = getattr(sol, k)
        f.attrs["complete"] = bool(sol.success)
        f.attrs["intervals"] = len(sol.breaks) - 1
        f.attrs["spec"] = json.dumps(built.resolved, default=str)
        f.attrs["optimize"] = json.dumps(cfg.model_dump(), default=str)
        for k, v in sol.stats.items():
            f.attrs[k] = v
        for k, v in info.items():
            if isinstance(v, (int, float, str, bool)):
                f.attrs[k] = v
            elif isinstance(v, list):  # the bisection's probes and bracket
                f.attrs[k] = json.dumps(v)
        m = f.create_group("mesh")
        m["t"] = sol.breaks
        m["state"] = sol.states
        m["state"].attrs["names"] = json.dumps(helpers["states"])
        cg = f.create_group("collocation")
        cg["t"] = sol.coll_times
        cg["state"] = sol.coll_states
        d = f.create_group("decisions")
        for name, coef in sol.coefficients.items():
            d[name] = coef
            d[name].attrs["meaning"] = "coefficients c_j of sum c_j s^j, s = (t - t0)/h"
        # samples: every collocation time, with the signals and the model inputs there
        tk = sol.coll_times.ravel()
        s = f.create_group("samples")
        s["t"] = tk
        for name in sol.coefficients:
            s[name] = sol.signal(name, tk)
        s["state"] = sol.coll_states.reshape(-1, problem.nx)


def _replay_spec(raw: dict, name: str, table: Path, digest: str, base_spec: dict,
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


def _replay_check(raw: dict, name: str, base_spec: dict, cfg: OptimizeConfig,
                  windowed: bool, scratch: Path):
    """A function: optimum → its replay's :class:`ReplayCheck` (CVODES, as ``dde run``
    integrates it; nothing written but a scratch table), for the correction."""
    from pipeline.simulate.run import simulate

    def check(sol: collocation.Solution) -> ReplayCheck:
        table = scratch / "correction-inputs.csv"
        digest = write_table(table, sol.breaks, sol.coefficients)
        spec = _replay_spec(raw, name, table, digest, base_spec, sol.t_final, windowed)
        traj = simulate(build(spec).experiment)
        if not traj.complete:
            raise SimulationFailure(f"the replay of {name}'s optimum failed during the "
                                    "correction", dict(traj.failure or {}))
        t0, t1 = float(sol.breaks[0]), float(sol.breaks[-1])
        end = _replay_end(traj, sol, windowed)
        span = traj.state[(traj.t >= t0 - 1e-9) & (traj.t <= t1 + 1e-9), :len(sol.states[0])]
        return ReplayCheck(np.array([end[traj.state_names.index(n)] for n in cfg.terminal]),
                           span.min(axis=0), span.max(axis=0))

    return check


def _replay_end(traj, sol: collocation.Solution, windowed: bool) -> np.ndarray:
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


def _verify(sol, problem, cfg, traj, windowed: bool = False) -> dict:
    """The replay (CVODES) against the optimizer: terminal states, objective. With a
    window, at the window's end (and the terminal targets once more at the horizon's
    end: ``replay_horizon_terminal_error_max``), the effort over the window."""
    out: dict[str, Any] = {}
    names = traj.state_names
    t_stop = float(sol.breaks[-1])
    end_state = _replay_end(traj, sol, windowed)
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
    from scipy.integrate import simpson

    obj = cfg.objective
    m = (traj.t >= sol.breaks[0] - 1e-9) & (traj.t <= t_stop + 1e-9)
    if obj is not None and obj.effort:
        effort = sum(w * simpson(traj.column(n)[m] ** 2, x=traj.t[m])
                     for n, w in obj.effort.items())
        out["replay_effort"] = float(effort)
    tr = obj.tracking if obj is not None else None
    if tr is not None and tr.weight > 0 and all(k in traj.reference for k in (tr.x, tr.y,
                                                                            tr.theta)):
        # the reference the replay recorded (the table's base law: pd set-points)
        th = traj.column(tr.theta)
        e = (-(traj.column(tr.state_x) - traj.column(tr.x)) * np.sin(th)
             + (traj.column(tr.state_y) - traj.column(tr.y)) * np.cos(th))
        out["replay_tracking"] = float(tr.weight * simpson(e[m] ** 2, x=traj.t[m]))
    return out


def problem_key(spec_hash: str, section: Any, quick: bool = False) -> str:
    """The identity of an optimization: the spec_hash of the experiment (without the
    ``optimize:`` section), the section as written, QUICK mode and this code's version.
    It names ``results/<name>+<key[:8]>/`` for ``dde optimize -s ...`` and the
    ``runs/<key>/`` folder of a sweep point (docs/output-format.md, "Run identity")."""
    return hashlib.sha256(json.dumps([spec_hash, section, bool(quick), code_version()],
                                     sort_keys=True, default=str).encode()).hexdigest()[:16]


def optimize_spec(raw: dict, out: str | Path | None = None, force: bool = False,
                  quick: bool = False, results_root: Path = RESULTS_ROOT,
                  replay: bool = True, variant: bool = False,
                  rerun: bool | None = None) -> OptimizeResult:
    """Solve the ``optimize:`` problem of ``raw`` and replay it; see the module docstring.

    ``variant``: the spec was changed by ``-s`` overrides, so without ``out`` the result
    goes to ``<results>/<name>+<first 8 hex digits of its key>/`` (as ``dde run`` does,
    :func:`pipeline.run.single.output_folder`) and the canonical ``<results>/<name>/``
    that the figures read is never touched. ``rerun``: whether the replay writes
    recording.rrd (default: the spec's ``outputs.rerun``)."""
    from pipeline.run.single import output_folder, run_built

    t_start = time.perf_counter()
    built, cfg, problem, base, base_spec, helpers = build_problem(raw, quick)
    name = built.spec.name
    key = problem_key(built.spec_hash, raw.get("optimize"), quick)
    folder = output_folder(name, out, Path(results_root),
                           key if variant and out is None else None)
    marker = folder / "optimize.json"
    if not force and marker.is_file():
        try:
            old = json.loads(marker.read_text())
        except ValueError:
            old = {}
        if old.get("hash") == key and old.get("complete"):
            return OptimizeResult(name, folder, True, old)
    if folder.exists() and not (folder / "optimize.json").is_file() \
            and not (folder / "optimization.h5").is_file() and any(folder.iterdir()):
        raise SpecError("out", "is a folder that dde optimize did not write", str(folder))
    ft = cfg.final_time
    bisection = ft is not None and ft.free and ft.search == "bisection"
    if bisection and not ft.lower < problem.t_final:
        raise SpecError("optimize.final_time.lower", "must be below horizon.t_end (the "
                        "first, feasible, time of the bisection)", ft.lower)
    gx, gw = _guess(built, cfg)
    mesh = mesh_breaks(cfg)
    ipopt = {"max_iter": 500, "tol": 1e-8, **cfg.ipopt}
    t_solve = time.perf_counter()
    search: list[dict] = []
    if bisection:
        sol, search = bisect_final_time(problem, mesh, cfg, gx, gw, ipopt)
    else:
        sol = collocation.solve(problem, mesh, cfg.degree, cfg.scheme, gx, gw, ipopt)
    tmp = folder.parent / f".{folder.name}.optimizing"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    correction: list[dict] = []
    if cfg.correction is not None and sol.success and replay:
        check = _replay_check(raw, name, base_spec, cfg, helpers["windowed"], tmp)
        sol, correction = correct_by_replay(problem, mesh, cfg.degree, cfg.scheme, sol, check,
                                            cfg.correction.tolerance, cfg.correction.rounds,
                                            ipopt)
        (tmp / "correction-inputs.csv").unlink(missing_ok=True)
    solve_s = time.perf_counter() - t_solve
    info: dict[str, Any] = {"hash": key, "name": name, "status": sol.status,
                            "success": sol.success, "complete": bool(sol.success),
                            "iterations": sol.iterations, "objective": sol.objective,
                            "constraint_violation": sol.constraint_violation,
                            "t_final": sol.t_final, "solve_s": solve_s,
                            "threads": problem.threads,
                            "n_variables": sol.stats["n_variables"]}
    if helpers["windowed"]:
        info["window_start"], info["window_end"] = helpers["window"]
    if search:
        info["bisection"] = search
        info["bisection_bracket"] = [max([p["t_final"] for p in search if not p["success"]],
                                         default=cfg.final_time.lower), sol.t_final]
        info["iterations_total"] = sum(p["iterations"] for p in search)
    if correction:
        info["correction"] = correction
        info["correction_target"] = next(r["target"] for r in correction if r["chosen"])
        info["iterations_total"] = info.get("iterations_total", correction[0]["iterations"]) \
            + sum(r["iterations"] for r in correction[1:])
    table = folder / "inputs.csv"
    digest = write_table(tmp / "inputs.csv", sol.breaks, sol.coefficients)
    replay_raw = _replay_spec(raw, name, table, digest, base_spec, sol.t_final,
                              helpers["windowed"])
    import yaml

    (tmp / "replay.yaml").write_text(yaml.safe_dump(replay_raw, sort_keys=False))
    _write_h5(tmp / "optimization.h5", sol, problem, cfg, helpers, built, info)
    if folder.exists():
        shutil.rmtree(folder)
    tmp.rename(folder)
    if not sol.success:
        info["wall_s"] = time.perf_counter() - t_start
        marker.write_text(json.dumps(info, indent=1, default=str))
        raise SimulationFailure(
            f"optimization of {name} failed: IPOPT status {sol.status}",
            {"status": sol.status, "iterations": sol.iterations,
             "objective": sol.objective, "constraint_violation": sol.constraint_violation},
            partial=folder)
    if replay:
        res = run_built(build(replay_raw), folder / "replay", force=True, rerun=rerun)
        info.update(_verify(sol, problem, cfg, res.trajectory, helpers["windowed"]))
        import h5py

        with h5py.File(folder / "optimization.h5", "a") as f:
            for k, v in info.items():
                if k.startswith("replay") or k.startswith("optimizer"):
                    f.attrs[k] = v
    info["wall_s"] = time.perf_counter() - t_start
    marker.write_text(json.dumps(info, indent=1, default=str))
    return OptimizeResult(name, folder, False, info)


def is_optimization(path: str | Path) -> bool:
    """A spec file with an ``optimize:`` section (run by dde optimize, not dde run)."""
    from pipeline.spec import load_spec

    try:
        return "optimize" in load_spec(path)
    except SpecError:
        return False


def run_optimization(path: str | Path, quick: bool = False,
                     results_root: Path = RESULTS_ROOT) -> tuple[str, str, str]:
    """(path, status, message) for ``dde reproduce``: ran / skipped / failed."""
    from pipeline.spec import load_spec

    try:
        res = optimize_spec(load_spec(path), quick=quick, results_root=results_root)
    except (SpecError, SimulationFailure) as exc:
        return str(path), "failed", str(exc)
    except Exception as exc:  # noqa: BLE001 - reported, never a traceback
        return str(path), "failed", f"{type(exc).__name__}: {exc}"
    return str(path), "skipped" if res.skipped else "ran", str(res.folder)

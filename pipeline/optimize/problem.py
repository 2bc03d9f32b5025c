"""The optimal-control problem of a spec (the optimization kind, docs/optimize.md).

The experiment is assembled as ``dde run`` does (derive, formulate, plan the
controller); the optimal-control problem is the formulated first-order system of the
model (λ states included for ``lambda_dot``) with the spec's controller as *base*:
decision signals replace model inputs (``tau_d``, open loop) or set-points of its PD laws
(``d_desired``: 5.18 around an optimized d_d(t)). A planned PD controller
(``sfeir_dubins``) is replayed as the ``pd`` law it planned.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from dde.control import collocation
from dde.controllers.base import controller_from_spec
from dde.controllers.pd import PDController
from dde.controllers.table import base_signals, combined_inputs, signal_names
from dde.errors import SimulationFailure, SpecError
from dde.run.assemble import Built
from dde.spec.optimize import OptimizeConfig


# --------------------------------------------------------------------------- the base law
def base_section(controller, resolved: dict | None) -> dict | None:
    """The replayable (unplanned) controller section of the spec's controller: a PD
    law (planned or not) as ``pd``; other unplanned types as written."""
    from dde.planners import PLANNERS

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



def local_polynomial(t, coef, t0, h):
    """Σ_j coef_j s^j, s = (t − t0)/h: the ``table`` controller's interpolant on its
    interval, without its clip of s to [0, 1]. The collocation points lie in [0, 1], and
    the clip's derivative at s = 1 (CasADi's fmin at a tie: 1/2) would halve the
    set-point rate a pd law feeds forward at Radau's last point of every interval."""
    s = (t - t0) / h
    out = 0 * t
    for j in range(coef.numel()):
        out = out + coef[j] * s**j
    return out


# --------------------------------------------------------------------------- the problem
@dataclass
class Formulated:
    """The optimal-control problem of a spec: the collocation :class:`Problem`, the base
    law (a controller) and its replayable section, and what the outputs need
    (``helpers``: the input and running-cost functions, state names, the window)."""

    problem: collocation.Problem
    base: Any
    base_spec: dict
    helpers: dict


def build_problem(built: Built, cfg: OptimizeConfig) -> Formulated:
    """The problem of the experiment ``built`` (assembled here: derive, formulate, design)
    and its validated ``optimize:`` section ``cfg``; every name the section uses is
    checked against the model (SpecError naming the field)."""
    exp = built.experiment
    fos = exp.fos
    implicit = cfg.transcription == "implicit"
    if implicit and fos.dae is None:
        raise SpecError("optimize.transcription", "the formulation has no mass-matrix form "
                        "to collocate implicitly", fos.formulation, ["explicit"])
    if not implicit and (fos.kind != "ode" or fos.rhs is None):
        raise SpecError("formulation.method", "the explicit transcription needs an ODE "
                        "formulation (the implicit one collocates every formulation)",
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
    for name in (obj.rate if obj else {}):
        if name not in cfg.inputs:
            raise SpecError(f"optimize.objective.rate.{name}", "not a decision signal", name,
                            list(cfg.inputs))
    for key, where in (("terminal", cfg.terminal), ("bounds", cfg.bounds)):
        for name in where:
            if name not in states:
                raise SpecError(f"optimize.{key}.{name}", "unknown state", name, states)
    if cfg.final_time is not None and cfg.final_time.free and not (obj and obj.time > 0) \
            and not (obj and (obj.effort or obj.rate
                              or (obj.tracking and obj.tracking.weight > 0))):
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
                                          bool(s.continuous and deg > 0), int(s.smooth)))
    nc = sum(s.degree + 1 for s in signals)
    c = ca.SX.sym("c", nc)
    exprs, i = {}, 0
    for s in signals:
        exprs[s.name] = local_polynomial(t, c[i:i + s.degree + 1], t0, h)
        i += s.degree + 1
    u = combined_inputs(base, fos, t, lambda n: base_values[n], exprs)
    args = [t, fos.x, c, t0, h, fos.p]
    ode = ca.Function("ode", args, [ca.substitute(fos.rhs, fos.u, u)])
    u_fun = ca.Function("u", args, [u])
    dae = z_guess = None
    nz = 0
    if implicit:  # the mass-matrix form: no linear solve in any row (docs/optimize.md)
        d = fos.dae
        nz = d.nz
        dae = ca.Function("dae", [t, fos.x, d.xdot, d.z, c, t0, h, fos.p],
                          [ca.substitute(d.residual, fos.u, u)])
        if nz:
            z_guess = ca.Function("z_guess", args, [ca.substitute(d.z_value, fos.u, u)])

    running = 0 * t
    if obj is not None:
        for name, w in obj.effort.items():  # a model input (feedback included) or a
            sig = u[fos.input_names.index(name)] if name in fos.input_names else exprs[name]
            running = running + w * sig**2  # decision signal (a set-point) squared
        for name, w in obj.rate.items():  # a decision signal's rate squared
            running = running + w * ca.jacobian(exprs[name], t)**2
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
    bounds = (xl.copy(), xu.copy())  # what the replay is held to
    for name, margin in cfg.back_off.items():  # the NLP's margin inside them
        xl[states.index(name)] += margin
        xu[states.index(name)] -= margin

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
        start_join=start_join, end_join=end_join, threads=evaluation_threads(), dae=dae,
        nz=nz, z_guess=z_guess, transcription=cfg.transcription)
    helpers = {"u": u_fun, "running": running_fun, "states": states,
               "inputs": list(fos.input_names),
               "window": (t_start, t_stop), "windowed": t_start > 0 or t_stop < exp.t_end,
               "t_end": exp.t_end, "bounds": bounds}
    return Formulated(problem, base, base_spec, helpers)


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

    from dde.simulate.run import initial_vector, simulate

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


def _constant(value: float):
    return lambda t: np.full(len(np.atleast_1d(t)), float(value))


@dataclass
class Guess:
    """The NLP's initial point: state and signal guesses (``gx``, ``gw``), or a previous
    optimum (``solution``, from ``guess: {optimum: <folder>}``); ``source`` says which."""

    gx: Any = None
    gw: dict | None = None
    solution: collocation.Solution | None = None
    source: str = ""

    def __iter__(self):  # (gx, gw), as guess() returned before
        return iter((self.gx, self.gw))


def read_optimum(folder: str | Path, problem: collocation.Problem) -> collocation.Solution:
    """The optimum in ``folder/optimization.h5`` (mesh, collocation states, decisions,
    algebraic variables) as a Solution to warm-start from; SpecError when there is none
    or its states are not this problem's."""
    import h5py

    file = Path(folder) / "optimization.h5"
    try:
        with h5py.File(file, "r") as f:
            if not bool(f.attrs.get("complete", False)) and not bool(f.attrs.get("success")):
                raise SpecError("optimize.guess.optimum", "that optimization did not succeed",
                                str(folder))
            names = json.loads(f["mesh/state"].attrs["names"])
            breaks, states = f["mesh/t"][:], f["mesh/state"][:]
            coll_t, coll = f["collocation/t"][:], f["collocation/state"][:]
            coef = {n: f[f"decisions/{n}"][:] for n in f["decisions"]}
            alg = f["collocation/algebraic"][:] if "collocation/algebraic" in f else None
            groups = f["mesh/groups"][:] if "mesh/groups" in f else None
            duals = None
            if "duals" in f:  # IPOPT's multipliers, for a warm start of the same NLP
                duals = {"lam_g": f["duals/lam_g"][:], "lam_x": f["duals/lam_x"][:],
                         "layout": _tuples(json.loads(f["duals"].attrs["layout"]))}
            scheme, degree = str(f.attrs["scheme"]), int(f.attrs["degree"])
            t_final = float(f.attrs["t_final"])
    except (KeyError, TypeError, ValueError) as exc:  # an HDF5 file, not an optimum's
        raise SpecError("optimize.guess.optimum", f"not an optimization.h5 of dde "
                        f"({' '.join(str(exc).split())[:300]})", str(folder)) from None
    except OSError:
        raise SpecError("optimize.guess.optimum", "no optimization.h5 there (optimize that "
                        "spec first)", str(folder)) from None
    if states.shape[1] != problem.nx or set(coef) != {s.name for s in problem.signals}:
        raise SpecError("optimize.guess.optimum", "that optimum's states or signals are not "
                        "this problem's", str(folder), names)
    return collocation.Solution(scheme, degree, breaks, states, coll_t, coll, coef, t_final,
                                float("nan"), "guess", True, 0, 0.0, algebraic=alg,
                                groups=groups, duals=duals)


def _tuples(v):
    """JSON lists back into the tuples of a layout key."""
    return tuple(_tuples(x) for x in v) if isinstance(v, list) else v


def guess(built: Built, cfg: OptimizeConfig, problem: collocation.Problem | None = None
          ) -> Guess:
    """The initial point: a run of the spec's own controller (over the optimized span), the
    initial state held, a finished run's states, or a previous optimum (``{optimum:
    <folder>}``; without one there, the controller's run, and ``source`` says so)."""
    if cfg.guess == "initial":
        return Guess(None, {n: _constant(s.initial) for n, s in cfg.inputs.items()
                            if s.initial is not None}, source="initial")
    source = "controller"
    if isinstance(cfg.guess, dict) and "optimum" in cfg.guess:
        from dde.optimize.checks import check_guess_optimum  # confined and checked

        folder = cfg.guess["optimum"]
        if check_guess_optimum(folder) is not None and problem is not None:
            sol = read_optimum(folder, problem)
            return Guess(*collocation.warm_start(sol), solution=sol, source=f"optimum {folder}")
        source = f"controller (no optimum at {folder})"
    if isinstance(cfg.guess, dict) and "run" in cfg.guess:  # a finished run (a replay)
        from dde.io.hdf5 import read_trajectory
        from dde.optimize.checks import check_guess_run  # issue 31: confined and checked

        file = check_guess_run(cfg.guess["run"], list(built.experiment.fos.state_names),
                               built.base_dir)
        traj, _ = read_trajectory(file)
        if traj.state_names != list(built.experiment.fos.state_names):
            raise SpecError("optimize.guess.run", "the run's states are not this model's",
                            cfg.guess["run"], list(built.experiment.fos.state_names))
        source = f"run {cfg.guess['run']}"
    else:
        import dataclasses

        from dde.simulate.run import simulate

        exp = built.experiment
        t_stop = window(cfg, exp.t_end)[1]  # the run need not go beyond the window
        traj = simulate(dataclasses.replace(exp, t_end=t_stop) if t_stop < exp.t_end
                        else exp)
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
    return Guess(gx, gw, source=source)

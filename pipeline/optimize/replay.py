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
        t0, t1 = float(sol.breaks[0]), float(sol.breaks[-1])
        end = replay_end(traj, sol, windowed)
        span = traj.state[(traj.t >= t0 - 1e-9) & (traj.t <= t1 + 1e-9), :len(sol.states[0])]
        return ReplayCheck(np.array([end[traj.state_names.index(n)] for n in cfg.terminal]),
                           span.min(axis=0), span.max(axis=0))

    return check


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


def verify(sol, problem, cfg, traj, windowed: bool = False) -> dict:
    """The replay (CVODES) against the optimizer: terminal states, objective. With a
    window, at the window's end (and the terminal targets once more at the horizon's
    end: ``replay_horizon_terminal_error_max``), the effort over the window."""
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



"""The optimization's own files: ``optimization.h5`` (IPOPT's statistics as root
attributes, the mesh and collocation states, the decisions, the replay's checks) and the
summary row of the result (docs/optimize.md, "Outputs")."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from dde.control import collocation

# the optimizer's statistics in the summary row (and a sweep's table), by their names there
OPTIMIZER_COLUMNS = {"status": "ipopt_status", "success": "ipopt_success",
                     "iterations": "ipopt_iterations", "objective": "objective",
                     "constraint_violation": "constraint_violation", "t_final": "t_final",
                     "solve_s": "solve_s", "n_variables": "n_variables"}


def summary_row(name: str, key: str, info: dict, replay_row: dict | None) -> dict:
    """The result's summary row: the replay's row (its metrics, final state, ...) with
    the optimizer's statistics (:data:`OPTIMIZER_COLUMNS`) and the verification numbers
    (``replay_*``, ``optimizer_*``); ``spec_hash`` is the optimization's key."""
    row: dict[str, Any] = dict(replay_row or {"name": name})
    for k, col in OPTIMIZER_COLUMNS.items():
        if k in info:
            row[col] = info[k]
    for k, v in info.items():
        if k.startswith(("replay_", "optimizer_")):
            row[k] = v
    row["spec_hash"] = key
    return row


def write_h5(path: Path, sol: collocation.Solution, problem, cfg, helpers, built,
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
        if sol.algebraic is not None and sol.algebraic.size:  # z at the collocation points
            cg["algebraic"] = sol.algebraic
        if sol.groups is not None:  # the signal polynomial of each interval (refined mesh)
            m["groups"] = sol.groups
        if sol.duals is not None:  # IPOPT's multipliers: a warm start of the same NLP
            dg = f.create_group("duals")
            dg["lam_g"] = sol.duals["lam_g"]
            dg["lam_x"] = sol.duals["lam_x"]
            dg.attrs["layout"] = json.dumps(sol.duals["layout"])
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




def update_h5(path: Path, info: dict) -> None:
    """The replay's checks (``replay_*``, ``optimizer_*``) as root attributes."""
    import h5py

    with h5py.File(path, "a") as f:
        for k, v in info.items():
            if k.startswith(("replay", "optimizer")) and v is not None:
                f.attrs[k] = v

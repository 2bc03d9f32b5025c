"""``make bench``: dde's compiled pipeline against plain numpy/scipy, in one process.

For each Chapter 2–4 system: build time (derivation + formulation + closed loop),
cost of one RHS evaluation inside the integrator (CVODES' own timer), and
integration wall time (inside the integrators; ``simulate_s`` adds the
evaluation of inputs, multipliers, residuals and energy on the output grid),
each beside a hand-written numpy RHS integrated by
scipy's solve_ivp (LSODA, the stiff/non-stiff switcher) at the same tolerance.
Ratios > 1 mean dde is faster. Millisecond timings on a shared machine scatter by
20-50 %: every timing is the best of ``REPEAT`` runs, for dde and scipy alike.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from dde.bench import baselines as base
from dde.run.assemble import build
from dde.simulate import simulate

CASES = {
    "pendulum": (
        {"name": "bench-pendulum", "model": {"name": "pendulum"},
         "formulation": {"method": "baumgarte", "alpha": 5.0, "beta": 5.0},
         "initial": {"q": {"x": float(np.sin(0.3)), "y": float(-np.cos(0.3))}},
         "horizon": {"t_end": 100.0, "dt": 0.01}},
        base.pendulum_rhs(), [np.sin(0.3), -np.cos(0.3), 0.0, 0.0],
    ),
    "rolling_disk": (
        {"name": "bench-disk", "model": {"name": "rolling_disk"},
         "formulation": {"method": "baumgarte", "gamma": 5.0},
         "initial": {"qdot": {"x": 2.0, "theta": 0.4, "phi": 2.0}},
         "horizon": {"t_end": 100.0, "dt": 0.01}},
        base.rolling_disk_rhs(), [0, 0, 0, 0, 2.0, 0, 0.4, 2.0],
    ),
    "flexible_wheel_2d": (
        {"name": "bench-wheel", "model": {"name": "flexible_wheel_2d"},
         "terrain": {"type": "flat"},
         "formulation": {"method": "baumgarte", "gamma": 1.0},
         "controller": {"type": "pd", "laws": {"tau_theta": {
             "coordinate": "theta", "kp": 100.0, "kd": 10.0,
             "desired": {"type": "ramp", "slope": 0.5}}}},
         "horizon": {"t_end": 20.0, "dt": 0.01}},
        base.wheel2d_flat_rhs(), [0, 0, 1.0 - 9.81 / 100.0, 0, 0, 0],
    ),
}
RTOL, ATOL = 1e-8, 1e-10
REPEAT = 5


def best_of(fn, repeat: int = REPEAT):
    """(smallest wall time, last result) of ``repeat`` calls of fn."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def bench_case(name: str, spec: dict, rhs, x0, method: str = "cvodes_bdf") -> dict:
    # the compiled tier (what the RHS ratio is about): built before timing, never timed
    spec = {**spec, "solver": {"method": method, "rtol": RTOL, "atol": ATOL,
                               "compile": "always"}}
    from dde.run import assemble as build_mod

    build_mod._SYSTEMS.clear()
    build_mod._LOOPS.clear()
    t0 = time.perf_counter()
    b = build(spec)
    b.experiment.loop.function("rhs")
    t_build = time.perf_counter() - t0
    simulate(b.experiment)  # warm (integrator construction cached)
    runs = [simulate(b.experiment) for _ in range(REPEAT)]
    tr = min(runs, key=lambda r: r.stats["integrate_s"])
    t_dde = tr.stats["integrate_s"]
    integ = [v for k, v in b.experiment.loop._cache.items() if k[0] == "casadi"][-1]
    st = integ.stats()
    us_rhs = 1e6 * st["t_wall_daeF"] / max(st["n_call_daeF"], 1)
    grid = b.experiment.grid()
    t_np, sol = best_of(lambda: solve_ivp(rhs, (0, grid[-1]), np.asarray(x0, float),
                                          method="LSODA", t_eval=grid, rtol=RTOL, atol=ATOL))
    n_eval = 2000
    x = np.asarray(x0, float)
    t0 = time.perf_counter()
    for _ in range(n_eval):
        rhs(0.0, x)
    us_np = 1e6 * (time.perf_counter() - t0) / n_eval
    err = float(np.max(np.abs(sol.y.T[:, : len(x0)] - tr.state[:, : len(x0)])))
    return {"system": name, "method": method, "build_s": t_build, "rhs_us": us_rhs,
            "numpy_rhs_us": us_np,
            "rhs_ratio": us_np / us_rhs, "integrate_s": t_dde, "scipy_s": t_np,
            "integrate_ratio": t_np / t_dde, "simulate_s": tr.stats["wall_s"],
            "nfev": tr.stats["nfev"], "scipy_nfev": sol.nfev,
            "max_state_diff": err}


# Vehicle models: the baseline is scipy's LSODA calling the same model's right-hand side
# from Python at every evaluation (numpy in/out), i.e. what a sympy-lambdify + scipy
# pipeline does; hand-writing these equations in numpy is what dde exists to avoid.
VEHICLES = {
    "simplified_3d (20 s line, TVLQR)": ("experiments/fig-5.14-simplified3d-line.yaml",
                                         ["horizon.t_end=20"]),
    "rough_terrain_vehicle (50 s bump)": ("experiments/fig-5.13-rough-bump-uncorrected.yaml",
                                          []),
}


def cold_run(path: str, overrides: list[str]) -> float:
    """Wall time of a whole ``dde run`` in a new process with an empty compile cache:
    interpreter start, imports, model derivation, controller design, integration and
    every output file (HDF5, tables, rerun recording)."""
    import os
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "DDE_CACHE_DIR": f"{tmp}/cache"}
        cmd = [sys.executable, "-m", "dde.cli.main", "run", path, "--out", f"{tmp}/out"]
        for o in overrides:
            cmd += ["--set", o]
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, check=True, capture_output=True)
        return time.perf_counter() - t0


def bench_vehicle(name: str, path: str, overrides: list[str]) -> dict:
    import casadi as ca

    from dde.spec import load_spec

    t0 = time.perf_counter()
    b = build(load_spec(path, overrides))
    t_build = time.perf_counter() - t0
    exp = b.experiment
    simulate(exp)
    tr = min((simulate(exp) for _ in range(3)), key=lambda r: r.stats["integrate_s"])
    f = exp.loop.function("rhs")
    jac = exp.loop.function("jac")
    p = ca.DM(exp.param_vector())
    nx = exp.fos.nx
    x0 = np.concatenate([tr.state[0], [0.0, 0.0]])

    def rhs(t, x):
        return np.asarray(f(t, x, p)).ravel()

    def jacobian(t, x):
        return np.asarray(jac(t, x, p))

    grid = exp.grid()
    t_np, sol = best_of(lambda: solve_ivp(rhs, (0, grid[-1]), x0, method="LSODA", t_eval=grid,
                                          jac=jacobian, rtol=exp.solver.rtol,
                                          atol=exp.solver.atol), repeat=2)
    err = float(np.max(np.abs(sol.y.T[:, :nx] - tr.state))) if sol.success else float("nan")
    return {"system": name, "build_s": t_build, "integrate_s": tr.stats["integrate_s"],
            "simulate_s": tr.stats["wall_s"], "nfev": tr.stats["nfev"],
            "njev": tr.stats.get("njev", 0), "scipy_callback_s": t_np,
            "integrate_ratio": t_np / tr.stats["integrate_s"], "scipy_nfev": sol.nfev,
            "cold_dde_run_s": cold_run(path, overrides),
            "max_state_diff": err}


def main() -> int:
    import pandas as pd

    from dde.io.summary import to_markdown

    rows = [bench_case(n, *c, method=m) for n, c in CASES.items()
            for m in ("cvodes_bdf", "cvodes_adams")]
    df = pd.DataFrame(rows)
    print(to_markdown(df))
    print(f"\nRHS < 2 µs: {'met' if (df.rhs_us < 2.0).all() else 'NOT met'} "
          f"(largest {df.rhs_us.max():.2f} µs)")
    for method, part in df.groupby("method"):
        low = part.loc[part.integrate_ratio.idxmin()]
        print(f"integration ≥ 10x scipy LSODA with {method}: "
              f"{'met' if (part.integrate_ratio >= 10).all() else 'NOT met'} "
              f"(lowest {low.integrate_ratio:.1f}x, {low.system})")
    print()
    dv = pd.DataFrame([bench_vehicle(n, *c) for n, c in VEHICLES.items()])
    print(to_markdown(dv))
    print("\ntargets: simplified_3d 20 s ≤ 0.05 s, rough terrain 50 s ≤ 1 s of integration "
          "and ≤ 4 s for a cold dde run (new process, empty compile cache)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Integrators chosen by name: SUNDIALS through CasADi (CVODES BDF/Adams, IDAS),
SUNDIALS IDA for fully implicit DAEs (scikit-sundae), and scipy's solve_ivp.

Every integrator integrates one segment over an output grid and returns the
states on that grid plus solver statistics. CasADi's integrators run the
compiled right-hand side in C with no Python callback per step.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from pipeline.errors import SimulationFailure
from pipeline.simulate.closed_loop import ClosedLoop

CASADI_METHODS = {"cvodes_bdf": ("cvodes", "bdf"), "cvodes_adams": ("cvodes", "adams"),
                  "idas": ("idas", None)}
SCIPY_METHODS = {"rk45": "RK45", "dop853": "DOP853", "radau": "Radau", "lsoda": "LSODA",
                 "bdf": "BDF"}
SOLVERS = sorted([*CASADI_METHODS, *SCIPY_METHODS])
SOLVER_DOCS = {
    "cvodes_bdf": "SUNDIALS CVODES, variable-order BDF (stiff), compiled RHS and Jacobian",
    "cvodes_adams": "SUNDIALS CVODES, Adams–Moulton (non-stiff), compiled RHS",
    "idas": "SUNDIALS IDAS (BDF); the implicit index-1 DAE of the gear formulation",
    "rk45": "scipy solve_ivp RK45 (Dormand–Prince 5(4))",
    "dop853": "scipy solve_ivp DOP853 (8th order)",
    "radau": "scipy solve_ivp Radau IIA (5th order implicit), compiled Jacobian",
    "lsoda": "scipy solve_ivp LSODA (auto stiff/non-stiff)",
    "bdf": "scipy solve_ivp BDF, compiled Jacobian",
}


@dataclass
class SolverOptions:
    method: str = "cvodes_bdf"
    rtol: float = 1e-8
    atol: float = 1e-10
    max_step: float = 0.0  # 0: unbounded
    max_num_steps: int = 1_000_000
    compile: str = "auto"  # auto | always | never: gcc-compiled RHS and Jacobian (cached)


def _merge_stats(total: dict, new: dict) -> None:
    for k, v in new.items():
        total[k] = total.get(k, 0) + v


def integrate_segment(
    loop: ClosedLoop, x0: np.ndarray, grid: np.ndarray, p: np.ndarray, opts: SolverOptions
) -> tuple[np.ndarray, dict]:
    """States on ``grid`` (grid[0] is the initial time), shape (len(grid), nx)."""
    if len(grid) < 2:
        return np.asarray(x0, float)[None, :], {}
    if loop.fos.kind == "implicit":
        return _integrate_ida(loop, x0, grid, p, opts)
    if opts.method in CASADI_METHODS:
        return _integrate_casadi(loop, x0, grid, p, opts)
    return _integrate_scipy(loop, x0, grid, p, opts)


def _integrate_casadi(loop, x0, grid, p, opts):
    plugin, lmm = CASADI_METHODS[opts.method]
    from pipeline.simulate.compiled import dae_function, maybe_compiled

    dkey = ("dae_function", opts.compile)
    dae = loop._cache.get(dkey)
    if dae is None:  # normalized time is built symbolically, then compiled as one function
        dae = loop._cache[dkey] = maybe_compiled(_normalized_time(dae_function(loop)),
                                                 opts.compile)
    o = {"abstol": opts.atol, "reltol": opts.rtol, "max_num_steps": opts.max_num_steps}
    h = float(grid[-1] - grid[0])
    if opts.max_step > 0:
        o["max_step_size"] = opts.max_step / h
    if lmm:
        o["linear_multistep_method"] = lmm
    # one integrator serves every chunk with the same normalized output grid
    tau = np.round((np.asarray(grid) - grid[0]) / h, 12)
    key = ("casadi", opts.method, opts.compile, opts.rtol, opts.atol, opts.max_step / h,
           tuple(tau[1:].tolist()))
    integrator = loop._cache.get(key)
    setup = 0.0
    if integrator is None:
        t0 = time.perf_counter()
        integrator = ca.integrator("I", plugin, dae, 0.0, list(tau[1:]), o)
        loop._cache[key] = integrator
        setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    try:
        res = integrator(x0=x0, p=np.concatenate([p, [grid[0], h]]))
    except RuntimeError as exc:
        raise SimulationFailure(
            f"{opts.method} failed: {_first_line(exc)}",
            {"t_start": float(grid[0]), "t_end": float(grid[-1]), "x_start": list(map(float, x0))},
        ) from None
    wall = time.perf_counter() - t0
    X = np.array(res["xf"]).T
    st = integrator.stats()
    stats = {"nsteps": int(st.get("nsteps", 0)), "nfev": int(st.get("nfevals", 0)),
             "njev": int(st.get("n_call_jacF", 0)), "wall_s": wall, "setup_s": setup}
    return np.vstack([np.asarray(x0, float)[None, :], X]), stats


def _normalized_time(dae: ca.Function) -> ca.Function:
    """The DAE in normalized time τ ∈ [0, 1]: t = t_a + τ h, d/dτ = h d/dt.

    t_a and h are two extra parameters, so one integrator (and its Jacobian
    set-up) serves every output chunk of the same shape.
    """
    sym = ca.SX if dae.is_a("SXFunction") else ca.MX
    tau, x = sym.sym("tau"), sym.sym("x", dae.size1_in(1))
    z, u = sym.sym("z", dae.size1_in(2)), sym.sym("u", dae.size1_in(4))
    pe = sym.sym("p", dae.size1_in(3) + 2)
    npar = dae.size1_in(3)
    ta, h = pe[npar], pe[npar + 1]
    ode, alg, quad, zero = dae(ta + tau * h, x, z, pe[:npar], u)
    return ca.Function("dae_tau", [tau, x, z, pe, u], [h * ode, alg, h * quad, zero],
                       ["t", "x", "z", "p", "u"], ["ode", "alg", "quad", "zero"])


def _first_line(exc: Exception) -> str:
    lines = [ln for ln in str(exc).splitlines() if ln.strip()]
    for ln in lines:
        if "CV_" in ln or "IDA_" in ln or "failed" in ln.lower():
            return ln.strip()[:300]
    return (lines[-1] if lines else repr(exc))[:300]


def _integrate_scipy(loop, x0, grid, p, opts):
    from scipy.integrate import solve_ivp

    f, jac = loop.function("rhs"), loop.function("jac")
    pv = ca.DM(p)
    counter = {"nfev": 0}

    def fun(t, x):
        counter["nfev"] += 1
        return np.asarray(f(t, x, pv)).ravel()

    def jacfun(t, x):
        return np.asarray(jac(t, x, pv))

    kw = {"rtol": opts.rtol, "atol": opts.atol, "t_eval": grid}
    if opts.max_step > 0:
        kw["max_step"] = opts.max_step
    method = SCIPY_METHODS[opts.method]
    if method in ("Radau", "BDF", "LSODA"):
        kw["jac"] = jacfun
    t0 = time.perf_counter()
    sol = solve_ivp(fun, (grid[0], grid[-1]), np.asarray(x0, float), method=method, **kw)
    wall = time.perf_counter() - t0
    if sol.status < 0 or sol.y.shape[1] != len(grid):
        raise SimulationFailure(
            f"{opts.method} failed: {sol.message}",
            {"t_reached": float(sol.t[-1]) if sol.t.size else float(grid[0])},
            partial=sol.y.T if sol.y.size else None,
        )
    steps = int(len(sol.t)) if not hasattr(sol, "nsteps") else int(sol.nsteps)
    return sol.y.T, {"nsteps": steps, "nfev": int(sol.nfev), "njev": int(sol.njev), "wall_s": wall}


def _integrate_ida(loop, x0, grid, p, opts):
    import sksundae.ida as ida

    F, J = loop.function("residual"), loop.function("residual_jac")
    rhs = ca.Function("xd", [loop.t, loop.x, loop.p], [loop.rhs])
    pv = ca.DM(p)
    counter = {"nfev": 0}

    def resfn(t, y, yp, res):
        counter["nfev"] += 1
        res[:] = np.asarray(F(t, y, yp, pv)).ravel()

    def jacfn(t, y, yp, res, cj, JJ):
        JJ[:, :] = np.asarray(J(t, y, yp, pv, cj))

    yp0 = np.asarray(rhs(grid[0], x0, pv)).ravel()
    # the correction states ν of the gear formulation are integrals of corrections whose
    # values never matter (only ν̇ does): a huge atol keeps them out of the error test
    atol = np.full(loop.fos.nx + 2, opts.atol)
    atol[2 * loop.fos.nq : loop.fos.nx] = 1e6
    kw = {"rtol": opts.rtol, "atol": atol, "jacfn": jacfn,
          "max_num_steps": min(opts.max_num_steps, 10_000_000)}
    if opts.max_step > 0:
        kw["max_step"] = opts.max_step
    solver = ida.IDA(resfn, **kw)
    t0 = time.perf_counter()
    sol = solver.solve(np.asarray(grid, float), np.asarray(x0, float), yp0)
    wall = time.perf_counter() - t0
    if not sol.success or sol.y.shape[0] != len(grid):
        raise SimulationFailure(
            f"idas failed: {sol.message}",
            {"t_reached": float(sol.t[-1]) if len(sol.t) else float(grid[0])},
            partial=sol.y if len(sol.t) else None,
        )
    return np.asarray(sol.y), {"nsteps": int(getattr(sol, "nsteps", 0) or 0),
                               "nfev": int(sol.nfev), "njev": int(sol.njev), "wall_s": wall}

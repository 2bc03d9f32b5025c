"""Integrators chosen by name: SUNDIALS through CasADi (CVODES BDF/Adams, IDAS),
SUNDIALS IDA for fully implicit DAEs (scikit-sundae), and scipy's solve_ivp.

Every integrator integrates one segment over an output grid and returns the
states on that grid plus solver statistics. CasADi's integrators run the
compiled right-hand side in C with no Python callback per step.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from dde.errors import SimulationFailure
from dde.simulate.closed_loop import ClosedLoop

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
    max_total_steps: int = 0  # the run's step budget left (limits.steps); 0: none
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
    from dde.simulate.compiled import dae_function, maybe_compiled, note_evaluations

    dkey = ("dae_function", opts.compile)
    dae = loop._cache.get(dkey)
    if dae is None:  # normalized time is built symbolically, then compiled as one function
        dae = loop._cache[dkey] = maybe_compiled(_normalized_time(dae_function(loop)),
                                                 opts.compile)
    o = {"abstol": opts.atol, "reltol": opts.rtol, "max_num_steps": opts.max_num_steps}
    h = float(grid[-1] - grid[0])
    if opts.max_step > 0:
        o["max_step_size"] = round(opts.max_step / h, 12)  # as in the cache key below
    if lmm:
        o["linear_multistep_method"] = lmm
    # one integrator serves every chunk with the same normalized output grid
    tau = np.round((np.asarray(grid) - grid[0]) / h, 12)
    key = ("casadi", opts.method, opts.compile, opts.rtol, opts.atol, opts.max_num_steps,
           round(opts.max_step / h, 12), tuple(tau[1:].tolist()))
    integrator = loop._cache.get(key)
    if integrator is None:
        integrator = ca.integrator("I", plugin, dae, 0.0, list(tau[1:]), o)
        loop._cache[key] = integrator
    t0 = time.perf_counter()
    raised: list[BaseException] = []
    try:
        # CasADi checks for signals while it integrates: the Python handler's
        # KeyboardInterrupt becomes "rhs failed: KeyboardInterrupt", a RuntimeError (or
        # nothing at all); either way the interrupt is raised here, never retried
        with _signal_exceptions(raised):
            res = integrator(x0=x0, p=np.concatenate([p, [grid[0], h]]))
    except RuntimeError as exc:
        if raised or "KeyboardInterrupt" in str(exc):
            raise (raised[0] if raised else KeyboardInterrupt()) from None
        raise SimulationFailure(
            f"{opts.method} failed: {_first_line(exc)}",
            {"t_start": float(grid[0]), "t_end": float(grid[-1]), "x_start": list(map(float, x0))},
        ) from None
    if raised:
        raise raised[0]
    wall = time.perf_counter() - t0
    X = np.array(res["xf"]).T
    st = integrator.stats()
    stats = {"nsteps": int(st.get("nsteps", 0)), "nfev": int(st.get("nfevals", 0)),
             "njev": int(st.get("n_call_jacF", 0)), "wall_s": wall}
    note_evaluations(dae, stats["nfev"], stats["njev"])  # the compile cost model's input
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
    """scipy's solvers, stepped here (solve_ivp's loop) so that every step is checked.

    The solve ends with a :class:`SimulationFailure` (the time and state reached,
    why, and the samples of ``grid`` reached as ``partial``) when

    - the right-hand side or its Jacobian is not finite, or the solver asks for a
      non-finite time (NaN step size): explicit Runge–Kutta methods would retry
      such a step forever, and Radau's LU refuses a NaN Jacobian;
    - the first step size is 0 (the derivative weighted by the tolerances
      overflows, as CVODES' CV_ILL_INPUT), or a step does not advance time
      (LSODA repeats steps of size 0 forever);
    - more than ``opts.max_num_steps`` steps pass between two output samples (as
      SUNDIALS' mxstep: CV_TOO_MUCH_WORK).

    The guards cost one finiteness check per callback. An exception raised by a
    Python signal handler (SIGINT, SIGTERM, SIGALRM) during the solve is re-raised
    by the next callback even when CasADi swallowed it (see ``_signal_exceptions``).
    """
    import math

    import scipy.integrate as si

    f, jac = loop.function("rhs"), loop.function("jac")
    pv = ca.DM(p)
    grid = np.asarray(grid, float)
    x0 = np.asarray(x0, float)
    isfinite = np.isfinite
    raised: list[BaseException] = []

    def fun(t, x):
        if raised:
            raise raised[0]
        out = np.asarray(f(t, x, pv)).ravel()
        if not (math.isfinite(t) and isfinite(out).all()):
            raise _NonFinite("state derivative", t, out)
        return out

    def jacfun(t, x):
        if raised:
            raise raised[0]
        out = np.asarray(jac(t, x, pv))
        if not (math.isfinite(t) and isfinite(out).all()):
            raise _NonFinite("Jacobian of the state derivative", t, out)
        return out

    _check_initial(loop, x0, grid, opts.method)
    ys = [x0[None, :]]  # the samples of grid reached, grid[0] being x0 itself
    method = getattr(si, SCIPY_METHODS[opts.method])
    kw = {"rtol": opts.rtol, "atol": opts.atol}
    if opts.max_step > 0:
        kw["max_step"] = opts.max_step
    if method in (si.Radau, si.BDF, si.LSODA):
        kw["jac"] = jacfun
    why, extra = None, {}
    t_ok, x_ok = float(grid[0]), x0  # the last accepted step
    steps = since = 0  # steps in all, and since the last output sample
    solver = None
    t0 = time.perf_counter()
    with _signal_exceptions(raised):
        try:
            solver = method(fun, t_ok, x0, float(grid[-1]), **kw)
            h0 = getattr(solver, "h_abs", 1.0)  # RK45, DOP853, Radau, BDF: the first step
            if not h0 > 0:
                why = (f"no first step: its estimate is {h0:g} (the state derivative "
                       "weighted by rtol/atol overflows)")
            i_out = 1
            while why is None and solver.status == "running":
                message = solver.step()
                if solver.status == "failed":
                    why = message or "step failed"
                    break
                steps += 1
                since += 1
                if solver.t == t_ok:
                    why = f"step size 0 at t = {t_ok:g} (t + h == t)"
                    break
                t_ok, x_ok = float(solver.t), solver.y
                j = int(np.searchsorted(grid, t_ok, side="right"))
                if j > i_out:
                    ys.append(solver.dense_output()(grid[i_out:j]).T)
                    i_out, since = j, 0
                if opts.max_total_steps and steps > opts.max_total_steps:
                    why, extra = step_budget_diagnosis(opts, steps, t_ok - float(grid[0]),
                                                       solver.step_size)
                    break
                if since > opts.max_num_steps:
                    why = (f"more than max_num_steps = {opts.max_num_steps} steps before "
                           f"the next output time {grid[i_out]:g}")
                    extra = {"step_size": float(abs(solver.step_size or 0.0))}
        except _NonFinite as exc:
            why, extra = exc.describe(loop)
        except Exception as exc:
            if raised:  # an interrupt swallowed in a callback, resurfacing as another error
                raise raised[0] from exc
            raise
    wall = time.perf_counter() - t0
    if why is None and sum(len(y) for y in ys) != len(grid):  # (finished means t = grid[-1])
        why = f"the solver stopped at t = {t_ok:g}, before the end of the segment"
    if why is not None:
        raise SimulationFailure(
            f"{opts.method} failed: {why}",
            {"t": t_ok, "t_start": float(grid[0]), "t_end": float(grid[-1]),
             "state": _state_dict(loop, x_ok), **extra},
            partial=np.vstack(ys),
        )
    X = np.vstack(ys)
    return X, {"nsteps": steps, "nfev": int(solver.nfev), "njev": int(solver.njev),
               "wall_s": wall}


IDA_EVALS_PER_STEP = 10
EXPLICIT = ("rk45", "dop853", "cvodes_adams")


class _OverBudget(Exception):
    """The run's step budget (limits.steps) is spent: ends the solve."""

    def __init__(self, t: float):
        self.t = float(t)
        super().__init__(f"step budget spent at t = {t:g}")


def step_budget_diagnosis(opts: SolverOptions, steps: int, span: float,
                          step_size: float | None) -> tuple[str, dict]:
    """Why a run spent its step budget, and what to try: the mean (and last) step size,
    a stiffness hint and a method that suits it."""
    mean = span / steps if steps else 0.0
    if opts.method in EXPLICIT:
        hint = (f"{opts.method} is an explicit method: steps this small over a smooth "
                "motion mean a stiff system (a large stiffness or stabilization gain)")
        suggest = "cvodes_bdf (or radau / bdf)"
    else:
        hint = ("an implicit method that cannot advance: a very stiff or discontinuous "
                "system (stiffness or gains orders of magnitude above the motion's rates)")
        suggest = ("smaller stiffness or gains, looser rtol/atol, or cvodes_bdf with "
                   "lambda_dot" if opts.method == "idas" else "smaller stiffness or gains, "
                   "or looser rtol/atol")
    why = (f"step budget spent: {steps} steps (limits.steps) for {span:.3g} s, a mean "
           f"step of {mean:.3g} s; {hint}; try {suggest}, or raise limits.steps")
    extra = {"steps": steps, "mean_step_size": mean, "stiffness_hint": hint,
             "suggested_method": suggest}
    if step_size is not None:
        extra["step_size"] = float(abs(step_size or 0.0))
    return why, extra


class _NonFinite(Exception):
    """A solver callback saw a non-finite time or value: ends the solve."""

    def __init__(self, what: str, t, values: np.ndarray):
        super().__init__(what)
        self.what, self.t, self.values = what, t, values

    def describe(self, loop) -> tuple[str, dict]:
        """(why, diagnostics): which derivatives are not finite, at which time."""
        if not np.isfinite(self.t):
            return f"the solver asked for a non-finite time {self.t} (step size not finite)", {}
        names = [*loop.fos.state_names, "work_input", "work_dissipated"]
        rows = np.asarray(self.values).reshape(len(names), -1)
        bad = np.flatnonzero(~np.isfinite(rows).all(axis=1))
        return (f"non-finite {self.what} at t = {float(self.t):g}",
                {"t_eval": float(self.t), "non_finite": [names[i] for i in bad]})


def _state_dict(loop, x) -> dict[str, float]:
    return dict(zip(loop.fos.state_names, np.asarray(x, float).tolist(), strict=False))


def _check_initial(loop, x0: np.ndarray, grid, solver: str) -> None:
    """A non-finite initial state is a numerical failure (solve_ivp: ValueError)."""
    if not np.isfinite(x0).all():
        names = [*loop.fos.state_names, "work_input", "work_dissipated"]
        raise SimulationFailure(
            f"{solver} failed: non-finite initial state at t = {float(grid[0]):g}",
            {"t": float(grid[0]), "t_start": float(grid[0]), "t_end": float(grid[-1]),
             "state": _state_dict(loop, x0),
             "non_finite": [names[i] for i in np.flatnonzero(~np.isfinite(x0))]},
            partial=x0[None, :],
        )


_HANDLED_SIGNALS = ("SIGINT", "SIGTERM", "SIGALRM")


@contextlib.contextmanager
def _signal_exceptions(raised: list[BaseException]):
    """Record in ``raised`` every exception a Python signal handler raises in the block.

    Solver callbacks re-raise the first one. CasADi's conversion of numpy
    arguments (``DM_from_array``) has a bare ``except:``: a KeyboardInterrupt
    raised by the SIGINT/SIGTERM handler while it runs is swallowed, and a
    long scipy solve, whose every callback goes through that code, could then
    not be stopped. Main thread only (where Python runs its signal handlers);
    handlers that are not Python callables (SIG_DFL, SIG_IGN) are left alone.
    """
    import signal
    import threading

    previous = {}
    if threading.current_thread() is threading.main_thread():
        for name in _HANDLED_SIGNALS:
            sig = getattr(signal, name, None)
            prev = signal.getsignal(sig) if sig is not None else None
            if not callable(prev):
                continue

            def handler(signum, frame, prev=prev):
                try:
                    prev(signum, frame)
                except BaseException as exc:
                    raised.append(exc)
                    raise

            previous[sig] = prev
            signal.signal(sig, handler)
    try:
        yield raised
    finally:
        for sig, prev in previous.items():
            signal.signal(sig, prev)


def _integrate_ida(loop, x0, grid, p, opts):
    import sksundae.ida as ida

    F, J = loop.function("residual"), loop.function("residual_jac")
    rhs = ca.Function("xd", [loop.t, loop.x, loop.p], [loop.rhs])
    pv = ca.DM(p)
    counter = {"nfev": 0}
    raised: list[BaseException] = []
    # IDAS steps inside one call: its work is counted in residual evaluations, at most
    # IDA_EVALS_PER_STEP per step of the budget left
    budget = opts.max_total_steps * IDA_EVALS_PER_STEP

    def resfn(t, y, yp, res):
        if raised:
            raise raised[0]
        counter["nfev"] += 1
        if budget and counter["nfev"] > budget:
            raise _OverBudget(t)
        res[:] = np.asarray(F(t, y, yp, pv)).ravel()

    def jacfn(t, y, yp, res, cj, JJ):
        if raised:
            raise raised[0]
        JJ[:, :] = np.asarray(J(t, y, yp, pv, cj))

    x0 = np.asarray(x0, float)
    _check_initial(loop, x0, grid, "idas")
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
    grid = np.asarray(grid, float)
    # scikit-sundae reads a two-point tspan as "save every internal step" (and ends on
    # "Reached specified tstop"): a one-interval chunk is solved with its midpoint as an
    # extra output, dropped below (IDA interpolates outputs, its steps are the same)
    span = grid if len(grid) > 2 else np.array([grid[0], 0.5 * (grid[0] + grid[1]), grid[1]])
    with _signal_exceptions(raised):
        try:
            sol = solver.solve(span, x0, yp0)
        except _OverBudget as over:
            why, extra = step_budget_diagnosis(opts, counter["nfev"] // IDA_EVALS_PER_STEP,
                                               over.t - float(grid[0]), None)
            raise SimulationFailure(f"idas failed: {why}",
                                    {"t": over.t, "t_start": float(grid[0]),
                                     "t_end": float(grid[-1]), **extra},
                                    partial=x0[None, :]) from None
        except Exception as exc:
            if raised:
                raise raised[0] from exc
            if isinstance(exc.__context__, _OverBudget) or isinstance(
                    exc.__cause__, _OverBudget):
                over = exc.__cause__ or exc.__context__
                why, extra = step_budget_diagnosis(
                    opts, counter["nfev"] // IDA_EVALS_PER_STEP, over.t - float(grid[0]), None)
                raise SimulationFailure(f"idas failed: {why}",
                                        {"t": over.t, "t_start": float(grid[0]),
                                         "t_end": float(grid[-1]), **extra},
                                        partial=x0[None, :]) from None
            raise
    wall = time.perf_counter() - t0
    if len(span) != len(grid) and sol.success and sol.y.shape[0] == len(span):
        sol.y, sol.t = sol.y[[0, 2]], sol.t[[0, 2]]
    if not sol.success or sol.y.shape[0] != len(grid):
        reached = len(sol.t) > 0
        raise SimulationFailure(
            f"idas failed: {sol.message}",
            {"t": float(sol.t[-1]) if reached else float(grid[0]),
             "t_start": float(grid[0]), "t_end": float(grid[-1]),
             "state": _state_dict(loop, sol.y[-1] if reached else x0)},
            partial=np.asarray(sol.y) if reached else x0[None, :],
        )
    return np.asarray(sol.y), {"nsteps": int(getattr(sol, "nsteps", 0) or 0),
                               "nfev": int(sol.nfev), "njev": int(sol.njev), "wall_s": wall}

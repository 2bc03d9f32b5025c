"""Integrators chosen by name: SUNDIALS through CasADi (CVODES BDF/Adams, IDAS),
SUNDIALS IDA for fully implicit DAEs (scikit-sundae), and scipy's solve_ivp.

Every integrator integrates one segment over an output grid and returns the
states on that grid plus solver statistics. CasADi's integrators run the
compiled right-hand side in C with no Python callback per step.
"""

from __future__ import annotations

import contextlib
import math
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
    horizon_end: float = 0.0  # the run's t_end (a stuck run ends early); 0: not known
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
    quad = with_quadratures(loop, dae, opts.compile) if loop.integrands else None
    o = {"abstol": opts.atol, "reltol": opts.rtol, "max_num_steps": opts.max_num_steps}
    h = float(grid[-1] - grid[0])
    if opts.max_step > 0:
        o["max_step_size"] = round(opts.max_step / h, 12)  # as in the cache key below
    if lmm:
        o["linear_multistep_method"] = lmm
    # one integrator serves every chunk with the same normalized output grid
    tau = np.round((np.asarray(grid) - grid[0]) / h, 12)
    key = ("casadi", opts.method, opts.compile, opts.rtol, opts.atol, opts.max_num_steps,
           round(opts.max_step / h, 12), tuple(tau[1:].tolist()), quad is not None)
    integrator = loop._cache.get(key)
    if integrator is None:
        integrator = ca.integrator("I", plugin, dae if quad is None else quad, 0.0,
                                   list(tau[1:]), o)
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
             "njev": int(st.get("n_call_jacF", 0)), "netfails": int(st.get("netfails", 0)),
             "wall_s": wall}
    if quad is not None:  # the integrals over the chunk (summed over chunks by simulate)
        stats["quad"] = np.asarray(res["qf"], float)[:, -1].copy()
    note_evaluations(dae, stats["nfev"], stats["njev"])  # the compile cost model's input
    return np.vstack([np.asarray(x0, float)[None, :], X]), stats


def with_quadratures(loop: ClosedLoop, dae: ca.Function, compile_mode: str) -> ca.Function:
    """The DAE of ``dae``'s tier with the run's integral metrics as CVODES quadratures
    (``quad``: ``loop.integrands`` in normalized time), which CVODES integrates on its
    own steps, once per step, outside the error test (CasADi's ``quad_err_con`` is
    false): the states, the steps and the statistics are those of ``dae`` alone, bit for
    bit. On the VM the integrator gets one SX function whose ``ode`` output is the
    same expression (its Jacobian is taken from that output alone); a compiled ``dae``
    (a library) is wrapped: ``ode`` from the library, ``quad`` from an SX function of
    the integrands (an SX wrapper's own Jacobian would change the Newton matrices' last
    bits, the library's does not)."""
    from dde.simulate.compiled import dae_function, tier

    key = ("dae_quadratures", compile_mode, tier(dae))
    if key in loop._cache:
        return loop._cache[key]
    full = _normalized_time(dae_function(loop, quadratures=True))
    if tier(dae) != "compiled":
        loop._cache[key] = full
        return full
    sx = [ca.SX.sym(n, full.size1_in(i)) for i, n in enumerate(("t", "x", "z", "p", "u"))]
    integrands = ca.Function("integrands", sx, [full(*sx)[2]])  # their operations only
    tau, x = ca.MX.sym("t"), ca.MX.sym("x", dae.size1_in(1))
    z, pe, u = (ca.MX.sym(n, dae.size1_in(i)) for n, i in (("z", 2), ("p", 3), ("u", 4)))
    ode, alg, _, zero = dae(tau, x, z, pe, u)
    quad = integrands(tau, x, z, pe, u)
    f = ca.Function("dae_quadratures", [tau, x, z, pe, u], [ode, alg, quad, zero],
                    ["t", "x", "z", "p", "u"], ["ode", "alg", "quad", "zero"])
    loop._cache[key] = f
    return f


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
    spent = early = False  # the step budget: simulate() diagnoses it over the run (pace)
    fastest = None
    pace = StepPace(float(grid[-1]), float(grid[0]))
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
            stages = RK_STAGES.get(opts.method)  # rejected attempts: explicit RK only
            while why is None and solver.status == "running":
                nfev0 = solver.nfev
                message = solver.step()
                if solver.status == "failed":
                    why = message or "step failed"
                    break
                steps += 1
                since += 1
                pace.step(solver.t, None if stages is None else
                          max(0, round((solver.nfev - nfev0) / stages) - 1))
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
                                                       solver.step_size, pace=pace)
                    spent = True
                    break
                if opts.max_total_steps and steps % EARLY_EVERY == 0:
                    if fastest is None:  # once: the linearized modes at the start
                        fastest = fastest_mode(loop, p, x0, float(grid[0])) or 0.0
                    if stuck_early(opts.max_total_steps, opts.horizon_end, pace, fastest):
                        why, extra = step_budget_diagnosis(
                            opts, steps, t_ok - float(grid[0]), solver.step_size, pace=pace,
                            fastest=fastest, early=opts.max_total_steps)
                        spent = early = True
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
        exc = SimulationFailure(
            f"{opts.method} failed: {why}",
            {"t": t_ok, "t_start": float(grid[0]), "t_end": float(grid[-1]),
             "state": _state_dict(loop, x_ok), **extra},
            partial=np.vstack(ys),
        )
        exc.pace = pace if spent else None
        exc.early = early
        raise exc
    X = np.vstack(ys)
    return X, {"nsteps": steps, "nfev": int(solver.nfev), "njev": int(solver.njev),
               "wall_s": wall}


IDA_EVALS_PER_STEP = 10
EXPLICIT = ("rk45", "dop853", "cvodes_adams")
RK_STAGES = {"rk45": 6, "dop853": 12}  # right-hand-side evaluations per attempted step

# The diagnosis of a spent step budget (docs/reliability.md, "Step budget"): a run is
# *stuck* when its recent steps are COLLAPSE times shorter than its mean step, when
# its recent attempts fail the error test at least as often as they pass (a streak), or
# when its mean step is as short as the fastest linearized mode at the start
# (h |lambda_max| >= STIFF_H_LAMBDA: the mode, not the motion, sets the step); else it
# advanced *steadily* and only needs a larger budget.
COLLAPSE = 100.0
STIFF_H_LAMBDA = 0.5
# ... and a stuck run ends early: after EARLY_FRACTION of its budget, when the rest of the
# horizon would need EARLY_FACTOR times the budget left at its recent pace
EARLY_FRACTION = 0.1
EARLY_FACTOR = 10.0
EARLY_EVERY = 1000  # steps between two such checks (scipy, IDAS; CVODES: every chunk)
RECENT_STEPS = 1000  # the recent pace: the last this many steps (scipy), or the last chunk


class _OverBudget(Exception):
    """The run's step budget (limits.steps) is spent: ends the solve."""

    def __init__(self, t: float):
        self.t = float(t)
        super().__init__(f"step budget spent at t = {t:g}")


class StepPace:
    """Where a run's steps went: steps, error-test failures and simulated time in all,
    and over the recent ones, for :func:`step_budget_diagnosis`. Counts only, never
    clocks. ``t0`` is where the steps counted here started."""

    def __init__(self, t_end: float, t0: float = 0.0):
        from collections import deque

        self.t_end, self.t0, self.t = float(t_end), float(t0), float(t0)
        self.steps = 0
        self.fails: int | None = None  # error-test failures, where the method tells
        self._marks = deque(maxlen=RECENT_STEPS + 1)  # (steps, fails, t) at recent steps
        self._marks.append((0, 0, self.t0))

    def step(self, t: float, fails: int | None = None) -> None:
        """One accepted step to ``t`` (after ``fails`` rejected attempts, if known)."""
        self.steps += 1
        self.t = float(t)
        if fails is not None:
            self.fails = (self.fails or 0) + fails
        self._marks.append((self.steps, self.fails or 0, self.t))

    def chunk(self, t_a: float, t_b: float, stats: dict) -> None:
        """A whole chunk integrated by CVODES (its statistics): the recent pace is the
        last chunk's."""
        steps = int(stats.get("nsteps", 0))
        if steps <= 0:
            return
        self._marks.clear()
        self._marks.append((self.steps, self.fails or 0, float(t_a)))
        self.steps += steps
        if "netfails" in stats:
            self.fails = (self.fails or 0) + int(stats["netfails"])
        self.t = float(t_b)
        self._marks.append((self.steps, self.fails or 0, self.t))

    def add(self, other: StepPace) -> None:
        """The steps of a segment counted apart (scipy, IDAS), after this run's own."""
        base, fails = self.steps, self.fails or 0
        self._marks = type(self._marks)(((base + s, fails + f, t) for s, f, t in other._marks),
                                        maxlen=RECENT_STEPS + 1)
        self.steps += other.steps
        if other.fails is not None:
            self.fails = fails + other.fails
        self.t = other.t

    def recent(self) -> tuple[int, int, float]:
        """(steps, error-test failures, simulated time) of the recent steps."""
        s0, f0, t0 = self._marks[0]
        s1, f1, t1 = self._marks[-1]
        return s1 - s0, f1 - f0, t1 - t0


def fastest_mode(loop, p: np.ndarray, x: np.ndarray, t: float = 0.0) -> float | None:
    """|lambda|_max of the closed loop's Jacobian at the state ``x`` (the start): the
    rate of its fastest linearized mode, in 1/s; None where it cannot be evaluated."""
    try:
        J = np.asarray(loop.function("jac")(t, np.asarray(x, float), ca.DM(p)), float)
        nx = loop.fos.nx  # the work quadratures are outputs, not modes
        J = J[:nx, :nx]
        if not np.all(np.isfinite(J)):
            return None
        return float(np.max(np.abs(np.linalg.eigvals(J)))) if J.size else None
    except Exception:  # noqa: BLE001 - a diagnosis never fails the run's report
        return None


def stuck_signs(mean: float, pace: StepPace | None, fastest: float | None) -> list[str]:
    """What says a run is stuck (empty: it advances steadily): its recent steps COLLAPSE
    times shorter than its ``mean`` step, an error-test failure streak, or a mean step as
    short as the fastest linearized mode (``fastest`` |lambda|_max, 1/s)."""
    signs = []
    recent_steps, recent_fails, recent_span = pace.recent() if pace else (0, 0, 0.0)
    recent = recent_span / recent_steps if recent_steps else None
    if recent is not None and mean > 0 and recent * COLLAPSE < mean:
        signs.append(f"the steps collapsed from a mean of {mean:.3g} s to {recent:.3g} s "
                     f"over the last {recent_steps}")
    if pace is not None and pace.fails is not None and recent_steps and \
            recent_fails >= recent_steps:
        signs.append(f"{recent_fails} error-test failures in the last {recent_steps} steps")
    if fastest and mean > 0 and mean * fastest >= STIFF_H_LAMBDA:
        signs.append(f"a mean step of {mean:.3g} s is as short as the fastest linearized "
                     f"mode at the start (|lambda| = {fastest:.3g}/s, {1 / fastest:.3g} s)")
    return signs


def stuck_early(budget: int, t_end: float, pace: StepPace, fastest: float | None) -> bool:
    """A stuck run ends before its budget is spent: once it has taken EARLY_FRACTION of
    ``budget`` (the steps it may take from where ``pace`` starts), if it is stuck
    (:func:`stuck_signs`) and the rest of the horizon (to ``t_end``) would need, at its
    recent pace, more than EARLY_FACTOR times the budget left."""
    if not budget or not t_end or pace.steps < EARLY_FRACTION * budget:
        return False
    recent_steps, _, recent_span = pace.recent()
    left = budget - pace.steps
    rest = (t_end - pace.t) * recent_steps / recent_span if recent_span > 0 else math.inf
    if rest <= EARLY_FACTOR * max(left, 1):
        return False
    mean = (pace.t - pace.t0) / pace.steps
    return bool(stuck_signs(mean, pace, fastest))


def _sci(x: float) -> str:
    """A count as a spec would write it: 4e5, 1.5e6 (below 1e4: the integer)."""
    if x < 1e4:
        return f"{round(x)}"
    mant, exp = f"{x:.1e}".split("e")
    return f"{float(mant):g}e{int(exp)}"


def _round_up(n: float) -> float:
    """``n`` rounded up to one significant digit (380 726 -> 4e5), at least 5 % above."""
    import math

    mag = 10.0 ** math.floor(math.log10(max(n, 1.0)))
    up = math.ceil(n / mag) * mag
    return up if up >= 1.05 * n else up + mag


def step_budget_diagnosis(opts: SolverOptions, steps: int, span: float,
                          step_size: float | None, pace: StepPace | None = None,
                          fastest: float | None = None,
                          early: int | None = None) -> tuple[str, dict]:
    """Why a run spent its step budget, told apart: a run that advanced *steadily* (its
    recent steps as long as its mean step) only needs more steps, and is told how many
    the whole horizon needs; a *stuck* one (steps collapsing by COLLAPSE, an error-test
    failure streak, or steps as short as the fastest linearized mode, ``fastest``
    |lambda|_max in 1/s) gets the stiffness hint and a method that suits it.

    ``span`` is the simulated time the ``steps`` covered; ``pace`` (if known) where they
    went, with the horizon's end; ``early``: the budget of a stuck run that ended before
    spending it (:func:`stuck_early`)."""
    mean = span / steps if steps else 0.0
    extra: dict = {"steps": steps, "mean_step_size": mean}
    if step_size is not None:
        extra["step_size"] = float(abs(step_size or 0.0))
    recent_steps, recent_fails, recent_span = pace.recent() if pace else (0, 0, 0.0)
    recent = recent_span / recent_steps if recent_steps else None
    if recent is not None:
        extra["recent_step_size"] = recent
    if pace is not None and pace.fails is not None:
        extra["error_test_failures"] = pace.fails
    if fastest is not None:
        extra["fastest_mode_rate"] = fastest
    t_reached = pace.t if pace is not None else None
    t_end = pace.t_end if pace is not None else None

    stuck = stuck_signs(mean, pace, fastest)
    if pace is None or not pace.steps:  # nothing known of the pace: the old hint
        stuck = stuck or ["no pace known"]
    need = None
    if t_reached is not None and t_end is not None and t_reached > pace.t0 and mean > 0:
        covered = (t_reached - pace.t0) / max(t_end - pace.t0, 1e-300)
        need = steps / covered if covered > 0 else None
        extra.update({"t_reached": t_reached, "t_end": t_end,
                      "horizon_covered": covered})
    if need is not None:
        extra["steps_needed"] = need
        extra["suggested_limit"] = _round_up(need)
    if not stuck:
        why = (f"step budget spent (limits.steps): {steps} steps; the run advanced steadily "
               f"at {mean:.3g} s per step to t = {t_reached:.6g} s of {t_end:.6g} s "
               f"({100 * extra.get('horizon_covered', 0):.3g} %); the whole horizon needs "
               f"about {_sci(need)} steps: raise limits.steps to {_sci(_round_up(need))} (in "
               "the spec or with -s limits.steps=...)")
        extra["diagnosis"] = "steady"
        return why, extra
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
    reached = (f" to t = {t_reached:.3g} s of {t_end:.3g} s" if t_reached is not None
               and t_end is not None else f" for {span:.3g} s")
    signs = "; ".join(s for s in stuck if s != "no pace known")
    spent = (f"step budget spent: {steps} steps (limits.steps){reached}" if early is None
             else f"step budget would not reach the end: {steps} of limits.steps = {early} "
             f"steps{reached}, and the rest would need over {EARLY_FACTOR:g} times the "
             "budget left")
    why = (f"{spent}, a mean step of "
           f"{mean:.3g} s{'; ' + signs if signs else ''}: stiff or discontinuous; {hint}; "
           f"try {suggest}, or raise limits.steps")
    if early is not None:
        extra["ended_early"] = True
    if need is not None:
        why += f" (the whole horizon would need about {_sci(need)} steps at this pace)"
    extra.update({"diagnosis": "stuck", "stiffness_hint": hint, "suggested_method": suggest})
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
    pace = StepPace(float(grid[-1]), float(grid[0]))  # a step per IDA_EVALS_PER_STEP

    def resfn(t, y, yp, res):
        if raised:
            raise raised[0]
        counter["nfev"] += 1
        if counter["nfev"] % IDA_EVALS_PER_STEP == 0:
            pace.step(max(t, pace.t))
            if budget and pace.steps % EARLY_EVERY == 0 and stuck_early(
                    opts.max_total_steps, opts.horizon_end, pace, None):
                counter["early"] = True
                raise _OverBudget(t)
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
        except Exception as exc:
            if raised:
                raise raised[0] from exc
            over = exc if isinstance(exc, _OverBudget) else next(
                (e for e in (exc.__cause__, exc.__context__) if isinstance(e, _OverBudget)),
                None)
            if over is None:
                raise
            early = counter.get("early", False)
            why, extra = step_budget_diagnosis(opts, counter["nfev"] // IDA_EVALS_PER_STEP,
                                               over.t - float(grid[0]), None, pace=pace,
                                               early=opts.max_total_steps if early else None)
            failure = SimulationFailure(f"idas failed: {why}",
                                        {"t": over.t, "t_start": float(grid[0]),
                                         "t_end": float(grid[-1]), **extra},
                                        partial=x0[None, :])
            failure.pace, failure.early = pace, early
            raise failure from None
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

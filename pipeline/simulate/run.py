"""``simulate(experiment) -> Trajectory``: segments, disturbances, monitoring, outputs."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from dde.errors import SimulationFailure
from dde.simulate import compiled
from dde.simulate.initial import initial_state, project_initial
from dde.simulate.integrators import (
    EARLY_FRACTION,
    IDA_EVALS_PER_STEP,
    StepPace,
    _merge_stats,
    fastest_mode,
    integrate_segment,
    step_budget_diagnosis,
    stuck_early,
)
from dde.simulate.trajectory import MemorySink, Trajectory, TrajectorySink
from dde.simulate.units import output_units

if TYPE_CHECKING:
    from dde.simulate.experiment import Experiment

CHUNKS = 8  # output grid split into this many pieces: progress and residual checks
# A run whose remaining chunks are predicted to be cheap is finished in one piece: every
# chunk restarts the integrator (measured: 10-35 % of a 20 ms run), and progress and early
# stops only matter for long runs. The prediction must be deterministic (the chunking
# changes the last bits of the result, and runs are bit-reproducible): RHS evaluations of
# the first chunk × SX instructions of the RHS, never wall time. Below MERGE_BELOW_WORK
# (about 0.05 s of VM evaluation); only for RHS below MERGE_MAX_SIZE instructions, as a
# merged chunk has a new shape and so a new integrator (0.2 s for the 18k-instruction
# rough-terrain vehicle, milliseconds for the Chapter 2-4 systems).
MERGE_BELOW_WORK = 5e6
MERGE_MAX_SIZE = 5_000
# At most this many samples (outputs and residual-check samples) in one chunk, so that a
# run's memory does not grow with its horizon (issue 34): a longer run is integrated in
# more than CHUNKS chunks (measured: a chunk's working memory is ~2 KB per sample for the
# pendulum, 16 MB at this size). Every thesis run has fewer samples in all (at most 5000),
# so its chunks, hence its bits, are those of CHUNKS (tests/simulate/test_run.py).
CHUNK_SAMPLES = 1 << 13


def chunk_intervals(dt: float, monitor: float) -> int:
    """Output intervals in one chunk at most: CHUNK_SAMPLES samples, counting the
    residual-check samples between outputs (:func:`_refine`)."""
    per = max(1, int(np.ceil(dt / monitor))) if 0 < monitor < dt else 1
    return max(1, CHUNK_SAMPLES // per)


def initial_vector(exp: Experiment) -> np.ndarray:
    fos = exp.fos
    coords = fos.eom.system.coordinate_names
    q0 = np.array([exp.q0.get(c, 0.0) for c in coords])
    qd0 = np.array([exp.qd0.get(c, 0.0) for c in coords])
    p_sys = fos.system_vector(exp.param_vector())
    x0 = initial_state(fos, q0, qd0, p_sys, exp.lambda0, exp.consistent)
    return np.concatenate([x0, np.zeros(2)])  # work quadratures start at 0


def _segments(grid: np.ndarray, cuts: list[float], max_intervals: int | None = None,
              ) -> list[tuple[np.ndarray, float | None]]:
    """Split the grid at disturbance times, and each segment into chunks of about
    1 / CHUNKS of the grid (at most ``max_intervals`` output intervals: see
    :data:`CHUNK_SAMPLES`); pieces share their end samples.

    Returns (chunk grid, cut) pairs: ``cut`` is the disturbance time the chunk ends at
    (its last sample is exactly that time), else None. A cut within 1e-9 output steps of
    a grid time replaces it; any other cut is inserted as an extra sample. The cut
    itself travels with the piece, so the disturbance is applied by identity, never by
    re-matching floats (a relative np.isclose once swallowed cuts within 1e-5·t).
    """
    grid = np.array(grid, float)
    snap = 1e-9 * (float(np.min(np.diff(grid))) if len(grid) > 1 else 1.0)
    for c in cuts:
        k = int(np.argmin(np.abs(grid - c)))
        if abs(grid[k] - c) <= snap:
            grid[k] = c
        else:
            grid = np.insert(grid, int(np.searchsorted(grid, c)), c)
    idx = [0] + [int(np.flatnonzero(grid == c)[0]) for c in cuts] + [len(grid) - 1]
    ends = [*cuts, None]
    pieces = []
    step = max(1, (len(grid) - 1) // CHUNKS)
    capped = max_intervals is not None and step > max_intervals
    if capped:
        step = max_intervals
    for (a, b), cut in zip(zip(idx, idx[1:], strict=False), ends, strict=True):
        seg = grid[a : b + 1]
        n_chunk = max(1, int(np.ceil((len(seg) - 1) / step)))
        n_chunk = _equal_chunks(len(seg) - 1, n_chunk, at_least=capped)
        bounds = np.linspace(0, len(seg) - 1, n_chunk + 1).round().astype(int)
        for i, j in zip(bounds, bounds[1:], strict=False):
            if j > i:
                pieces.append((seg[i : j + 1], cut if j == len(seg) - 1 else None))
    return pieces


def _equal_chunks(n_intervals: int, wanted: int, at_least: bool = False) -> int:
    """A chunk count near ``wanted`` (``at_least``: not below it, the chunks being as
    long as they may be) that divides the intervals evenly, if there is one.

    Equal chunks share one normalized output grid, hence one integrator: building a
    CVODES integrator costs 0.2 s for the rough-terrain vehicle (its Jacobian).
    """
    if wanted <= 1 or n_intervals % wanted == 0:
        return wanted
    low = wanted if at_least else max(1, wanted // 2)
    for k in sorted(range(low, 2 * wanted + 1), key=lambda k: abs(k - wanted)):
        if n_intervals % k == 0:
            return k
    return wanted


def _apply_disturbances(exp: Experiment, t: float, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The state just after the disturbances at ``t``; a :class:`SimulationFailure` when
    an impulse makes it non-finite or a consistent one cannot be projected (its
    diagnostics: ``t``, the disturbance and the state it produced)."""
    fos = exp.fos
    x = x.copy()
    for i, d in enumerate(exp.disturbances):
        if d.t == t:
            x[fos.state_names.index(d.state)] += d.impulse
            where = {"t": float(t), "stage": "disturbance",
                     "disturbance": f"disturbances[{i}]: {d.state} += {d.impulse:g}"}
            if not np.all(np.isfinite(x)):
                raise SimulationFailure("non-finite state", {
                    **where, "state": dict(zip(fos.state_names, x.tolist(), strict=False))})
            if d.consistent:
                nq = fos.nq
                p_sys = fos.system_vector(p)
                try:
                    q, qd = project_initial(fos, x[:nq], x[nq : 2 * nq], p_sys,
                                            label="disturbed")
                except SimulationFailure as exc:
                    state = dict(zip(fos.state_names, x.tolist(), strict=False))
                    raise SimulationFailure(
                        str(exc), {**where, **exc.diagnostics, "state": state}) from None
                x[:nq], x[nq : 2 * nq] = q, qd
    return x


def simulate(exp: Experiment, progress: Callable[[float], None] | None = None,
             sink: TrajectorySink | None = None) -> Trajectory:
    """Integrate ``exp`` on its output grid and evaluate every recorded quantity.

    The samples are evaluated and handed to ``sink`` chunk by chunk as they are
    integrated (:class:`~dde.simulate.trajectory.MemorySink` by default: one
    in-memory trajectory; ``dde.io.stream.TrajectoryStream`` writes them into an
    HDF5 file, so a run's memory does not grow with its horizon). The integration
    is the same whatever the sink: same chunks, same integrator calls, same bits."""
    sink = MemorySink() if sink is None else sink
    try:
        return _simulate_into(exp, progress, sink)
    except BaseException:
        sink.abort()
        raise


def _simulate_into(exp: Experiment, progress, sink: TrajectorySink) -> Trajectory:
    loop = exp.loop
    p = exp.param_vector()
    x = initial_vector(exp)
    grid = exp.grid()
    # a disturbance at t = 0 acts on the initial state; one at t_end on the last sample
    cuts = sorted({d.t for d in exp.disturbances if 0 < d.t <= exp.t_end})
    stats: dict = {}
    out = _Kept(exp, p, sink)
    times, states = out.times, out.states
    wall0, gcc0 = time.perf_counter(), compiled.gcc_waited()
    failure = None
    if any(d.t == 0 for d in exp.disturbances):
        try:
            x = _apply_disturbances(exp, 0.0, x, p)
        except SimulationFailure as exc:
            failure, grid = {"message": str(exc), **exc.diagnostics}, grid[:1]
    times.append(np.array([0.0]))
    states.append(x[None, :].copy())
    monitor = monitor_step(exp)
    pieces = (_segments(grid, cuts, chunk_intervals(exp.dt, monitor))
              if failure is None else [])
    out.planned = 1 + sum(len(seg) - 1 for seg, _ in pieces)
    sink.plan(out.planned)
    size = loop.function("rhs").n_instructions()
    budget = exp.solver.max_total_steps  # limits.steps of the spec (0: none)
    pace = StepPace(exp.t_end)
    fastest = None  # |lambda|_max at the start, once needed
    integrated = 0.0  # the time the integral metrics reach (the last chunk integrated)
    while pieces:
        seg, cut = pieces.pop(0)
        fine, is_out = _refine(seg, monitor)
        opts = exp.solver
        if budget:  # the step budget left for this chunk (scipy and IDAS stop inside it)
            opts = dataclasses.replace(opts, max_total_steps=max(budget - _steps(exp, stats),
                                                                 1), horizon_end=exp.t_end)
        try:
            X, st = _integrate_locating_failure(loop, x, fine, p, opts)
        except SimulationFailure as exc:
            if getattr(exc, "pace", None) is not None:  # the budget, spent inside the solve
                failure = _budget_failure(exp, p, stats, pace, exc)
            else:
                failure = {"message": str(exc), **exc.diagnostics}
            _keep_partial(exp, fine, is_out, exc.partial, p, times, states)
            break
        _merge_stats(stats, st)  # the chunk's integrals ("quad") summed in
        integrated = float(fine[-1])
        pace.chunk(float(fine[0]), float(fine[-1]), {**st, "nsteps": _steps(exp, st)})
        over = budget and _steps(exp, stats) > budget  # CVODES: checked after each chunk
        if budget and not over and pace.steps >= EARLY_FRACTION * budget:
            if fastest is None:
                fastest = _fastest(exp, p) or 0.0
            early = stuck_early(budget, exp.t_end, pace, fastest)
        else:
            early = False
        if over or early:
            why, extra = step_budget_diagnosis(exp.solver, _steps(exp, stats),
                                               float(fine[-1]), None, pace=pace,
                                               fastest=(fastest if fastest is not None
                                                        else _fastest(exp, p)),
                                               early=budget if early and not over else None)
            failure = {"message": f"{exp.solver.method} failed: {why}", "t": float(fine[-1]),
                       **extra}
            _append(times, states, fine, is_out, X, None)
            break
        pieces = _merge_if_cheap(pieces, st.get("nfev", 0) / max(len(seg) - 1, 1), size,
                                 chunk_intervals(exp.dt, monitor))
        bad = _check(exp, fine, X, p)
        _append(times, states, fine, is_out, X, bad)
        x = X[-1]
        if bad:
            failure = bad
            break
        if cut is not None:  # a failure here keeps the trajectory up to the disturbance
            try:
                x = _apply_disturbances(exp, cut, x, p)
            except SimulationFailure as exc:
                failure = {"message": str(exc), **exc.diagnostics}
                break
            states[-1][-1] = x
        # the chunk's samples are final now (a disturbance replaced the last): on to the
        # sink; a non-finite output ends the run there
        failure = out.flush(None)
        if failure is not None:
            break
        if progress:
            progress(float(seg[-1]))
    stats["integrate_s"] = stats.pop("wall_s", 0.0)  # time inside the integrators
    _integrals(loop, stats, integrated)
    stats["wall_s"] = time.perf_counter() - wall0  # whole simulate() call
    stats["solver"] = exp.solver.method
    if out.pending():
        failure = out.flush(failure, last=True) or failure
    dae = loop._cache.get(("dae_function", exp.solver.compile))
    stats["rhs_tier"] = compiled.tier(dae) if dae is not None else "vm"
    stats["compile_s"] = compiled.gcc_waited() - gcc0  # waited for gcc inside simulate()
    compiled.build_worthwhile()  # for later runs, in the background: never waited for
    return sink.finish(stats, failure is None, failure)


def _integrals(loop, stats: dict, integrated: float) -> None:
    """The integral metrics of the run (``loop.integrands``) into ``stats``:
    ``integrals`` (name → ∫ integrand dt from 0 to ``integrals_t``, the CVODES
    quadratures summed over the chunks) and ``integrals_t``, the time they reach (the run's
    end, or the end of the last chunk integrated of a failed run). Integrators without
    quadratures (scipy's, IDAS) leave none: the metrics then fall back to the trapezoid
    rule on the output samples (:meth:`Trajectory.integral`)."""
    quad = stats.pop("quad", None)
    if quad is None or not loop.integrands:
        return
    stats["integrals"] = {name: float(v) for name, v in zip(loop.integrands, np.asarray(
        quad, float).ravel(), strict=True)}
    stats["integrals_t"] = float(integrated)


def _fastest(exp: Experiment, p: np.ndarray) -> float | None:
    """|lambda|_max of the closed loop at the run's initial state (the diagnosis)."""
    try:
        x0 = initial_vector(exp)
    except Exception:  # noqa: BLE001 - a diagnosis never fails the run's report
        return None
    return fastest_mode(exp.loop, p, x0)


def _steps(exp: Experiment, stats: dict) -> int:
    """Steps counted against the budget: IDAS (which reports none) by its residual
    evaluations, IDA_EVALS_PER_STEP a step."""
    if exp.fos.kind == "implicit":
        return int(stats.get("nfev", 0)) // IDA_EVALS_PER_STEP
    return int(stats.get("nsteps", 0))


def _budget_failure(exp: Experiment, p: np.ndarray, stats: dict, pace: StepPace,
                    exc: SimulationFailure) -> dict:
    """The failure of a run whose integrator spent the step budget inside a solve
    (scipy, IDAS): diagnosed over the whole run, the solve's steps after the run's."""
    pace.add(exc.pace)
    steps = _steps(exp, stats) + exc.pace.steps
    why, extra = step_budget_diagnosis(exp.solver, steps, pace.t, None, pace=pace,
                                       fastest=_fastest(exp, p),
                                       early=(exp.solver.max_total_steps
                                              if getattr(exc, "early", False) else None))
    keep = {k: exc.diagnostics[k] for k in ("t", "t_start", "t_end", "state", "step_size")
            if k in exc.diagnostics}
    return {"message": f"{exp.solver.method} failed: {why}", **keep, **extra}


class _Kept:
    """The samples a run keeps, evaluated and handed to the sink chunk by chunk.

    ``times`` / ``states`` collect the samples of the chunk being integrated (as
    :func:`_append` leaves them); :meth:`flush` evaluates the outputs on them
    (:func:`evaluate_outputs`, sample by sample: the chunking changes no bit), checks
    that they are finite and appends them to the sink. A non-finite output at sample
    ``k`` ends the run: the samples before it are kept (at least the initial one)."""

    def __init__(self, exp: Experiment, p: np.ndarray, sink: TrajectorySink):
        self.exp, self.p, self.sink = exp, p, sink
        self.times: list[np.ndarray] = []
        self.states: list[np.ndarray] = []
        self.n = 0  # samples handed to the sink
        self.planned = 0  # samples of the whole run (its output grid)

    def pending(self) -> bool:
        return any(len(t) for t in self.times)

    def flush(self, failure: dict | None, last: bool = False) -> dict | None:
        """Hand the collected samples on; the failure a non-finite output makes, if any
        (``failure``: the integrator's, at the end of the run)."""
        if not self.pending():
            self.times.clear()
            self.states.clear()
            return None
        t = np.concatenate(self.times)
        X = np.vstack(self.states)
        self.times.clear()
        self.states.clear()
        loop = self.exp.loop
        if self.n == 0:  # the compile cost model counts the whole grid, as it did when
            for name in ("outputs", "u"):  # every sample was evaluated at once
                loop.note_once(name, self.planned)
        with loop.counted_apart():
            chunk = evaluate_outputs(self.exp, t, X, self.p)
        found = chunk.first_non_finite()
        if found is None:
            self.sink.append(chunk)
            self.n += len(t)
            return None
        # the integrator's failure counts as at this very sample only at the end of the run
        bad, keep = _non_finite_outputs(self.exp, t, X, found, failure if last else None,
                                        first=self.n)
        if keep > 0:
            self.sink.append(chunk.block(0, keep))
            self.n += keep
        return bad


def _non_finite_outputs(exp: Experiment, t: np.ndarray, X: np.ndarray,
                        found: tuple[int, dict[str, float]],
                        failure: dict | None, first: int = 0) -> tuple[dict, int]:
    """The failure of a run with a non-finite output at sample ``k`` (``found``) of the
    chunk (t, X), whose first sample is the run's sample ``first``, and how many
    samples of the chunk it keeps: those before ``k`` (at least the run's initial one,
    as a failure at t = 0 keeps).

    Where the integrator failed at that very sample (the run's last), its failure stays
    the message (it says more: which derivative, which step) and the outputs are added
    as ``non_finite_outputs``; else the outputs are the first cause, and an integrator
    failure within the same chunk after it is kept as ``then``."""
    k, values = found
    keep = max(first + k, 1) - first
    if failure is not None and k == len(t) - 1:
        return {**failure, "non_finite_outputs": {"t": float(t[k]), **values},
                "parameters": exp.system_parameters()}, keep
    names = ", ".join(values)
    message = (f"non-finite output at t = {t[k]:g} ({names}) with a finite state: the "
               "model cannot be evaluated there (an overflow at these parameters, a "
               "singular mass matrix)")
    out = {"message": message, "t": float(t[k]), "stage": "outputs",
           "non_finite": values, "parameters": exp.system_parameters(),
           "state": dict(zip(exp.fos.state_names, X[k].tolist(), strict=False))}
    if failure is not None:
        out["then"] = failure.get("message", "")
    return out, keep


LOCATE_DEPTH = 2  # a failed chunk is integrated again in CHUNKS pieces, this many levels


def _integrate_locating_failure(loop, x, seg, p, opts, depth: int = 0):
    """``integrate_segment``, and when the integrator fails without handing back the
    samples it reached (CasADi's CVODES/IDAS), the chunk again in ``CHUNKS`` pieces
    from the last good state, so the samples before the failure are kept and its time
    is narrowed down (a merged chunk can be 7/8 of the run). The failure is raised
    with ``partial`` = the samples reached. If every piece succeeds (a restart can get
    past what a long step history could not), the chunk is simply done: each piece
    passed the integrator's own error test, and the retry is deterministic.
    """
    try:
        return integrate_segment(loop, x, seg, p, opts)
    except SimulationFailure as exc:
        if exc.partial is not None or depth >= LOCATE_DEPTH or len(seg) <= CHUNKS + 1:
            raise
    bounds = np.linspace(0, len(seg) - 1, CHUNKS + 1).round().astype(int)
    reached, stats, xi = [np.asarray(x, float)[None, :]], {}, x
    for a, b in zip(bounds, bounds[1:], strict=False):
        try:
            Xi, st = _integrate_locating_failure(loop, xi, seg[a : b + 1], p, opts, depth + 1)
        except SimulationFailure as inner:
            if inner.partial is not None:
                reached.append(np.asarray(inner.partial)[1:])
            outer = SimulationFailure(str(inner), inner.diagnostics,
                                      partial=np.vstack(reached))
            outer.pace = getattr(inner, "pace", None)
            raise outer from None
        _merge_stats(stats, st)
        reached.append(Xi[1:])
        xi = Xi[-1]
    return np.vstack(reached), stats


def _merge_if_cheap(pieces: list, nfev_per_interval: float, size: int,
                    max_intervals: int | None = None) -> list:
    """Join the chunks up to the next disturbance when they are predicted to be cheap
    (and the joined chunk has at most ``max_intervals`` output intervals).

    Prediction (deterministic): RHS evaluations per output interval of the chunk just
    integrated × intervals left × SX instructions of the RHS.
    """
    upto = next((i for i, (_, cut) in enumerate(pieces) if cut is not None), len(pieces) - 1)
    if upto < 1 or size > MERGE_MAX_SIZE:
        return pieces
    run = pieces[: upto + 1]
    n_left = sum(len(g) - 1 for g, _ in run)
    if nfev_per_interval * n_left * size > MERGE_BELOW_WORK:
        return pieces
    if max_intervals is not None and n_left > max_intervals:
        return pieces
    merged = np.concatenate([run[0][0]] + [g[1:] for g, _ in run[1:]])
    return [(merged, run[-1][1])] + pieces[upto + 1 :]


def monitor_step(exp: Experiment) -> float:
    """Largest spacing of the samples on which constraint residuals are checked.

    A residual excursion (driven by terrain, inputs, impulses) decays at the
    formulation's stabilization rates (α, β, γ, σ): samples ``1 / (4 max rate)``
    apart see at least ~78 % of its peak, whatever the output step. Measured: a
    2D wheel crossing a bump with γ = 1 reaches max |N| = 0.084 between two
    outputs 5 s apart, which saw 6.4e-5. 0 (outputs only) without stabilization
    gains or constraints.
    """
    eom = exp.fos.eom
    if not (eom.H.numel() or eom.N.numel()):
        return 0.0
    rates = [exp.params[g] for g in exp.fos.gain_names if exp.params.get(g, 0.0) > 0]
    return 1.0 / (4.0 * max(rates)) if rates else 0.0


def _refine(seg: np.ndarray, monitor: float) -> tuple[np.ndarray, np.ndarray]:
    """The chunk's output times with monitor samples in between (every interval split
    evenly so that no two samples are more than ``monitor`` apart), and the mask of
    output times."""
    if monitor <= 0 or len(seg) < 2 or np.max(np.diff(seg)) <= monitor:
        return seg, np.ones(len(seg), bool)
    k = np.maximum(1, np.ceil(np.diff(seg) / monitor).astype(int))
    parts = [np.linspace(a, b, n + 1)[:-1] for a, b, n in zip(seg[:-1], seg[1:], k, strict=True)]
    fine = np.concatenate([*parts, seg[-1:]])
    is_out = np.zeros(len(fine), bool)
    is_out[np.concatenate([[0], np.cumsum(k)])] = True
    fine[is_out] = seg  # output times exactly as given
    return fine, is_out


def _append(times: list, states: list, fine, is_out, X, bad: dict | None) -> None:
    """Keep the output samples of a chunk (its first sample is the previous one's end);
    after a failed check, those up to the offending sample, and that sample itself."""
    keep = len(fine)
    if bad:
        keep = int(bad.pop("index")) + 1
    sel = is_out[:keep].copy()
    sel[0] = False
    if bad:
        sel[keep - 1] = keep > 1
    times.append(fine[:keep][sel])
    states.append(X[:keep][sel])


def _keep_partial(exp: Experiment, fine, is_out, partial, p, times: list,
                  states: list) -> None:
    """Samples an integrator reached before it failed join the kept trajectory,
    trimmed by the same residual and finiteness checks as a whole chunk."""
    if partial is None:
        return
    P = np.asarray(partial, float)[: len(fine)]
    if P.ndim != 2 or len(P) < 2 or P.shape[1] != exp.fos.nx + 2:
        return
    n = len(P)
    bad = _check(exp, fine[:n], P, p)
    if not bad:  # the last sample reached counts, output time or not
        bad = {"index": n - 1}
    _append(times, states, fine[:n], is_out[:n], P, bad)


def _check(exp: Experiment, seg, X, p) -> dict | None:
    """Diagnostics when the chunk produced NaN or constraint residuals past the limit."""
    finite = np.all(np.isfinite(X), axis=1)
    if not np.all(finite):
        k = int(np.argmin(finite))
        return {"message": "non-finite state", "t": float(seg[k]), "index": max(k - 1, 0),
                "state": dict(zip(exp.fos.state_names, X[max(k - 1, 0)].tolist(),
                                  strict=False))}
    H, N = exp.loop.mapped("residuals", X.shape[0])(seg, X.T, p)
    first = []  # (first sample past the limit, kind, residual matrix)
    for kind, R in (("holonomic", np.abs(np.array(H))), ("nonholonomic", np.abs(np.array(N)))):
        past = np.where(np.max(R, axis=0) > exp.max_residual)[0] if R.size else []
        if len(past):
            first.append((int(past[0]), kind, R))
    if first:
        k, kind, R = min(first, key=lambda f: f[0])
        j = int(np.argmax(R[:, k]))
        signed = np.array(H if kind == "holonomic" else N)
        return {
            "message": f"{kind} constraint residual exceeded {exp.max_residual:g}",
            "t": float(seg[k]),
            "index": k,
            "residual": f"{kind}[{j}]",
            "value": float(signed[j, k]),
            "state": dict(zip(exp.fos.state_names, X[k].tolist(), strict=False)),
        }
    return None


def evaluate_outputs(exp: Experiment, t: np.ndarray, X: np.ndarray, p: np.ndarray) -> Trajectory:
    """Inputs, multipliers, residuals, energy and references along (t, X)."""
    fos, loop = exp.fos, exp.loop
    n = len(t)
    H, N, E, L = loop.mapped("outputs", n)(t, X.T, p)
    U = np.array(loop.mapped("u", n)(t, X.T, p)).T.reshape(n, fos.nu)
    ref = {}
    if loop.reference:
        vals = loop.mapped("reference", n)(t, p)
        vals = vals if isinstance(vals, (list, tuple)) else [vals]
        ref = {k: np.array(v).ravel() for k, v in zip(loop.reference, vals, strict=True)}
    eom = fos.eom
    nx = fos.nx
    units = output_units(fos, list(ref))
    return Trajectory(
        t=t,
        state=X[:, :nx],
        state_names=list(fos.state_names),
        state_units=list(fos.state_units),
        inputs=U,
        input_names=list(fos.input_names),
        multipliers=np.array(L).T.reshape(n, -1) if eom.n_multipliers else None,
        multiplier_names=fos.multiplier_names,
        residuals_holonomic=np.array(H).T.reshape(n, -1) if eom.H.numel() else None,
        holonomic_names=[c.name for c in eom.system.holonomic],
        residuals_nonholonomic=np.array(N).T.reshape(n, -1) if eom.N.numel() else None,
        nonholonomic_names=[c.name for c in eom.system.nonholonomic],
        energy=np.array(E).ravel(),
        work_input=X[:, nx],
        work_dissipated=X[:, nx + 1],
        reference=ref,
        metadata={"model": exp.model.name, "formulation": fos.formulation},
        input_units=units["input"],
        multiplier_units=units["multipliers"] if eom.n_multipliers else [],
        holonomic_units=units["holonomic"],
        nonholonomic_units=units["nonholonomic"],
        reference_units=units["reference"],
    )

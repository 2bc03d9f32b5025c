"""Beyond the thesis (issue 20): the optimal disk offset against the thesis' hand-timed
Dubins schedules (Table 5.2), from ``dde optimize``'s replayed run.

Every number of the optimal row comes from the replay of the optimum by ``dde run``
(CVODES, ``results/<name>/replay/trajectory.h5``), not from the optimizer; the
optimizer's statistics are read from ``results/<name>/optimization.h5``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from dde.figures.base import (
    Comparison,
    Outcome,
    fmt,
    input_effort,
    load,
    optimize_record,
    register,
)
from dde.figures.style import label, panels, save
from dde.io.summary import to_markdown

UNCORR = "fig-5.6-sfeir-dubins-uncorrected"
CORR = "fig-5.6-sfeir-dubins-corrected"
OPTIMAL = "ext-optimal-sfeir-table-5.2"
REPLAY = f"{OPTIMAL}/replay"
GOAL = (10.0, 10.0, 0.0)
D_BOUND = 0.525552  # the thesis schedules' |d| on the arcs (fig-5.6 d_turn)
ASSUMED = ["the optimal run keeps the corrected run's vehicle, spin law and kp_d; its d loop "
           "is critically damped (kd_d = 800 N·s/m, see the spec)",
           "T = 214.06 s (the corrected plan's arrival); |d_d|, |d| ≤ 0.525552 m",
           "effort = ∫ τ_d² dt up to the arrival (the planned arrival for the schedules, T "
           "for the optimum): the integrator's quadrature of each run (less the smooth "
           "tail after a schedule's planned arrival)"]


def _row(name: str, tr, t_end: float, effort: float) -> dict:
    m = tr.t <= t_end + 1e-9
    pose = np.array([np.interp(t_end, tr.t, tr.column(c)) for c in ("x", "y", "theta")])
    return {"schedule": name,
            "endpoint_error_m": float(np.hypot(pose[0] - GOAL[0], pose[1] - GOAL[1])),
            "effort": effort,
            "max_abs_d_m": float(np.max(np.abs(tr.column("d")[m]))),
            "orientation_error_rad": float(abs(np.angle(np.exp(1j * (pose[2] - GOAL[2]))))),
            "t_end_s": float(t_end)}


@register("ext-optimal-table-5.2", "Beyond the thesis: the optimal d_d(t) (direct collocation, "
          "dde optimize) against the uncorrected and corrected schedules of Table 5.2; "
          "endpoint errors from the replay by dde run", [UNCORR, CORR, REPLAY])
def optimal_table(results: Path, out: Path) -> Outcome:
    rows = []
    for name, run in (("uncorrected", UNCORR), ("corrected", CORR)):
        tr, _ = load(results, run)
        arrival = float(tr.reference["plan_arrival"][0])
        rows.append(_row(name, tr, arrival, input_effort(results, run, tr, "tau_d", arrival)))
    tr, _ = load(results, REPLAY)
    rows.append(_row("optimal", tr, float(tr.t[-1]), input_effort(results, REPLAY, tr, "tau_d")))
    df = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    # the csv has exactly the columns; the markdown adds heading error and T
    df[["schedule", "endpoint_error_m", "effort", "max_abs_d_m"]].to_csv(
        out / "ext-optimal-table-5.2.csv", index=False)
    md = to_markdown(df)
    (out / "ext-optimal-table-5.2.md").write_text(md + "\n")
    opt, corr = rows[2], rows[1]
    stats = optimize_record(results, OPTIMAL)
    ok = opt["endpoint_error_m"] <= 0.01 and opt["max_abs_d_m"] <= D_BOUND + 1e-9
    match = stats.get("replay_position_error", float("nan"))
    return Outcome(
        [out / "ext-optimal-table-5.2.csv", out / "ext-optimal-table-5.2.md"],
        [Comparison("endpoint error, corrected schedule", "0.168 m (thesis)",
                    f"{fmt(corr['endpoint_error_m'], 3)} m"),
         Comparison("endpoint error, optimal d_d(t) (replayed by dde run)", "≤ 0.01 m (issue)",
                    f"{fmt(opt['endpoint_error_m'], 3)} m"),
         Comparison("max |d|, optimal", f"≤ {D_BOUND} m", f"{fmt(opt['max_abs_d_m'], 4)} m"),
         Comparison("IPOPT", "—", f"{stats.get('status', '?')}, {stats.get('iterations', '?')} "
                    f"iterations, {fmt(stats.get('solve_s', float('nan')), 3)} s; replay vs "
                    f"optimizer endpoint {fmt(match, 3)} m")],
        verdict="target met" if ok else "target missed",
        reason="" if ok else "the replayed optimum misses 0.01 m or exceeds the bound on d",
        assumptions=ASSUMED,
        table_md=md,
    )


@register("fig-ext-optimal-5.2", "Beyond the thesis: paths and disk offsets of the optimal "
          "d_d(t) and the thesis' schedules (Table 5.2 problem)", [UNCORR, CORR, REPLAY])
def optimal_figure(results: Path, out: Path) -> Outcome:
    runs = []
    for name, run in (("uncorrected", UNCORR), ("corrected", CORR)):
        tr, _ = load(results, run)
        runs.append((name, tr, float(tr.reference["plan_arrival"][0])))
    tr, _ = load(results, REPLAY)
    runs.append(("optimal (replayed)", tr, float(tr.t[-1])))
    fig, (a, b) = panels(2, "Beyond the thesis — optimal disk offset for the Table 5.2 "
                         "Dubins problem", size=(5.6, 4.6))
    for name, tr, t_end in runs:
        m = tr.t <= t_end + 1e-9
        a.plot(tr.column("x")[m], tr.column("y")[m], label=name)
        b.plot(tr.t[m], tr.column("d")[m], label=name)
    a.plot(GOAL[0], GOAL[1], "k*", ms=10, label="goal (10, 10)")
    a.plot(0.0, 0.0, "ko", ms=5, label="start")
    a.set_aspect("equal")
    for v in (D_BOUND, -D_BOUND):
        b.axhline(v, color="k", ls=":", lw=0.8)
    label(a, "a", "paths to the arrival", "x [m]", "y [m]")
    label(b, "b", "disk offset d (dotted: bound)", "t [s]", "d [m]")
    f = save(fig, out / "fig-ext-optimal-5.2.png")
    err = _row("optimal", tr, float(tr.t[-1]), np.nan)["endpoint_error_m"]
    return Outcome([f], [Comparison("optimal endpoint error (replayed)", "≤ 0.01 m (issue)",
                                    f"{fmt(err, 3)} m")],
                   verdict="target met" if err <= 0.01 else
                   "target missed", assumptions=ASSUMED)



MIN_TIME = "ext-optimal-sfeir-min-time"
CRITERION_M = 1e-3  # issue 20: the replay reaches the optimizer's terminal pose within 1e-3 m


def _solves(info: dict) -> tuple[str, int]:
    """(how T was found, how many NLPs were solved) from an optimize.json: the fixed-T
    warm start and the free-T NLP of a direct search, the bisection's probes, and the
    NLPs of the mesh refinement and the terminal correction (every record after a
    rule's first is one, solved or not)."""
    search = info.get("search") or {}
    method = search.get("method", "bisection" if "bisection" in info else "fixed T")
    n = len(info.get("bisection", []))
    if search.get("fallback_from"):
        method = f"bisection (the free-T NLP failed: {search['direct']['status']})"
        n += 1  # the failed free-T NLP; its warm start is the bisection's first probe
    elif method == "direct":
        n = 1 + int(bool((search.get("warm_start") or {}).get("iterations")))
        method = "one NLP with T free" + (", from the fixed-T optimum"
                                          if search.get("warm_start") else "")
    n = max(n, 1)
    n += len(info.get("refine", [])[1:]) + len(info.get("correction", [])[1:])
    return method, n


@register("ext-optimal-min-time", "Beyond the thesis: the minimum-time variant of the Table 5.2 "
          "problem (T a decision of the collocation NLP, dde optimize), against the fixed-T "
          "optimum; endpoint errors from the replays by dde run",
          [REPLAY, f"{MIN_TIME}/replay"])
def min_time_table(results: Path, out: Path) -> Outcome:
    rows = []
    for name, folder in (("fixed T (214.06 s)", OPTIMAL), ("minimum time", MIN_TIME)):
        tr, _ = load(results, f"{folder}/replay")
        row = _row(name, tr, float(tr.t[-1]),
                   input_effort(results, f"{folder}/replay", tr, "tau_d"))
        info = optimize_record(results, folder)
        row["replay_vs_optimizer_m"] = info.get("replay_vs_optimizer_terminal_max", np.nan)
        row["search"], row["ipopt_solves"] = _solves(info)
        lo, _ = info.get("bisection_bracket", [np.nan, np.nan])
        row["bracket_low_s"] = lo
        row["bracket_low_status"] = next((p["status"] for p in info.get("bisection", [])
                                          if p["t_final"] == lo), "")
        row["intervals"] = info.get("intervals", np.nan)
        row["refine_rounds"] = len(info.get("refine", [])[1:])
        row["correction_rounds"] = len(info.get("correction", [])[1:])
        rows.append(row)
    df = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / "ext-optimal-min-time.csv", index=False)
    md = to_markdown(df)
    (out / "ext-optimal-min-time.md").write_text(md + "\n")
    fixed, fast = rows
    ok = (fast["endpoint_error_m"] <= CRITERION_M and fast["max_abs_d_m"] <= D_BOUND + 1e-9
          and fast["t_end_s"] < fixed["t_end_s"])
    found = (f"{fast['search']}, {fast['ipopt_solves']} NLPs, {fast['intervals']} intervals"
             if np.isnan(fast["bracket_low_s"]) else
             f"{fast['search']}; not solved at {fmt(fast['bracket_low_s'], 5)} s: "
             f"{fast['bracket_low_status'] or 'the lower bound'}")
    return Outcome(
        [out / "ext-optimal-min-time.csv", out / "ext-optimal-min-time.md"],
        [Comparison("arrival time", f"< {fmt(fixed['t_end_s'], 5)} s (the fixed-T problem)",
                    f"{fmt(fast['t_end_s'], 5)} s ({found})"),
         Comparison("endpoint error, minimum time (replayed by dde run)",
                    f"≤ {CRITERION_M:g} m (issue)", f"{fmt(fast['endpoint_error_m'], 3)} m"),
         Comparison("max |d|, minimum time", f"≤ {D_BOUND} m", f"{fmt(fast['max_abs_d_m'], 4)} m")],
        verdict="target met" if ok else "target missed",
        reason="" if ok else "the replayed minimum-time optimum misses 1e-3 m, exceeds the "
               "bound on d, or is not faster than the fixed-T optimum",
        assumptions=ASSUMED + ["minimum time, regularized: T a decision of one NLP "
                               "(objective T + 1e-4 ∫τ_d² dt + 30 ∫ḋ_d² dt, T the minimum of "
                               "that objective, not of T alone), started from the spec's "
                               "guess; |d| backed off 1 mm in the NLP (the replay held to "
                               "0.525552 m); the mesh refined where the replay's defects "
                               "reach the goal (optimize.refine) only if the replay misses "
                               "the spec's tolerance"],
        table_md=md,
    )


D_SWEEP = "ext-optimal-sfeir-d-bound"
D_KEY = "optimize.bounds.d"


def _d_max(cell) -> float:
    """The swept bound [−d_max, d_max] of a table cell (a list, or its JSON text)."""
    pair = json.loads(cell) if isinstance(cell, str) else list(cell)
    return float(max(abs(float(pair[0])), abs(float(pair[1]))))


@register("fig-ext-optimal-d-bound", "Beyond the thesis: the optimal d_d(t) of the Table 5.2 "
          "problem against the bound on d (a sweep of dde optimize): effort and the replayed "
          "endpoint error", [f"sweeps/{D_SWEEP}"])
def d_bound_figure(results: Path, out: Path) -> Outcome:
    from dde.figures.sweeps import load_sweep

    df = load_sweep(results, D_SWEEP)
    df = df.assign(d_max=[_d_max(c) for c in df[D_KEY]]).sort_values("d_max")
    ok = df[df["status"] == "ok"]
    fig, (a, b) = panels(2, "Beyond the thesis — optimal d_d(t) for the Table 5.2 problem "
                         "against the bound |d| ≤ d_max", size=(5.4, 3.8))
    a.plot(ok["d_max"], ok["objective"], "o-", label="optimizer: 1e-6 ∫τ_d² dt")
    if "replay_effort" in ok:
        a.plot(ok["d_max"], ok["replay_effort"], "s", mfc="none",
               label="replay (dde run, CVODES)")
    b.semilogy(ok["d_max"], ok["replay_position_error"], "o-",
               label="replayed endpoint error")
    b.axhline(CRITERION_M, color="k", ls=":", label="1e-3 m (issue 20)")
    bad = df[df["status"] != "ok"]
    for _, row in bad.iterrows():
        a.axvline(row["d_max"], color="C3", ls="--", lw=0.8, label=f"no optimum ({row['status']})")
    label(a, "a", "effort of the optimum", "d_max [m]", "1e-6 ∫τ_d² dt [N²·s]")
    label(b, "b", "replayed distance from the goal", "d_max [m]", "error [m]")
    f = save(fig, Path(out) / "fig-ext-optimal-d-bound.png")
    comps = [Comparison(f"optimum at d_max = {r['d_max']:g} m", "—",
                        f"effort {fmt(r['objective'], 4)}, {int(r['ipopt_iterations'])} IPOPT "
                        f"iterations, replayed endpoint error "
                        f"{fmt(r['replay_position_error'], 3)} m")
                 for _, r in ok.iterrows()]
    comps.append(Comparison("points solved", "—", f"{len(ok)} of {len(df)}"))
    return Outcome([f], comps, verdict="new result",
                   reason="the thesis poses no optimization: how much effort the bound on "
                          "d costs (a tighter bound means a wider turning radius)",
                   assumptions=ASSUMED[:1] + ["|d_d| ≤ 1 m; |d| ≤ d_max swept"])

"""Beyond the thesis (issue 20): the optimal disk-offset set-point d_d(t) that keeps the
heading of the rough-terrain vehicle over the Fig. 5.13 bump, against the thesis' open-
loop correction and the uncorrected run, from ``dde optimize``'s replayed run.

Every number of a schedule's row comes from its run by ``dde run`` (CVODES): for the
optimum, the replay ``results/ext-optimal-rough-bump/replay/trajectory.h5`` over the
whole 50 s, not the optimizer; the optimizer's statistics and its agreement with the
replay are read from ``results/ext-optimal-rough-bump/optimize.json``.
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

UNCORR = "fig-5.13-rough-bump-uncorrected"
CORR = "fig-5.13-rough-bump-corrected"
OPTIMAL = "ext-optimal-rough-bump"
REPLAY = f"{OPTIMAL}/replay"
TARGET_RATIO = 1e-3  # issue 20: replayed final heading change ≤ 0.1 % of the uncorrected
AGREEMENT = 1e-3  # issue 20: the replay reaches the optimizer's objective within 1e-3
ASSUMED = ["vehicle, terrain, spin law and d loop of fig-5.13-rough-bump-uncorrected (5.43, "
           "kp_d = 10000 N/m, kd_d = 100 N·s/m); only d_d(t) is chosen",
           "optimized over the window [3.5, 10.5] s around the bump (the spec's controller, "
           "d_d = 0, before and after it); at 10.5 s θ = θ̇ = d = ḋ = β = β̇ = 0; "
           "objective 100 ∫ d_d² dt + 1e-3 ∫ τ_d² dt over the window",
           "effort = ∫ τ_d² dt over the whole 50 s run, for every schedule (the integrator's "
           "quadrature)"]


def _row(name: str, tr, effort: float) -> dict:
    theta, d = tr.column("theta"), tr.column("d")
    return {"schedule": name,
            "final_heading_change_rad": float(theta[-1] - theta[0]),
            "effort": effort,
            "max_abs_d_m": float(np.max(np.abs(d))),
            "heading_peak_rad": float(np.max(np.abs(theta - theta[0]))),
            "t_end_s": float(tr.t[-1])}


RUNS = (("uncorrected", UNCORR), ("corrected", CORR), ("optimal", REPLAY))


def _runs(results: Path):
    return [(name, *load(results, run)) for name, run in RUNS]


def _rows(results: Path, runs) -> list[dict]:
    folders = dict(RUNS)
    return [_row(name, tr, input_effort(results, folders[name], tr, "tau_d"))
            for name, tr, _ in runs]


def heading_agreement(results: Path, replay) -> float:
    """|θ_replay − θ_optimizer| at the window's end: the problem's objective (keep the
    heading) as the replay reaches it against what the optimizer reports (its last mesh
    state in optimization.h5); NaN without the file."""
    import h5py

    try:
        with h5py.File(results / OPTIMAL / "optimization.h5", "r") as f:
            names = json.loads(f["mesh/state"].attrs["names"])
            t_end = float(f["mesh/t"][-1])
            theta_opt = float(f["mesh/state"][-1, names.index("theta")])
    except (OSError, KeyError, ValueError):
        return float("nan")
    return float(abs(np.interp(t_end, replay.t, replay.column("theta")) - theta_opt))


def _judge(rows: list[dict], agree: float) -> tuple[bool, float]:
    """(target met, |Δθ_opt| / |Δθ_uncorr|): 0.1 % and the heading agreement."""
    ratio = abs(rows[2]["final_heading_change_rad"]) / abs(rows[0]["final_heading_change_rad"])
    return bool(ratio <= TARGET_RATIO and agree <= AGREEMENT), ratio


@register("ext-optimal-rough-bump", "Beyond the thesis: the optimal d_d(t) keeping the heading "
          "over the Fig. 5.13 bump (direct collocation over a window, dde optimize) against "
          "the thesis' open-loop correction; heading changes from the replay by dde run",
          [UNCORR, CORR, REPLAY])
def optimal_bump_table(results: Path, out: Path) -> Outcome:
    runs = _runs(results)
    rows = _rows(results, runs)
    df = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    # the csv has exactly the columns; the markdown adds the peak and the horizon
    df[["schedule", "final_heading_change_rad", "effort", "max_abs_d_m"]].to_csv(
        out / "ext-optimal-rough-bump.csv", index=False)
    md = to_markdown(df)
    (out / "ext-optimal-rough-bump.md").write_text(md + "\n")
    stats = optimize_record(results, OPTIMAL)
    agree = heading_agreement(results, runs[2][1])
    ok, ratio = _judge(rows, agree)
    uncorr, corr, opt = rows
    corr_pct = 100 * abs(corr["final_heading_change_rad"]) / abs(
        uncorr["final_heading_change_rad"])
    limit = TARGET_RATIO * abs(uncorr["final_heading_change_rad"])
    return Outcome(
        [out / "ext-optimal-rough-bump.csv", out / "ext-optimal-rough-bump.md"],
        [Comparison("final heading change, uncorrected (d = 0)", "—",
                    f"{fmt(uncorr['final_heading_change_rad'], 4)} rad"),
         Comparison("final heading change, thesis' open-loop correction", "—",
                    f"{fmt(corr['final_heading_change_rad'], 3)} rad "
                    f"({fmt(corr_pct, 3)} %)"),
         Comparison("final heading change, optimal d_d(t) (replayed by dde run over 50 s)",
                    f"≤ 0.1 % of the uncorrected: {fmt(limit, 3)} rad (issue 20)",
                    f"{fmt(opt['final_heading_change_rad'], 3)} rad "
                    f"({fmt(100 * ratio, 3)} %)"),
         Comparison("heading at the window end, replay vs optimizer",
                    f"≤ {AGREEMENT:g} rad (issue 20)", f"{fmt(agree, 3)} rad"),
         Comparison("every terminal state at the window end (θ, θ̇, d, ḋ, β, β̇), replay vs "
                    "optimizer", "—",
                    f"max {fmt(stats.get('replay_vs_optimizer_terminal_max', float('nan')), 3)}"
                    " (SI units)"),
         Comparison("IPOPT", "—", f"{stats.get('status', '?')}, {stats.get('iterations', '?')} "
                    f"iterations, {fmt(stats.get('solve_s', float('nan')), 3)} s, "
                    f"{stats.get('n_variables', '?')} variables; objective "
                    f"{fmt(stats.get('objective', float('nan')), 4)} (replay "
                    f"{fmt(stats.get('replay_effort', float('nan')), 4)})")],
        verdict="target met" if ok else "target missed",
        reason=(f"the replayed optimum keeps {fmt(100 * ratio, 3)} % of the uncorrected "
                "heading change (target 0.1 %)" if ok else
                f"the replayed optimum keeps {fmt(100 * ratio, 3)} % of the uncorrected heading "
                f"change (target 0.1 %), heading replay vs optimizer {fmt(agree, 3)} rad "
                f"(target {AGREEMENT:g})"),
        assumptions=ASSUMED,
        table_md=md,
    )


@register("fig-ext-optimal-rough-bump", "Beyond the thesis: heading and disk offset over the "
          "Fig. 5.13 bump, uncorrected, the thesis' open-loop correction and the optimal "
          "d_d(t) (replayed by dde run)", [UNCORR, CORR, REPLAY])
def optimal_bump_figure(results: Path, out: Path) -> Outcome:
    runs = _runs(results)
    stats = optimize_record(results, OPTIMAL)
    names = {"uncorrected": "uncorrected (d_d = 0)", "corrected": "thesis' open-loop correction",
             "optimal": "optimal d_d(t) (replayed)"}
    fig, (a, b, c) = panels(3, "Beyond the thesis — thesis Fig. 5.13 bump: the optimal disk "
                            "offset that keeps the heading", ncols=3, size=(4.4, 3.6))
    for name, tr, _ in runs:
        theta = tr.column("theta") - tr.column("theta")[0]
        a.plot(tr.t, theta, label=names[name])
        line, = b.plot(tr.t, tr.column("d"), label=f"d, {name}")
        if name != "uncorrected" and "d_desired" in tr.reference:
            b.plot(tr.t, tr.reference["d_desired"], "--", color=line.get_color(), lw=0.9,
                   label=f"d_d, {name}")
        c.semilogy(tr.t, np.maximum(np.abs(theta), 1e-12), label=names[name])
    uncorr = runs[0][1].column("theta")
    limit = TARGET_RATIO * abs(uncorr[-1] - uncorr[0])
    c.axhline(limit, color="k", ls=":", label="0.1 % of the uncorrected change (issue 20)")
    c.set_ylim(1e-9, 1.0)
    w0, w1 = stats.get("window_start"), stats.get("window_end")
    if w0 is not None and w1 is not None:
        for ax in (a, b, c):
            ax.axvspan(w0, w1, color="0.93", zorder=0,
                       label="optimized window" if ax is a else None)
    b.set_xlim(2.0, 16.0)
    label(a, "a", "heading change θ − θ(0)", "time t [s]", "θ − θ(0) [rad]")
    label(b, "b", "disk offset d (solid) and set-point d_d (dashed)", "time t [s]", "d [m]")
    label(c, "c", "|θ − θ(0)| (log scale)", "time t [s]", "|θ − θ(0)| [rad]")
    f = save(fig, out / "fig-ext-optimal-rough-bump.png")
    rows = _rows(results, runs)
    ok, ratio = _judge(rows, heading_agreement(results, runs[2][1]))
    return Outcome([f], [Comparison("optimal final heading change (replayed)",
                                    "≤ 0.1 % of the uncorrected (issue 20)",
                                    f"{fmt(rows[2]['final_heading_change_rad'], 3)} rad "
                                    f"({fmt(100 * ratio, 3)} %)")],
                   verdict="target met" if ok else "target missed",
                   reason="" if ok else "the replayed optimum keeps more than 0.1 % of the "
                   "uncorrected heading change, or the replay's heading leaves the "
                   "optimizer's by more than 1e-3 rad", assumptions=ASSUMED)

"""Beyond the thesis (issue 19 part 3): the Monte-Carlo study of Dubins-path following by
the 13-coordinate rough-terrain vehicle (docs/extensions.md, "Monte Carlo").

Random Dubins problems (goal within 30 m of the start, turning radius drawn from the
vehicle's feasible range) over random rough fields (``random_bumps``), closed loop (LQR
through τ_d, τ_α, ``experiments/sweeps/ext-montecarlo-lqr.yaml``) against the thesis'
open-loop schedule (``rough_dubins``, ``experiments/sweeps/ext-montecarlo-open.yaml``;
the same goals and fields). Drawn from the two sweep tables, never simulating.

``ext-montecarlo`` (table) and ``fig-ext-montecarlo`` (figure): endpoint error, max
cross-track error, max heading error and success rate. A run succeeds when it finished
(status ``ok``: the solver stops a run whose constraint residual exceeds
``solver.max_residual``, and the table's ``max_abs_H``, ``max_abs_N`` are checked against
it too) and its endpoint error is at most :data:`ENDPOINT_OK` (issue 19). The closed
loop's errors are those of ``dde.control.tracking`` against its reference path; the
open loop's against its planned Dubins path up to the planned arrival. Once the full
study has run (``dde sweep experiments/sweeps/full/ext-montecarlo-{lqr,open}.yaml``, tables
``results/ext-montecarlo-{lqr,open}-full/``), both entries draw it instead.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from dde.figures.base import Comparison, Outcome, fmt, register
from dde.figures.style import label, panels, save
from dde.figures.sweeps import load_sweep

CLOSED, OPEN = "ext-montecarlo-lqr", "ext-montecarlo-open"
LOOPS = {"closed loop (LQR)": CLOSED, "open loop (thesis schedule)": OPEN}
ENDPOINT_OK = 0.2  # m, issue 19
SUCCESS_TARGET = 0.95  # closed loop, issue 19
DEFAULT_MAX_RESIDUAL = 1e-2  # dde.spec.schema: solver.max_residual
FIELD = "terrain.seed"
COLUMNS = ["loop", "field", "runs", "finished", "successes", "success_rate",
           "success_rate_ci95_low", "success_rate_ci95_high", "endpoint_error_median_m",
           "endpoint_error_max_m", "max_cross_track_median_m", "max_cross_track_max_m",
           "max_heading_error_median_rad", "max_heading_error_max_rad"]
ASSUMED = ["start pose (0, 0, 0); goal uniform in [-21, 21] m × [-21, 21] m (within 30 m), "
           "heading uniform in (-π, π); closed loop: turning radius uniform in [15, 20] m "
           "(steady-turn disk offset 0.84-0.63 m of the 1.25 m half axle at 1.3 m/s); open "
           "loop: the thesis' d_turn = 1 m (its probe measures ρ ≈ 12.5 m on the field "
           "levelled)",
           "fields: random_bumps, 40 Gaussian bumps 0.05-0.2 m high, σ 0.8-1.5 m, centres "
           "uniform in [-40, 40]² m, seeds 1, 2, 3; unknown to both controllers",
           "success: status ok (no constraint residual above solver.max_residual) and "
           f"endpoint error ≤ {ENDPOINT_OK} m at the (planned) arrival"]


def endpoint_column(df):
    """The endpoint error of each row: the closed loop's ``endpoint_error`` (at its
    reference's arrival), the open loop's ``position_error`` (at the planned arrival)."""
    for col in ("endpoint_error", "position_error"):
        if col in df:
            return df[col].astype(float)
    return df["status"].map(lambda _: float("nan"))


def success(df, max_residual: float = DEFAULT_MAX_RESIDUAL):
    """Boolean Series: finished, every constraint residual ≤ ``max_residual`` and the
    endpoint error ≤ :data:`ENDPOINT_OK` (NaN: not reached, counts as a failure)."""
    ok = df["status"] == "ok"
    for col in ("max_abs_H", "max_abs_N"):
        if col in df:
            ok &= df[col].astype(float).fillna(np.inf) <= max_residual
    return ok & (endpoint_column(df).fillna(np.inf) <= ENDPOINT_OK)


def max_residual_of(results: Path, name: str) -> float:
    """``solver.max_residual`` of the sweep's base spec (sweep.yaml), else the default."""
    try:
        from dde.io.store import read_capped  # a size cap, as for every record

        doc = yaml.safe_load(read_capped(Path(results) / name / "sweep.yaml"))
        return float(((doc.get("base_spec") or {}).get("solver") or {})
                     .get("max_residual", DEFAULT_MAX_RESIDUAL))
    except (OSError, ValueError, AttributeError, TypeError):
        return DEFAULT_MAX_RESIDUAL


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper–Pearson) confidence interval of a success rate k/n."""
    from scipy.stats import beta

    if n == 0:
        return float("nan"), float("nan")
    a = (1 - level) / 2
    lo = 0.0 if k == 0 else float(beta.ppf(a, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - a, k + 1, n - k))
    return lo, hi


def _stat(s, f) -> float:
    s = s.astype(float).dropna()
    return float(f(s)) if len(s) else float("nan")


def summary_rows(loop: str, df, max_residual: float) -> list[dict]:
    """One row per field and one for all fields (the columns :data:`COLUMNS`)."""
    rows = []
    fields = sorted(df[FIELD].unique()) if FIELD in df else []
    for field in [*fields, "all"]:
        part = df if field == "all" else df[df[FIELD] == field]
        good = success(part, max_residual)
        end = endpoint_column(part)
        cross = part.get("max_cross_track_error", end * np.nan)
        head = part.get("max_heading_error", end * np.nan)
        rows.append({"loop": loop, "field": str(field), "runs": len(part),
                     "finished": int((part["status"] == "ok").sum()),
                     "successes": int(good.sum()),
                     "success_rate": float(good.mean()) if len(part) else float("nan"),
                     **dict(zip(("success_rate_ci95_low", "success_rate_ci95_high"),
                                clopper_pearson(int(good.sum()), len(part)), strict=True)),
                     "endpoint_error_median_m": _stat(end, np.median),
                     "endpoint_error_max_m": _stat(end, np.max),
                     "max_cross_track_median_m": _stat(cross, np.median),
                     "max_cross_track_max_m": _stat(cross, np.max),
                     "max_heading_error_median_rad": _stat(head, np.median),
                     "max_heading_error_max_rad": _stat(head, np.max)})
    return rows


FULL_SUFFIX = "-full"  # the full study's sweeps (experiments/sweeps/full/)


def study_names(results: Path) -> dict[str, str]:
    """The sweeps drawn: the full study's (``<name>-full``) once both of its tables
    exist (``dde sweep experiments/sweeps/full/...``), else the reproduce sweeps'."""
    full = {lab: name + FULL_SUFFIX for lab, name in LOOPS.items()}
    have = all(any((Path(results) / n / f).is_file() for f in ("sweep.parquet", "sweep.csv"))
               for n in full.values())
    return full if have else dict(LOOPS)


def _tables(results: Path):
    return {lab: (load_sweep(results, name), max_residual_of(results, name))
            for lab, name in study_names(results).items()}


def _overall(rows: list[dict], loop: str) -> dict:
    return next(r for r in rows if r["loop"] == loop and r["field"] == "all")


def rate_verdict(k: int, n: int, target: float) -> str:
    """The verdict of a success-rate target by the report's rule (docs/reproduction.md):
    ``target met`` when the lower end of the rate's 95 % interval (Clopper–Pearson)
    meets it, ``consistent with the target`` when the interval still reaches it,
    ``target missed`` when its upper end is below it (or there are no runs)."""
    lo, hi = clopper_pearson(k, n)
    if n == 0 or hi < target:
        return "target missed"
    return "target met" if lo >= target else "consistent with the target"


def runs_to_decide(k: int, n: int, target: float, limit: int = 100_000) -> int | None:
    """How many runs at the measured rate k/n would decide the target: the smallest m ≥ n
    whose interval (at m·k/n successes, rounded down) lies wholly on one side of it; None
    for no runs, or beyond ``limit``. All succeeding against 95 %: 72."""
    if n == 0:
        return None
    rate = k / n
    low, high = n, None
    m = n
    while m <= limit:  # doubling, then bisection on the decided side
        lo, hi = clopper_pearson(int(np.floor(rate * m + 1e-9)), m)
        if lo >= target or hi < target:
            high = m
            break
        low, m = m, 2 * m
    if high is None:
        return None
    while high - low > 1:
        mid = (low + high) // 2
        lo, hi = clopper_pearson(int(np.floor(rate * mid + 1e-9)), mid)
        if lo >= target or hi < target:
            high = mid
        else:
            low = mid
    lo, hi = clopper_pearson(int(np.floor(rate * low + 1e-9)), low)
    return low if (lo >= target or hi < target) else high


def _verdict(rows: list[dict]) -> tuple[str, list[Comparison]]:
    closed, opened = (_overall(rows, lab) for lab in LOOPS)
    verdict = rate_verdict(int(closed["successes"]), int(closed["runs"]), SUCCESS_TARGET)
    comps = [
        Comparison("success rate (endpoint ≤ 0.2 m, no residual above max_residual)",
                   f"issue 19: ≥ {SUCCESS_TARGET:.0%} closed loop",
                   f"closed loop {closed['successes']}/{closed['runs']} = "
                   f"{closed['success_rate']:.0%} (95 % interval "
                   f"{closed['success_rate_ci95_low']:.0%}–"
                   f"{closed['success_rate_ci95_high']:.0%}); open loop "
                   f"{opened['successes']}/{opened['runs']} = {opened['success_rate']:.0%} "
                   f"({opened['success_rate_ci95_low']:.0%}–"
                   f"{opened['success_rate_ci95_high']:.0%})"),
        Comparison("endpoint error, median / max", "—",
                   f"closed {fmt(closed['endpoint_error_median_m'], 3)} / "
                   f"{fmt(closed['endpoint_error_max_m'], 3)} m; open "
                   f"{fmt(opened['endpoint_error_median_m'], 3)} / "
                   f"{fmt(opened['endpoint_error_max_m'], 3)} m"),
        Comparison("max cross-track error, median / max", "—",
                   f"closed {fmt(closed['max_cross_track_median_m'], 3)} / "
                   f"{fmt(closed['max_cross_track_max_m'], 3)} m; open (to its plan) "
                   f"{fmt(opened['max_cross_track_median_m'], 3)} / "
                   f"{fmt(opened['max_cross_track_max_m'], 3)} m"),
        Comparison("max heading error, median / max", "—",
                   f"closed {fmt(closed['max_heading_error_median_rad'], 3)} / "
                   f"{fmt(closed['max_heading_error_max_rad'], 3)} rad; open "
                   f"{fmt(opened['max_heading_error_median_rad'], 3)} / "
                   f"{fmt(opened['max_heading_error_max_rad'], 3)} rad"),
    ]
    return verdict, comps


def _reason(verdict: str, rows: list[dict]) -> str:
    closed = _overall(rows, next(iter(LOOPS)))
    k, n = int(closed["successes"]), int(closed["runs"])
    interval = (f"95 % interval of the rate {closed['success_rate_ci95_low']:.0%}–"
                f"{closed['success_rate_ci95_high']:.0%}")
    need = runs_to_decide(k, n, SUCCESS_TARGET)
    decide = (f"; at this rate {need} runs would decide it" if need is not None else
              "; at this rate (the target itself, or too close to it) no affordable number "
              "of runs decides it")
    if verdict == "target met":
        return ("beyond the thesis: Section 5.2 applies open-loop schedules only; measured on "
                f"{n} runs ({interval}, its lower end ≥ {SUCCESS_TARGET:.0%})")
    if verdict == "consistent with the target":
        return (f"consistent with the target on {n} runs: {k}/{n} succeeded, but the "
                f"{interval} reaches below {SUCCESS_TARGET:.0%}{decide} (the 300-run study "
                "is experiments/sweeps/full/)")
    return (f"closed-loop success {k}/{n} is below {SUCCESS_TARGET:.0%} ({interval}; runs "
            "that end before their arrival, as with QUICK horizons, have no endpoint and "
            "count as failures)")


@register("ext-montecarlo", "Beyond the thesis: Monte-Carlo study, random Dubins problems × "
          "random rough fields, closed loop (LQR) against the thesis' open-loop schedule: "
          "success rate, endpoint, cross-track and heading errors",
          [f"sweeps/{CLOSED}", f"sweeps/{OPEN}"])
def montecarlo_table(results: Path, out: Path) -> Outcome:
    import pandas as pd

    from dde.figures.tables import to_markdown

    rows = [r for lab, (df, res) in _tables(results).items()
            for r in summary_rows(lab, df, res)]
    table = pd.DataFrame(rows, columns=COLUMNS)
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "ext-montecarlo.csv", index=False)
    md = to_markdown(table)
    (out / "ext-montecarlo.md").write_text(md + "\n")
    verdict, comps = _verdict(rows)
    return Outcome([out / "ext-montecarlo.csv", out / "ext-montecarlo.md"], comps,
                   verdict=verdict, reason=_reason(verdict, rows), assumptions=ASSUMED,
                   table_md=md)


def _ecdf(ax, values, color: str, lab: str) -> None:
    v = np.sort(np.asarray(values, float)[np.isfinite(values)])
    if len(v):
        ax.step(v, np.arange(1, len(v) + 1) / len(v), where="post", color=color, label=lab)


@register("fig-ext-montecarlo", "Beyond the thesis: Monte-Carlo study of Dubins-path "
          "following over random rough fields: distributions of endpoint, cross-track and "
          "heading errors and success rates, closed loop against open loop",
          [f"sweeps/{CLOSED}", f"sweeps/{OPEN}"])
def montecarlo_figure(results: Path, out: Path) -> Outcome:
    tables = _tables(results)
    rows = [r for lab, (df, res) in tables.items() for r in summary_rows(lab, df, res)]
    fig, (a, b, c, d) = panels(4, "Monte Carlo — random Dubins problems over random rough "
                                  "fields: closed loop (LQR) vs the thesis' open-loop schedule",
                               ncols=2)
    colors = dict(zip(LOOPS, ("C0", "C3"), strict=True))
    for lab, (df, _) in tables.items():
        end = endpoint_column(df).to_numpy()
        _ecdf(a, end, colors[lab], lab)
        _ecdf(b, df.get("max_cross_track_error", end * np.nan), colors[lab], lab)
        _ecdf(c, df.get("max_heading_error", end * np.nan), colors[lab], lab)
    a.axvline(ENDPOINT_OK, color="k", ls=":", label=f"success bound {ENDPOINT_OK} m")
    for ax in (a, b, c):
        ax.set_xscale("log")
        ax.set_ylim(0, 1.02)
    label(a, "a", "endpoint error at the arrival", "endpoint error [m]", "fraction of runs")
    label(b, "b", "max cross-track error", "max cross-track error [m]", "fraction of runs")
    label(c, "c", "max heading error", "max heading error [rad]", "fraction of runs")
    fields = [r["field"] for r in rows if r["loop"] == next(iter(LOOPS))]
    x = np.arange(len(fields))
    for k, lab in enumerate(LOOPS):
        mine = [r for r in rows if r["loop"] == lab]
        rate = np.array([r["success_rate"] for r in mine])
        err = np.array([[r["success_rate"] - r["success_rate_ci95_low"] for r in mine],
                        [r["success_rate_ci95_high"] - r["success_rate"] for r in mine]])
        d.bar(x + (k - 0.5) * 0.38, rate, 0.38, yerr=np.nan_to_num(err), capsize=3,
              color=colors[lab], label=f"{lab} (95 % interval)")
    d.axhline(SUCCESS_TARGET, color="k", ls=":", label=f"target {SUCCESS_TARGET:.0%} (closed)")
    d.set_xticks(x, [f"field {f}" if f != "all" else "all" for f in fields])
    d.set_ylim(0, 1.05)
    label(d, "d", "success rate (endpoint ≤ 0.2 m, no residual breach)", "rough field",
          "success rate [-]")
    f = save(fig, Path(out) / "fig-ext-montecarlo.png")
    verdict, comps = _verdict(rows)
    return Outcome([f], comps, verdict=verdict, reason=_reason(verdict, rows),
                   assumptions=ASSUMED)

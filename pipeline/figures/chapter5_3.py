"""Thesis Section 5.3: the simplified 3D model under LQR (Figs. 5.14–5.20, Table 5.3 runs).

Every figure overlays the thesis' frozen-time gains (solid) and the true time-varying
LQR from the Riccati differential equation 3.47 (dashed); where a disturbance is
involved, the raw jump (Baumgarte pulls the constraints back) and the consistent one
(velocities re-projected onto N1–N3) are both drawn. Figures read HDF5 only; the
metrics are recomputed from the stored trajectories by the model's ``metrics``.
``table-5.3-controllability`` is linear algebra on the model (no simulation).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from dde.figures.base import Comparison, Outcome, fmt, load, register
from dde.figures.style import label, panels, save
from dde.io.summary import to_markdown

P = "fig-5.{}-simplified3d-{}"
LINE = P.format(14, "line")
LINE_B = P.format(15, "line-beta")
LINE_ZB = P.format(17, "line-z-beta")
CIRCLE = P.format(19, "circle")
CIRCLE_B = P.format(20, "circle-beta")


def _variants(base: str, consistent: bool = True) -> dict[str, str]:
    out = {"frozen": base, "riccati": f"{base}-riccati"}
    if consistent:
        out["frozen, consistent"] = f"{base}-consistent"
        out["riccati, consistent"] = f"{base}-consistent-riccati"
    return out


STYLE = {"frozen": ("C0", "-"), "riccati": ("C3", "--"),
         "frozen, consistent": ("C2", "-"), "riccati, consistent": ("C1", "--")}

UNPERTURBED = 0.05  # m: the largest lateral excursion still called "unperturbed"
ASSUMED = ["speed 2 m/s; circle radius 5 m; start at rest at the static height "
           "(line: 0.1 m off the line, circle: on it)",
           "Q = diag(x 10, y 100, z 10, θ 10, β 10, φ̇ 1, others 0.1), R = I, gain_dt 0.05 s, "
           "Baumgarte γ = 5 s⁻¹; λ1–λ3 and φ left out of the design"]


def _load(results: Path, runs: dict[str, str]):
    from dde.models.simplified_3d import metrics

    out = {}
    for lab, name in runs.items():
        tr, attrs = load(results, name)
        params = _params(attrs)
        out[lab] = (tr, metrics(tr, params), attrs)
    return out


def _params(attrs) -> dict:
    import json

    raw = attrs.get("parameters", "{}")
    params = json.loads(raw) if isinstance(raw, str) else dict(raw)
    return {k: float(v) for k, v in params.items()}


def _phi_dot_nominal(tr) -> np.ndarray:
    return np.gradient(tr.reference["phi_desired"], tr.t)


def _plot_series(ax, data, column: str, nominal: str | None = None):
    for lab, (tr, _, _) in data.items():
        c, ls = STYLE[lab]
        ax.plot(tr.t, tr.column(column), color=c, ls=ls, label=lab)
    tr0 = next(iter(data.values()))[0]
    if nominal == "phi_dot":
        ax.plot(tr0.t, _phi_dot_nominal(tr0), ":", color="k", label="nominal")
    elif nominal:
        ax.plot(tr0.t, tr0.reference[nominal], ":", color="k", label="nominal")


def _plot_xy(ax, data):
    tr0 = next(iter(data.values()))[0]
    ax.plot(tr0.reference["x_desired"], tr0.reference["y_desired"], ":", color="k",
            label="reference")
    for lab, (tr, _, _) in data.items():
        c, ls = STYLE[lab]
        ax.plot(tr.column("x"), tr.column("y"), color=c, ls=ls, label=lab)


def _disturbance_lines(axes, data):
    m = next(iter(data.values()))[1]
    times = [float(v) for v in m.get("disturbance_times", "").split(",") if v.strip()]
    for ax in axes:
        for td in times:
            ax.axvline(td, color="gray", lw=0.8, alpha=0.6)


def _recovery_text(data, key="beta_recovery") -> str:
    return ", ".join(f"{lab}: {fmt(m.get(key, float('nan')), 3)} s" for lab, (_, m, _)
                     in data.items())


# --------------------------------------------------------------------------- line
@register("fig-5.14", "Fig. 5.14: simplified 3D model following a line under LQR "
          "(rolling rate, inclination, x–y path)", list(_variants(LINE, False).values()))
def fig_5_14(results: Path, out: Path) -> Outcome:
    data = _load(results, _variants(LINE, False))
    fig, (a, b, c) = panels(3, "Fig. 5.14 — line following (frozen-time vs Riccati TVLQR)")
    _plot_series(a, data, "phi_dot", "phi_dot")
    label(a, "a", "rolling rate", "time t [s]", "φ̇ [rad/s]")
    _plot_series(b, data, "beta", "beta_desired")
    label(b, "b", "inclination", "time t [s]", "β [rad]")
    _plot_xy(c, data)
    label(c, "c", "x–y path", "x [m]", "y [m]")
    f = save(fig, out / "fig-5.14.png")
    tr, m, _ = data["frozen"]
    phid = tr.column("phi_dot")
    phin = _phi_dot_nominal(tr)
    settle = _settle(tr.t, phid - phin, 0.01 * np.abs(phin).max())
    return Outcome(
        [f],
        [Comparison("rolling rate", "reaches its equilibrium after slight initial deviations",
                    f"φ̇ → {fmt(phin[-1], 4)} rad/s, within 1 % after {fmt(settle, 3)} s "
                    "(starts at rest)"),
         Comparison("inclination", "reaches its equilibrium (0)",
                    f"max |β| = {fmt(np.max(np.abs(tr.column('beta'))), 3)} rad"),
         Comparison("x–y path", "small error in y while steering to the line",
                    f"max lateral error {fmt(m['max_lateral_error'], 3)} m (the 0.1 m start "
                    f"offset), final {fmt(m['final_lateral_error'], 2)} m; riccati final "
                    f"{fmt(data['riccati'][1]['final_lateral_error'], 2)} m")],
        verdict="reproduced in shape",
        reason="speed, initial state and weights are not given in the thesis",
        assumptions=ASSUMED,
    )


def _settle(t, err, tol) -> float:
    bad = np.flatnonzero(np.abs(err) >= tol)
    if bad.size == 0:
        return 0.0
    return float("inf") if bad[-1] == len(t) - 1 else float(t[bad[-1] + 1])


def _z_beta(results, out, base, key, title, thesis_z, thesis_b):
    data = _load(results, _variants(base))
    fig, (a, b) = panels(2, title)
    _plot_series(a, data, "z", "z_desired")
    label(a, "a", "height of the centre of mass", "time t [s]", "z [m]")
    _plot_series(b, data, "beta", "beta_desired")
    label(b, "b", "inclination", "time t [s]", "β [rad]")
    _disturbance_lines([a, b], data)
    f = save(fig, out / f"{key}.png")
    m = data["frozen"][1]
    n = len([v for v in m.get("disturbance_times", "").split(",") if v.strip()])
    zmax = ", ".join(fmt(m.get(f"max_z_error_after_{i + 1}", np.nan), 3) for i in range(n))
    comps = [
        Comparison("β after the impulse", thesis_b,
                   f"back within 0.01 rad after {_recovery_text(data)}"),
        Comparison("z after the impulse(s)", thesis_z,
                   f"frozen, raw: max |z − z̄| = {zmax} m; z within 5 mm after "
                   + ", ".join(fmt(m.get(f"z_recovery_{i + 1}", np.nan), 3) for i in range(n))
                   + " s"),
    ]
    return data, f, comps


@register("fig-5.15", "Fig. 5.15: z and β with an impulse of 0.4 rad on β at t = 15 s (line)",
          list(_variants(LINE_B).values()))
def fig_5_15(results: Path, out: Path) -> Outcome:
    data, f, comps = _z_beta(results, out, LINE_B, "fig-5.15",
                             "Fig. 5.15 — z and β, β impulse 0.4 rad at 15 s (line)",
                             "the disturbance stirs z before it settles back",
                             "the disturbance on β is removed")
    ok = all(m.get("disturbance_times") and np.isfinite(m.get("beta_recovery", np.inf))
             for _, m, _ in data.values())
    return Outcome([f], comps, verdict="reproduced in shape" if ok else "differs",
                   reason="the thesis shows the recovery without numbers; raw and consistent "
                   "impulses both recover" if ok else "β does not recover after the impulse",
                   assumptions=ASSUMED)


def _xy_fig(results, out, base, key, title, thesis):
    data = _load(results, _variants(base))
    fig, (a,) = panels(1, title, size=(7.5, 4))
    _plot_xy(a, data)
    label(a, "a", "x–y path", "x [m]", "y [m]")
    f = save(fig, out / f"{key}.png")
    excursion = {lab: float(m.get("max_lateral_error_disturbed", np.nan))
                 for lab, (_, m, _) in data.items()}
    rows = ", ".join(f"{lab}: {fmt(v, 3)} m" for lab, v in excursion.items())
    worst_label = max(excursion, key=lambda k: excursion[k])
    worst, best_label = excursion[worst_label], min(excursion, key=lambda k: excursion[k])
    unperturbed = worst <= UNPERTURBED
    return data, Outcome(
        [f], [Comparison("path after the disturbance", thesis,
                         f"max lateral error after the first impulse: {rows}")],
        verdict="reproduced in shape" if unperturbed else "differs",
        reason=(f"every variant stays within {UNPERTURBED} m of the line" if unperturbed else
                f"the thesis: \"{thesis}\"; dde's path is visibly perturbed: the lateral "
                f"excursion after the impulse reaches {fmt(worst, 3)} m ({worst_label}; "
                f"smallest {fmt(excursion[best_label], 3)} m, {best_label}). A raw jump yaws "
                "the vehicle "
                "(θ̇ = sin β φ̇) until β recovers and the lean moves the centre of mass "
                "sideways; it is recovered within about 10 m of travel, which on the "
                "thesis' plot scale (y ±4 m over 100 m) looks unperturbed"),
        errata="Control (5.3.2)",
        assumptions=ASSUMED)


@register("fig-5.16", "Fig. 5.16: x–y path with the β impulse (line)",
          list(_variants(LINE_B).values()))
def fig_5_16(results: Path, out: Path) -> Outcome:
    return _xy_fig(results, out, LINE_B, "fig-5.16",
                   "Fig. 5.16 — x–y path, β impulse 0.4 rad at 15 s",
                   "unperturbed: remains on its path")[1]


@register("fig-5.17", "Fig. 5.17: z and β with impulses on z (0.1 at 5 s) and β (0.4 rad at "
          "15 s), line", list(_variants(LINE_ZB).values()))
def fig_5_17(results: Path, out: Path) -> Outcome:
    data, f, comps = _z_beta(results, out, LINE_ZB, "fig-5.17",
                             "Fig. 5.17 — z and β, z impulse 0.1 at 5 s, β impulse 0.4 rad "
                             "at 15 s", "the disturbance on z is counteracted",
                             "the disturbance on β is counteracted")
    ok = all(m.get("disturbance_times") and np.isfinite(m.get("beta_recovery", np.inf))
             for _, m, _ in data.values())
    return Outcome([f], comps, verdict="reproduced in shape" if ok else "differs",
                   reason="the thesis shows z and β counteracted without numbers; both recover"
                   if ok else "β does not recover after the impulses", assumptions=ASSUMED)


@register("fig-5.18", "Fig. 5.18: x–y path with the z and β impulses (line)",
          list(_variants(LINE_ZB).values()))
def fig_5_18(results: Path, out: Path) -> Outcome:
    return _xy_fig(results, out, LINE_ZB, "fig-5.18",
                   "Fig. 5.18 — x–y path, z and β impulses",
                   "tracks the line through both disturbances")[1]


# --------------------------------------------------------------------------- circle
@register("fig-5.19", "Fig. 5.19: simplified 3D model following a circle under LQR",
          list(_variants(CIRCLE, False).values()))
def fig_5_19(results: Path, out: Path) -> Outcome:
    data = _load(results, _variants(CIRCLE, False))
    fig, (a, b, c) = panels(3, "Fig. 5.19 — circle following (frozen-time vs Riccati TVLQR)")
    _plot_series(a, data, "phi_dot", "phi_dot")
    label(a, "a", "rolling rate", "time t [s]", "φ̇ [rad/s]")
    _plot_series(b, data, "beta", "beta_desired")
    label(b, "b", "inclination", "time t [s]", "β [rad]")
    _plot_xy(c, data)
    c.set_aspect("equal", "datalim")
    label(c, "c", "x–y path", "x [m]", "y [m]")
    f = save(fig, out / "fig-5.19.png")
    rms = ", ".join(f"{lab}: {fmt(m['rms_radial_error'], 3)} m" for lab, (_, m, _)
                    in data.items())
    m = data["frozen"][1]
    return Outcome(
        [f],
        [Comparison("x–y tracking", "tracks the circle closely after oscillations",
                    f"RMS radial error {rms}"),
         Comparison("inclination", "oscillates, settles to its equilibrium lean",
                    f"β̄ = {fmt(next(iter(data.values()))[0].reference['beta_desired'][-1], 3)}"
                    f" rad; within 0.01 rad after {fmt(m['beta_settle_initial'], 3)} s")],
        verdict="reproduced in shape",
        reason="radius, speed and weights are not given in the thesis",
        assumptions=ASSUMED,
    )


@register("fig-5.20", "Fig. 5.20: circle with an impulse of 0.2 rad on β at t = 5 s "
          "(z, β, x–y)", list(_variants(CIRCLE_B).values()))
def fig_5_20(results: Path, out: Path) -> Outcome:
    data = _load(results, _variants(CIRCLE_B))
    fig, (a, b, c) = panels(3, "Fig. 5.20 — circle, β impulse 0.2 rad at 5 s")
    _plot_series(a, data, "z", "z_desired")
    label(a, "a", "height of the centre of mass", "time t [s]", "z [m]")
    _plot_series(b, data, "beta", "beta_desired")
    label(b, "b", "inclination", "time t [s]", "β [rad]")
    _disturbance_lines([a, b], data)
    _plot_xy(c, data)
    c.set_aspect("equal", "datalim")
    label(c, "c", "x–y path", "x [m]", "y [m]")
    f = save(fig, out / "fig-5.20.png")
    rms = ", ".join(f"{lab}: {fmt(m['rms_radial_error'], 3)} m" for lab, (_, m, _)
                    in data.items())
    ok = all(m.get("disturbance_times") and np.isfinite(m.get("beta_recovery", np.inf))
             for _, m, _ in data.values())
    return Outcome(
        [f],
        [Comparison("β after the impulse", "oscillates towards its equilibrium",
                    f"within 0.01 rad after {_recovery_text(data)}"),
         Comparison("x–y tracking", "persists within a reasonable error margin",
                    f"RMS radial error {rms}")],
        verdict="reproduced in shape" if ok else "differs",
        reason="the thesis shows the recovery and the tracking without numbers; β recovers "
               "and the circle is tracked" if ok else "β does not recover after the impulse",
        assumptions=ASSUMED,
    )


# --------------------------------------------------------------------------- tables
SCENARIOS = [
    ("line, no disturbance (5.14)", LINE, False),
    ("line, β 0.4 rad at 15 s (5.15–5.16)", LINE_B, True),
    ("line, z 0.1 at 5 s + β 0.4 rad at 15 s (5.17–5.18)", LINE_ZB, True),
    ("circle, no disturbance (5.19)", CIRCLE, False),
    ("circle, β 0.2 rad at 5 s (5.20)", CIRCLE_B, True),
]


def _tvlqr_runs() -> list[str]:
    return [n for _, base, cons in SCENARIOS for n in _variants(base, cons).values()]


def _row(scenario, lab, tr, m) -> dict:
    return {
        "scenario": scenario, "gains / impulse": lab,
        "max lateral error, line [m]": m.get("max_lateral_error", np.nan),
        "max lateral error after impulse [m]": m.get("max_lateral_error_disturbed", np.nan),
        "RMS radial error, circle [m]": m.get("rms_radial_error", np.nan),
        "β recovery [s]": m.get("beta_recovery", np.nan) if m.get("disturbance_times")
        else np.nan,
        "final position error [m]": m.get("final_position_error", np.nan),
        "control effort ∫|τ|² dt": m.get("control_effort", np.nan),
        "integration wall [s]": float(tr.stats.get("integrate_s", np.nan)),
    }


def _write_table(out: Path, key: str, df: pd.DataFrame) -> tuple[Path, str]:
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / f"{key}.csv", index=False)
    md = to_markdown(df)
    (out / f"{key}.md").write_text(md + "\n")
    return out / f"{key}.csv", md


@register("table-5.3-tvlqr", "Frozen-time LQR (thesis 5.3.2) against true TVLQR (Riccati "
          "ODE 3.47) on the simplified 3D model: tracking errors and β recovery",
          _tvlqr_runs())
def table_tvlqr(results: Path, out: Path) -> Outcome:
    rows = []
    for scenario, base, cons in SCENARIOS:
        for lab, (tr, m, _) in _load(results, _variants(base, cons)).items():
            rows.append(_row(scenario, lab, tr, m))
    df = pd.DataFrame(rows)
    path, md = _write_table(out, "table-5.3-tvlqr", df)
    fr = df[df["gains / impulse"] == "frozen"]
    rc = df[df["gains / impulse"] == "riccati"]
    circle = "RMS radial error, circle [m]"
    return Outcome(
        [path], table_md=md, verdict="new result",
        reason="the thesis uses only frozen-time gains and reports no numbers",
        comparisons=[Comparison(
            "circle tracking, frozen vs riccati", "—",
            f"RMS radial error {fmt(fr[circle].dropna().iloc[0], 3)} vs "
            f"{fmt(rc[circle].dropna().iloc[0], 3)} m (no disturbance)")],
        assumptions=ASSUMED)


DECOMP = [  # (run, gains, design)
    (P.format(15, "line-beta-lambda-fed"), "frozen", "all 15 states (λ, φ fed back)"),
    (P.format(15, "line-beta-lambda-fed-riccati"), "riccati", "all 15 states (λ, φ fed back)"),
    (P.format(15, "line-beta-keep-phi"), "frozen", "without λ (12 states)"),
    (LINE_B, "frozen", "without λ, φ (11 states, the default)"),
    (f"{LINE_B}-riccati", "riccati", "without λ, φ (11 states, the default)"),
    (P.format(15, "line-beta-no-x"), "frozen", "without λ, φ, x (10 states)"),
    (P.format(19, "circle-lambda-fed"), "frozen", "all 15 states (λ, φ fed back)"),
    (P.format(19, "circle-lambda-fed-riccati"), "riccati", "all 15 states (λ, φ fed back)"),
    (CIRCLE, "frozen", "without λ, φ (11 states, the default)"),
    (f"{CIRCLE}-riccati", "riccati", "without λ, φ (11 states, the default)"),
]


@register("table-5.3-decompositions", "Which states enter the LQR design: feeding back the "
          "multiplier integrators λ (and the cyclic φ, x) against leaving them out",
          [r for r, _, _ in DECOMP])
def table_decompositions(results: Path, out: Path) -> Outcome:
    rows = []
    for run, gains, design in DECOMP:
        (tr, m, _), = _load(results, {gains: run}).values()
        r = _row("line, β 0.4 rad at 15 s" if "line" in run else "circle", gains, tr, m)
        r["design states"] = design
        rows.append(r)
    df = pd.DataFrame(rows)
    cols = ["scenario", "design states", "gains / impulse"]
    df = df[cols + [c for c in df.columns if c not in cols]]
    path, md = _write_table(out, "table-5.3-decompositions", df)
    fed = df.loc[0, "final position error [m]"]
    default = df.loc[3, "final position error [m]"]
    return Outcome(
        [path], table_md=md, verdict="new result",
        comparisons=[Comparison("final position error, λ fed back vs left out (line, frozen)",
                                "— (the thesis decomposes all 15 states)",
                                f"{fmt(fed, 3)} m vs {fmt(default, 3)} m")],
        reason="docs/errata.md, Section 5.3: λ feedback leaves steady tracking offsets")


@register("table-5.3-controllability", "Controllable dimension of the linearized simplified "
          "3D model (5.58) by method and design states, line and circle", [LINE, CIRCLE])
def table_controllability(results: Path, out: Path) -> Outcome:
    import yaml

    from dde.analysis.simplified_3d import DECOMPOSITIONS, controllability_report

    rows = []
    funcs = {}
    for run in (LINE, CIRCLE):
        _, attrs = load(results, run)
        spec = yaml.safe_load(attrs["spec"])
        params = _params(attrs)
        ref = spec["controller"]["reference"]
        for name, exclude in DECOMPOSITIONS.items():
            rep = controllability_report(ref, exclude, params, params.get("gamma", 5.0))
            row = {"path": ref["type"], "design states": f"{name} ({rep['n']})"}
            for meth, v in rep["methods"].items():
                row[f"{meth} rank"] = v["rank"]
            row["numpy matrix_rank (naive)"] = rep["naive"]
            row["raw singular values span [decades]"] = round(rep["decades"], 1)
            rows.append(row)
            if ref["type"] == "line" and name == "full":
                funcs = rep["functionals"]
    df = pd.DataFrame(rows)
    path, md = _write_table(out, "table-5.3-controllability", df)
    gamma = -_params(load(results, LINE)[1]).get("gamma", 5.0)
    lines = ["", "Uncontrollable functionals along the line (rows w with wᵀ[A − μI, B] = 0):"]
    for mu, rows_ in funcs.items():
        kind = "conserved (μ = 0)" if mu == 0 else f"Baumgarte (μ = {gamma:g})"
        lines += [f"- {kind}: {r}" for r in rows_]
    md = md + "\n" + "\n".join(lines)
    (out / "table-5.3-controllability.md").write_text(md + "\n")
    line_full = df.iloc[0]
    return Outcome(
        [path], table_md=md,
        comparisons=[Comparison("controllable states (15-state model, line)", "four",
                                f"{line_full['staircase rank']} (staircase, PBH, scaled); "
                                f"naive matrix_rank {line_full['numpy matrix_rank (naive)']}")],
        verdict="differs",
        errata="Controllability (5.3.2: \"only four states are controllable\")",
        reason="the thesis' four is the default-tolerance rank of a controllability matrix "
               "whose singular values span > 20 decades; the robust tests give 8",
    )

"""Thesis Section 5.2: the rough-terrain vehicle (Figs. 5.11–5.13, Table 5.3).

Drawn from HDF5 only. The vehicle's position is the axle centre P_c (5.23), computed
from the stored coordinates by ``rough_terrain_vehicle.trajectory_centre``. The Dubins
run carries its plan as references (``plan_x``, ``plan_y``, ``plan_arrival``, ...) and
its schedule as controller parameters (root attribute ``parameters``); the corrected
bump run carries its correction (``corr_*`` parameters, ``d_desired`` reference).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from dde.figures.base import Comparison, Outcome, ended_before, fmt, load, register
from dde.figures.style import label, panels, save
from dde.io.summary import to_markdown

DUBINS = "fig-5.11-rough-dubins-flat"
UNCORR = "fig-5.13-rough-bump-uncorrected"
CORR = "fig-5.13-rough-bump-corrected"
REST = "table-5.3-rough-rest"

THESIS_END = (29.3948, 29.3167)  # thesis 5.2.3, Fig. 5.12
GOAL = (30.0, 30.0)
ASSUMED = ["k = 250 N/m instead of Table 5.3's 25 N/m (negative static radius)",
           "axle length l = 2.5 m, g = 9.81 m/s² (not in the thesis)",
           "lambda_dot with γ1 = γ2 = γ3 = 12 (Table 5.3); errata of 5.27, 5.31, 5.33 "
           "(docs/errata.md)"]
ASSUMED_DUBINS = ASSUMED + ["α̇_d = −10 rad/s, d_turn = 1.0 m, 3 s straight before the plan, "
                            "tanh steps 1 s wide; durations planned on the measured speeds"]
ASSUMED_BUMP = ASSUMED + ["bump σ = [1.0, 0.8] m, α̇_d = −20 rad/s (about 2.6 m/s: enough "
                          "kinetic energy to climb the 0.8 m bump)",
                          "correction: Gaussian pulses 0.25 s apart, weights from Gauss–Newton "
                          "on the simulated heading at build time"]


def _params(attrs) -> dict:
    p = attrs.get("parameters", "{}")
    return json.loads(p) if isinstance(p, str) else dict(p)


def _metrics(attrs) -> dict:
    m = attrs.get("metrics", "{}")
    return json.loads(m) if isinstance(m, str) else dict(m)


def _centre(tr, params):
    from dde.models.rough_terrain_vehicle import trajectory_centre

    return trajectory_centre(tr, params)


def _schedule(params: dict) -> list[float]:
    return [params[f"tau_d_r_t{i}"] for i in range(4)]


@register("fig-5.11", "Fig. 5.11: d, α̇ and φ̇ of the circle–line–circle run on flat terrain "
          "(rough-terrain model)", [DUBINS])
def fig_5_11(results: Path, out: Path) -> Outcome:
    tr, attrs = load(results, DUBINS)
    p = _params(attrs)
    t = tr.t
    fig, (pa, pb, pc) = panels(3, "Fig. 5.11 — disk offset, disk spin and rolling rate "
                                  "(rough-terrain vehicle, flat ground)")
    pa.plot(t, tr.column("d"), label="d (simulated)")
    pa.plot(t, tr.reference["d_desired"], "--", label="d_d (planned schedule)")
    label(pa, "a", "disk offset d (+ towards wheel 1, right)", "time t [s]", "d [m]")
    pb.plot(t, tr.column("alpha_dot"), label="α̇")
    pb.plot(t, tr.reference["alpha_dot_desired"], "--", label="α̇_d")
    label(pb, "b", "disk spin rate", "time t [s]", "α̇ [rad/s]")
    pc.plot(t, tr.column("phi_dot"), label="φ̇")
    label(pc, "c", "rolling rate", "time t [s]", "φ̇ [rad/s]")
    f = save(fig, out / "fig-5.11.png")
    t0, t1, t2, t3 = _schedule(p)
    phd = tr.column("phi_dot")

    def mean(a, b):
        m = (t >= a) & (t <= b)
        return float(np.mean(phd[m]))

    if t[-1] < t3 - 1.0:
        return ended_before([f], float(t[-1]), t3 - 1.0, "the end of the second arc")
    straight = mean(t0 - 1.0, t0 - 0.5)
    left = mean(t0 + 0.5 * (t1 - t0), t1 - 1.0)
    right = mean(t2 + 0.5 * (t3 - t2), t3 - 1.0)
    ok = left > straight * 1.01 and right > straight * 1.01
    a_err = np.abs(tr.column("alpha_dot") - tr.reference["alpha_dot_desired"])[t > 2]
    return Outcome(
        [f],
        [Comparison("disk moved to one side, centre, the other side", "circle–line–circle",
                    f"word {['LSL', 'LSR', 'RSL', 'RSR', 'RLR', 'LRL'][int(p['plan_word'])]}, "
                    f"d_d = {fmt(p['tau_d_r_v0'], 3)}, {fmt(p['tau_d_r_v1'], 3)}, "
                    f"{fmt(p['tau_d_r_v2'], 3)} m"),
         Comparison("φ̇ rises in the turns", "rotational velocity increases in the circular "
                    "sections", f"{fmt(left, 4)} (left), {fmt(right, 4)} (right) vs "
                    f"{fmt(straight, 4)} rad/s straight"),
         Comparison("α̇ held by the PD law", "constant", f"max |α̇ − α̇_d| after 2 s = "
                    f"{fmt(float(np.max(a_err)), 3)} rad/s")],
        verdict="reproduced in shape" if ok else "differs",
        reason=("the thesis describes the schedule and the rise of φ̇ in words; both are there"
                if ok else "φ̇ does not rise in the turns"),
        assumptions=ASSUMED_DUBINS,
    )


@register("fig-5.12", "Fig. 5.12: x–y path of the rough-terrain vehicle against the Dubins "
          "path (flat terrain)", [DUBINS])
def fig_5_12(results: Path, out: Path) -> Outcome:
    tr, attrs = load(results, DUBINS)
    p = _params(attrs)
    x, y = _centre(tr, p)
    t_a = float(tr.reference["plan_arrival"][0])
    m = tr.t <= t_a
    fig, (a,) = panels(1, "Fig. 5.12 — Dubins path following, rough-terrain model on flat ground",
                       size=(6.0, 5.6))
    a.plot(tr.reference["plan_x"][m], tr.reference["plan_y"][m], "k--", lw=1.0,
           label="Dubins path (plan)")
    a.plot(x[m], y[m], label="axle centre, to the planned arrival")
    a.plot(x[~m], y[~m], ":", color="tab:blue", lw=0.8, label="after the arrival")
    a.plot(*GOAL, "k*", ms=10, label="goal (30, 30)")
    a.plot(*THESIS_END, "rx", ms=8, label="thesis end (29.39, 29.32)")
    a.set_aspect("equal")
    label(a, "a", "paths", "x [m]", "y [m]")
    f = save(fig, out / "fig-5.12.png")
    mt = _metrics(attrs)
    err = mt["position_error"]
    thesis_err = float(np.hypot(GOAL[0] - THESIS_END[0], GOAL[1] - THESIS_END[1]))
    dev = float(np.max(np.hypot(x[m] - tr.reference["plan_x"][m],
                                y[m] - tr.reference["plan_y"][m])))
    ok = err < 1.5
    close = abs(err - thesis_err) / thesis_err < 0.10
    return Outcome(
        [f],
        [Comparison("final position", f"({THESIS_END[0]}, {THESIS_END[1]}), "
                    f"{fmt(thesis_err, 3)} m from the goal",
                    f"({fmt(mt['arrival_x'], 6)}, {fmt(mt['arrival_y'], 6)}) at the planned "
                    f"arrival t = {fmt(mt['t_arrival'], 4)} s, {fmt(err, 3)} m from the goal"),
         Comparison("heading at arrival", "0", f"{fmt(mt['arrival_theta'], 3)} rad"),
         Comparison("largest distance from the timed Dubins pose", "—", f"{fmt(dev, 3)} m")],
        verdict="reproduced" if close else "differs",
        tolerance="distance from the goal within 10 % of the thesis' 0.913 m",
        errata="Section 5.2.3: the runs",
        reason=("" if close else
                (f"the stated tolerance is missed: {fmt(err, 3)} m from the goal against the "
                 f"thesis' {fmt(thesis_err, 3)} m ({(err - thesis_err) / thesis_err:+.0%}). "
                 + ("The thesis' claim 'reaching the final point with high accuracy' holds "
                    "(closer than the thesis), because dde plans the durations on speeds and a "
                    "turning radius measured on the model (the thesis' error came from its "
                    "kinematic plan), with an assumed axle length and a changed k" if ok else
                    "The vehicle misses the goal by more than 1.5 m"))),
        assumptions=ASSUMED_DUBINS,
    )


@register("fig-5.13", "Fig. 5.13: rough-terrain vehicle over a bump under one wheel: heading "
          "without and with the open-loop d correction, the correction, x–y paths",
          [UNCORR, CORR])
def fig_5_13(results: Path, out: Path) -> Outcome:
    tu, au = load(results, UNCORR)
    tc, ac = load(results, CORR)
    pu, pc = _params(au), _params(ac)
    mu, mc = _metrics(au), _metrics(ac)
    fig, (pa, pb, pc_, pd) = panels(4, "Fig. 5.13 — a bump under wheel 1 (right): natural "
                                       "response and open-loop bump rejection", ncols=2,
                                    size=(5.2, 3.4))
    for tr, name in ((tu, "uncorrected (d = 0)"), (tc, "corrected")):
        pa.plot(tr.t, tr.column("theta"), label=name)
    pa.axvspan(mu["bump_t_in"], mu["bump_t_out"], color="0.9", label="a wheel on the bump")
    label(pa, "a", "heading θ", "time t [s]", "θ [rad]")
    pb.plot(tc.t, tc.column("d"), label="d (simulated)")
    pb.plot(tc.t, tc.reference["d_desired"], "--", label="d_d (computed correction)")
    pb.set_xlim(max(0.0, pc["corr_t_in"] - 2.0), pc["corr_t_out"] + 4.0)
    label(pb, "b", "disk offset d (+ towards wheel 1, on the bump)", "time t [s]", "d [m]")
    for tr, p, name in ((tu, pu, "uncorrected"), (tc, pc, "corrected")):
        x, y = _centre(tr, p)
        pc_.plot(x, y, label=f"{name} (axle centre)")
    x0, y0 = _centre(tu, pu)
    pc_.plot([x0[0], max(x0.max(), 1.0)], [y0[0], y0[0]], "k:", lw=0.8, label="straight line")
    cx, cy, sx, sy = (pu[f"terrain_{k}"] for k in ("center_x", "center_y", "sigma_x", "sigma_y"))
    ang = np.linspace(0, 2 * np.pi, 100)
    pc_.plot(cx + 2 * sx * np.cos(ang), cy + 2 * sy * np.sin(ang), color="tab:brown", lw=0.8,
             label="bump (2σ)")
    label(pc_, "c", "x–y paths", "x [m]", "y [m]")
    for tr, name in ((tu, "uncorrected"), (tc, "corrected")):
        pd.plot(tr.t, tr.column("r1"), label=f"r1 {name}")
    pd.plot(tu.t, tu.column("r2"), ":", label="r2 uncorrected")
    pd.set_xlim(max(0.0, mu["bump_t_in"] - 1.0), mu["bump_t_out"] + 4.0)
    label(pd, "d", "wheel radii", "time t [s]", "r [m]")
    f = save(fig, out / "fig-5.13.png")
    hu, hc = mu["mean_heading_change_after_bump"], mc["mean_heading_change_after_bump"]
    ratio = abs(hc) / abs(hu)
    on = (tc.t > pc["corr_t_in"]) & (tc.t < pc["corr_t_out"])
    d_net = float(np.trapezoid(tc.reference["d_desired"][on], tc.t[on]))
    ok = hu < 0 and ratio <= 0.2
    return Outcome(
        [f],
        [Comparison("bump turns the vehicle", "towards the wheel on the bump",
                    f"mean heading change from 2 s after the bump to the end {fmt(hu, 4)} rad "
                    "(negative: right, towards wheel 1), "
                    f"peak {fmt(mu['heading_peak'], 3)} rad"),
         Comparison("mean heading change after the bump, with the correction", "minimised",
                    f"{fmt(hc, 3)} rad ({fmt(100 * ratio, 3)} % of the uncorrected)"),
         Comparison("the correction moves the disk", "towards the wheel on even terrain",
                    f"net ∫d_d dt = {fmt(d_net, 3)} m·s over the bump (< 0: towards wheel 2), "
                    f"peak |d_d| = {fmt(pc['corr_d_peak'], 3)} m; Gauss–Newton steps: "
                    f"{int(pc['corr_iterations'])}"),
         Comparison("lateral offset at 50 s", "the corrected path is the desired one",
                    f"{fmt(mu['lateral_offset_final'], 3)} m uncorrected, "
                    f"{fmt(mc['lateral_offset_final'], 3)} m corrected")],
        verdict="reproduced in shape" if ok else "differs",
        reason=("the thesis shows the heading change and its rejection without numbers: the "
                "bump turns the vehicle towards the wheel on it, the correction leaves at most "
                "20 % of that" if ok else
                "the correction leaves more than 20 % of the heading change"),
        assumptions=ASSUMED_BUMP,
    )


# Table 5.3: (symbol, parameter name in the HDF5 'parameters', thesis value, unit)
TABLE_5_3 = [
    ("m_d", "m_d", "4 kg", "kg"), ("m_1", "m_1", "0.5 kg", "kg"), ("m_2", "m_2", "0.5 kg", "kg"),
    ("r_i", "r_ini", "0.75 m", "m"), ("disk radius", "r_d", "0.4 m", "m"),
    ("k", "k", "25 N/m", "N/m"), ("μ", "mu", "−12 N·s/m", "N·s/m"),
    ("γ1 (λ̇, Ṅ + γ1 N)", "gamma", "12", "1/s"), ("γ2 (2γ2 Ḣ)", "alpha", "12", "1/s"),
    ("γ3 (γ3² H)", "beta", "12", "1/s"),
    ("k_p,α", "tau_alpha_kp", "100", "N·m/rad"), ("k_d,α", "tau_alpha_kd", "10", "N·m·s/rad"),
    ("k_d,d", "tau_d_kd", "100", "N·s/m"), ("k_p,d", "tau_d_kp", "10000", "N/m"),
]
NOT_IN_TABLE = [("axle length l", "l", "m"), ("g", "g", "m/s²"),
                ("lateral weight sign (5.31)", "traction_sign", "-")]


@register("table-5.3", "Table 5.3: rough-terrain vehicle parameters and gains (with the values "
          "the table omits or that had to change), and the rest state", [REST, DUBINS, UNCORR])
def table_5_3(results: Path, out: Path) -> Outcome:
    tr, attrs = load(results, REST)
    p = _params(attrs)
    pdub = _params(load(results, DUBINS)[1])
    pbump = _params(load(results, UNCORR)[1])
    from dde.models.rough_terrain_vehicle import build, static_radii

    sources = {q.name: q.source for q in build().parameters}
    rows = []
    for sym, key, thesis, unit in TABLE_5_3:
        src = sources.get(key, "thesis Table 5.3")
        flag = "changed" if src.startswith("changed") else (
            "assumed" if src.startswith("assumed") else "")
        rows.append({"symbol": sym, "thesis": thesis, "used": p[key], "unit": unit,
                     "flag": flag, "source": src})
    for sym, key, unit in NOT_IN_TABLE:
        src = sources.get(key, "")
        rows.append({"symbol": sym, "thesis": "—", "used": p[key], "unit": unit,
                     "flag": "assumed" if src.startswith("assumed") else "option",
                     "source": src})
    extra = [
        ("α̇_d, Dubins run", pdub["tau_alpha_r_slope"], "rad/s", "assumed: ≈ 1.3 m/s"),
        ("d_turn, Dubins arcs", abs(pdub["tau_d_r_v0"]), "m", "assumed: 0.8 of l/2"),
        ("turning radius ρ (measured)", round(pdub["plan_rho"], 4), "m",
         "computed: steady turn of the model at that offset (build-time probe)"),
        ("α̇_d, bump runs", pbump["alpha_rate"], "rad/s",
         "assumed: ≈ 2.6 m/s, enough kinetic energy to climb the bump"),
        ("bump amplitude", pbump["terrain_amplitude"], "m", "thesis 5.2.3"),
        ("bump centre x", pbump["terrain_center_x"], "m", "thesis 5.2.3"),
        ("bump σ_x, σ_y", f"{pbump['terrain_sigma_x']}, {pbump['terrain_sigma_y']}", "m",
         "assumed: 1 m along the path (as 4.33), 0.8 m across (other wheel on even ground)"),
    ]
    for sym, val, unit, src in extra:
        rows.append({"symbol": sym, "thesis": "—", "used": val, "unit": unit,
                     "flag": "assumed" if src.startswith("assumed") else "",
                     "source": src})
    df = pd.DataFrame(rows)
    df["used"] = df["used"].astype(str)
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / "table-5.3.csv", index=False)
    md = to_markdown(df)
    (out / "table-5.3.md").write_text(md + "\n")
    r1s, r2s = static_radii(p)
    r_end = (float(tr.column("r1")[-1]), float(tr.column("r2")[-1]))
    share = p["m_1"] + p["m_d"] / 2
    r_printed = p["r_ini"] - share * p["g"] / 25.0
    ok = abs(r_end[0] - r1s) < 1e-5 and abs(r_end[1] - r2s) < 1e-5
    return Outcome(
        [out / "table-5.3.csv", out / "table-5.3.md"],
        [Comparison("rest radii, disk centred and controlled", "—",
                    f"{fmt(r_end[0], 7)}, {fmt(r_end[1], 7)} m vs r_i − (m_i + m_d/2) g / k = "
                    f"{fmt(r1s, 7)} m"),
         Comparison("static radius with the printed k = 25 N/m", "—",
                    f"{fmt(r_printed, 4)} m < 0: inconsistent, k = {fmt(p['k'], 4)} N/m used")],
        verdict="differs",
        reason=("the printed k = 25 N/m cannot carry the vehicle (static radius "
                f"{fmt(r_printed, 3)} m < 0): k = {fmt(p['k'], 4)} N/m is used; the other "
                "printed values are used as printed, omitted ones flagged assumed; rest radii "
                + ("on the spring balance to 1e-5 m" if ok else "OFF the spring balance")),
        errata="Table 5.3",
        assumptions=["values the table omits are flagged assumed, the changed k 'changed'"],
        table_md=md,
    )

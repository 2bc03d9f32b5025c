"""Thesis Section 5.1: Sfeir's vehicle on flat terrain (Figs. 5.4–5.7, Tables 5.1–5.2).

Drawn from HDF5 only. The Dubins runs carry their plan as references
(``plan_x``, ``plan_y``, ``plan_speed``, ``plan_arrival``, ...) and their schedule
times as controller parameters (root attribute ``parameters``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from dde.figures.base import Comparison, Outcome, ended_before, fmt, load, register
from dde.figures.style import label, panels, save
from dde.io.summary import to_markdown

SCHEDULE = "fig-5.4-sfeir-thesis-schedule"
UNCORR = "fig-5.6-sfeir-dubins-uncorrected"
CORR = "fig-5.6-sfeir-dubins-corrected"
REST = "table-5.1-sfeir-rest"

# thesis numbers (Section 5.1.2, Table 5.2)
T_C, T_L, T_C_CORR, HOLD = 30.4607, 120.1513, 22.1323, 50.0
THESIS_POSE = {"uncorrected": (7.86, 13.04, 0.012), "corrected": (10.06, 9.84, 0.011)}
THESIS_ERR = {"uncorrected": (3.72, 0.012), "corrected": (0.168, 0.011)}
ASSUMED = ["L = 0.675 m, J from hoop/uniform-disk geometry, g = 9.81 (docs/errata.md)",
           "start pose (0, 0, 0); alpha_d = -3.21892 t rad/s and d = +-0.525552 m on the arcs, "
           "chosen so that the uncorrected plan has the thesis' durations",
           "lambda_dot with gamma = 1; tanh steps of d_d 1 s wide"]


def _speed(tr) -> np.ndarray:
    th = tr.column("theta")
    return tr.column("x_dot") * np.cos(th) + tr.column("y_dot") * np.sin(th)


def _params(attrs) -> dict:
    p = attrs.get("parameters", "{}")
    return json.loads(p) if isinstance(p, str) else dict(p)


def _window_mean(t, y, a, b):
    m = (t >= a) & (t <= b)
    return float(np.mean(y[m]))


def _phases(params: dict) -> list[float]:
    """Schedule times of d_d: start of arc 1, straight, arc 2, centre."""
    return [params[f"tau_d_r_t{i}"] for i in range(4)]


def _steady(times, w=1.0):
    """Windows well inside each phase: straight before, arc 1, straight, arc 2."""
    t0, t1, t2, t3 = times
    return {"straight": (t0 - 10.0, t0 - 3 * w),
            "left": (t0 + 0.5 * (t1 - t0), t1 - 3 * w),
            "middle": (t1 + 0.5 * (t2 - t1), t2 - 3 * w),
            "right": (t2 + 0.5 * (t3 - t2), t3 - 3 * w)}


@register("fig-5.4", "Fig. 5.4: controller performance, α and d actual versus desired (5.18)",
          [SCHEDULE])
def fig_5_4(results: Path, out: Path) -> Outcome:
    tr, attrs = load(results, SCHEDULE)
    t = tr.t
    a, ad = tr.column("alpha"), tr.reference["alpha_desired"]
    d, dd = tr.column("d"), tr.reference["d_desired"]
    fig, (pa, pb, pc) = panels(3, "Fig. 5.4 — law 5.18 on Sfeir's vehicle, thesis schedule")
    pa.plot(t, a, label="α (simulated)")
    pa.plot(t, ad, "--", label="α_d = α̇_d t")
    label(pa, "a", "disk angle α", "time t [s]", "α [rad]")
    pb.plot(t, d, label="d (simulated)")
    pb.plot(t, dd, "--", label="d_d (schedule)")
    label(pb, "b", "disk offset d", "time t [s]", "d [m]")
    pc.semilogy(t, np.abs(a - ad) + 1e-12, label="|α − α_d| [rad]")
    pc.semilogy(t, np.abs(d - dd) + 1e-12, label="|d − d_d| [m]")
    label(pc, "c", "tracking errors", "time t [s]", "error")
    f = save(fig, out / "fig-5.4.png")
    after = t > 5.0
    ea = float(np.max(np.abs(a - ad)[after]))
    p = _params(attrs)
    win = _steady(_phases(p))
    if t[-1] < win["left"][1]:
        return ended_before([f], float(t[-1]), win["left"][1], "the end of the left arc")
    d_turn = float(np.max(np.abs(dd)))
    ed = float(np.mean(np.abs(d - dd)[(t > win["left"][0]) & (t < win["left"][1])]))
    ok = ea < 1e-2 and ed < 0.01 * d_turn
    return Outcome(
        [f],
        [Comparison("α tracks α_d", "actual on desired (Fig. 5.4a)",
                    f"max |α − α_d| = {fmt(ea, 3)} rad after the 5 s spin-up "
                    f"(spin-up peak {fmt(float(np.max(np.abs(a - ad))), 3)} rad)"),
         Comparison("d tracks d_d", "actual on desired (Fig. 5.4b)",
                    f"steady offset in the left arc {fmt(ed * 1e3, 3)} mm "
                    f"({fmt(100 * ed / d_turn, 2)} % of d_turn)",
                    "a P law: gravity m_d g sin β pulls the disk outward by ≈ m_d g β / kp_d")],
        verdict="reproduced in shape" if ok else "differs",
        reason=("the thesis shows actual on desired without numbers; dde's errors: α within "
                "0.01 rad after the spin-up, d within 1 % of d_turn" if ok else
                "tracking errors larger than 0.01 rad (α) or 1 % of d_turn (d)"),
        assumptions=ASSUMED,
    )


@register("fig-5.5", "Fig. 5.5: effect of the controlled coordinate d on the driving φ̇",
          [SCHEDULE])
def fig_5_5(results: Path, out: Path) -> Outcome:
    tr, attrs = load(results, SCHEDULE)
    t, phd, d = tr.t, tr.column("phi_dot"), tr.column("d")
    fig, (pa, pb) = panels(2, "Fig. 5.5 — φ̇ rises when the disk leaves the centre")
    h1, = pa.plot(t, phd, label="φ̇ (left axis)")
    tw = pa.twinx()
    h2, = tw.plot(t, d, color="tab:orange", alpha=0.7, label="d (right axis)")
    tw.set_ylabel("d [m]")
    tw.grid(False)
    label(pa, "a", "rolling rate and disk offset", "time t [s]", "φ̇ [rad/s]")
    pa.legend(handles=[h1, h2], loc="center")
    m = t > 10.0
    pb.plot(d[m], phd[m], ".", ms=1.5, label="t > 10 s")
    label(pb, "b", "φ̇ against d", "d [m]", "φ̇ [rad/s]")
    f = save(fig, out / "fig-5.5.png")
    win = _steady(_phases(_params(attrs)))
    needed = max(b for _, b in win.values())
    if t[-1] < needed:
        return ended_before([f], float(t[-1]), needed, "the end of the second arc")
    mean = {k: _window_mean(t, phd, *w) for k, w in win.items()}
    g_l, g_r = mean["left"] / mean["straight"], mean["right"] / mean["straight"]
    ok = g_l > 1.01 and g_r > 1.01
    return Outcome(
        [f],
        [Comparison("φ̇ in a left turn (d > 0)", "increases",
                    f"{fmt(mean['left'], 4)} vs {fmt(mean['straight'], 4)} rad/s straight "
                    f"(× {fmt(g_l, 4)})"),
         Comparison("φ̇ in a right turn (d < 0)", "increases",
                    f"{fmt(mean['right'], 4)} rad/s (× {fmt(g_r, 4)})"),
         Comparison("φ̇ on the middle straight", "back to the straight value",
                    f"{fmt(mean['middle'], 4)} rad/s")],
        verdict="reproduced in shape" if ok else "differs",
        reason=("the thesis says φ̇ rises in the turns, without a number; it rises by more "
                "than 1 % in both" if ok else "φ̇ does not rise in the turns"),
        assumptions=ASSUMED,
    )


@register("fig-5.6", "Fig. 5.6: vehicle speed, constant-speed prediction, uncorrected and "
          "corrected runs", [UNCORR, CORR])
def fig_5_6(results: Path, out: Path) -> Outcome:
    tu, au = load(results, UNCORR)
    tc, ac = load(results, CORR)
    pu, pc = _params(au), _params(ac)
    fig, (a,) = panels(1, "Fig. 5.6 — vehicle speed V = ẋ cos θ + ẏ sin θ", size=(8.0, 3.6))
    a.plot(tu.t, tu.reference["plan_speed"], "k:", label="constant-speed prediction (α̇ only)")
    a.plot(tu.t, _speed(tu), label="uncorrected run")
    a.plot(tc.t, _speed(tc), label="corrected run")
    a.plot(tc.t, tc.reference["plan_speed"], "--", color="tab:orange", lw=0.8,
           label="corrected plan (measured speeds)")
    a.set_ylim(0.0, 1.3 * float(np.max(_speed(tc)[tc.t > 5])))
    label(a, "a", "speed", "time t [s]", "V [m/s]")
    f = save(fig, out / "fig-5.6.png")
    gain = pc["plan_v_turn"] / pc["plan_v_straight"]
    thesis_gain = T_C / T_C_CORR
    t_c = pc["plan_T1"]
    ok = abs(t_c - T_C_CORR) / T_C_CORR < 0.05
    return Outcome(
        [f],
        [Comparison("predicted speed (α̇ only)", "constant",
                    f"{fmt(pu['plan_v_pred'], 5)} m/s; measured straight "
                    f"{fmt(pc['plan_v_straight'], 5)} m/s"),
         Comparison("speed gain in the turns", f"× {fmt(thesis_gain, 4)} (implied by "
                    f"T_c {T_C} → {T_C_CORR} s)", f"× {fmt(gain, 4)} (measured at build time)"),
         Comparison("corrected arc time T_c", f"{T_C_CORR} s", f"{fmt(t_c, 6)} s",
                    "by the choice of L (assumed), see docs/errata.md"),
         Comparison("uncorrected arc time / straight time", f"{T_C} / {T_L} s",
                    f"{fmt(pu['plan_T1'], 6)} / {fmt(pu['plan_T2'], 7)} s"),
         Comparison("corrected straight time", f"{T_L} s (unchanged)",
                    f"{fmt(pc['plan_T2'], 7)} s", "spin-up lag measured by the probe")],
        verdict="reproduced in shape" if ok else "differs",
        reason=("the speed rises in the turns as the thesis shows. The arc times are NOT "
                "independent results: the uncorrected ones match because α̇_d and d_turn were "
                "fitted to them, the corrected one because the half axle L was calibrated to it "
                "(see Calibrated parameters and fig-sweep-sfeir-L)" if ok else
                "the corrected arc time is more than 5 % from the thesis' even with the "
                "calibrated L"),
        errata="Values the thesis does not give (all assumed, marked in the specs and "
               "`dde list models`)",
        assumptions=ASSUMED,
    )


def _upto(tr, t_end):
    m = tr.t <= t_end
    return tr.reference["plan_x"][m], tr.reference["plan_y"][m]


@register("fig-5.7", "Fig. 5.7: ideal Dubins path, uncorrected and corrected implemented paths",
          [UNCORR, CORR])
def fig_5_7(results: Path, out: Path) -> Outcome:
    tu, _ = load(results, UNCORR)
    tc, _ = load(results, CORR)
    t_u, t_c = float(tu.reference["plan_arrival"][0]), float(tc.reference["plan_arrival"][0])
    fig, (a,) = panels(1, "Fig. 5.7 — Dubins path following on flat terrain", size=(6.0, 5.4))
    a.plot(*_upto(tu, t_u), "k--", lw=1.0, label="ideal Dubins path (LSR)")
    for tr, t_a, name in ((tu, t_u, "uncorrected"), (tc, t_c, "corrected")):
        m = tr.t <= t_a
        line, = a.plot(tr.column("x")[m], tr.column("y")[m], label=f"{name} (to arrival)")
        a.plot(tr.column("x")[~m], tr.column("y")[~m], ":", color=line.get_color(), lw=0.8)
    goal = [float(tc.reference[f"plan_goal_{c}"][0]) for c in ("x", "y")]
    a.plot(*goal, "k*", ms=10, label="goal (10, 10)")
    a.plot(tu.column("x")[0], tu.column("y")[0], "ko", ms=5, label="start")
    a.set_aspect("equal")
    label(a, "a", "paths (dotted: after the planned arrival, to 250 s)", "x [m]", "y [m]")
    f = save(fig, out / "fig-5.7.png")
    dev = {}
    for tr, t_a, name in ((tu, t_u, "uncorrected"), (tc, t_c, "corrected")):
        m = tr.t <= t_a
        dev[name] = float(np.max(np.hypot(tr.column("x")[m] - tr.reference["plan_x"][m],
                                          tr.column("y")[m] - tr.reference["plan_y"][m])))
    ok = dev["corrected"] < 0.3 < dev["uncorrected"]
    return Outcome(
        [f],
        [Comparison("largest distance from the ideal pose (timed)", "corrected close, "
                    "uncorrected metres off", f"uncorrected {fmt(dev['uncorrected'], 3)} m, "
                    f"corrected {fmt(dev['corrected'], 3)} m")],
        verdict="reproduced in shape" if ok else "differs",
        reason=("the thesis shows the three paths without numbers: the corrected run stays "
                "within 0.3 m of the timed ideal pose, the uncorrected one drifts metres off"
                if ok else "the corrected run does not follow the ideal path"),
        assumptions=ASSUMED,
    )


@register("table-5.2", "Table 5.2: path errors of the uncorrected and corrected Dubins runs",
          [UNCORR, CORR])
def table_5_2(results: Path, out: Path) -> Outcome:
    rows, meas = [], {}
    for name, run in (("uncorrected", UNCORR), ("corrected", CORR)):
        tr, attrs = load(results, run)
        p = _params(attrs)
        t_a = float(tr.reference["plan_arrival"][0])
        goal = np.array([float(tr.reference[f"plan_goal_{c}"][0]) for c in ("x", "y", "theta")])
        pose = np.array([np.interp(t_a, tr.t, tr.column(c)) for c in ("x", "y", "theta")])
        end = np.array([tr.column(c)[-1] for c in ("x", "y", "theta")])
        err = float(np.hypot(*(pose[:2] - goal[:2])))
        oerr = float(abs(np.angle(np.exp(1j * (pose[2] - goal[2])))))
        err_end = float(np.hypot(*(end[:2] - goal[:2])))
        meas[name] = (err, oerr)
        tp, te = THESIS_POSE[name], THESIS_ERR[name]
        rows.append({
            "path": name,
            "final pose (x, y, θ) at arrival": f"({pose[0]:.2f}, {pose[1]:.2f}, {pose[2]:.3f})",
            "thesis final pose": f"({tp[0]}, {tp[1]}, {tp[2]})",
            "position error [m]": round(err, 4),
            "thesis position error [m]": te[0],
            "orientation error [rad]": round(oerr, 4),
            "thesis orientation error [rad]": te[1],
            "arrival t [s]": round(t_a, 3),
            "pose at 250 s": f"({end[0]:.2f}, {end[1]:.2f}, {end[2]:.3f})",
            "position error at 250 s [m]": round(err_end, 3),
            "T_c [s]": round(p["plan_T1"], 4),
            "T_l [s]": round(p["plan_T2"], 4),
            "thesis T_c / T_l [s]": f"{T_C if name == 'uncorrected' else T_C_CORR} / {T_L}",
        })
    df = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / "table-5.2.csv", index=False)
    md = to_markdown(df)
    (out / "table-5.2.md").write_text(md + "\n")
    (eu, ou), (ec, oc) = meas["uncorrected"], meas["corrected"]
    ok = eu > 1.0 and ec < 0.3 and oc < 0.05
    close = ok and abs(eu - 3.72) / 3.72 < 0.10 and abs(ec - 0.168) / 0.168 < 0.10
    return Outcome(
        [out / "table-5.2.csv", out / "table-5.2.md"],
        [Comparison("uncorrected position error", "3.72 m", f"{fmt(eu, 3)} m"),
         Comparison("corrected position error", "0.168 m", f"{fmt(ec, 3)} m"),
         Comparison("orientation errors", "0.012 / 0.011 rad", f"{fmt(ou, 2)} / {fmt(oc, 2)} rad")],
        verdict="reproduced" if close else "differs",
        tolerance="each position error within 10 % of the thesis'",
        errata="Values the thesis does not give (all assumed, marked in the specs and `dde "
               "list models`)",
        reason=("" if close else "the stated tolerance is missed"
                + ("" if ok else " and the shape does not hold either (uncorrected > 1 m, "
                   "corrected < 0.3 m and < 0.05 rad)") + ". ") + (
                "The errors depend on the calibrated half axle L (fig-sweep-sfeir-L: the "
                "corrected error falls from 2.5 m at L = 0.25 m to 0.03 m at 0.875 m), so a "
                "match would not be a prediction. "
                + ("" if close else f"At L = 0.675 m: uncorrected {eu:.2f} m against 3.72 m "
                   f"({(eu - 3.72) / 3.72:+.0%}), corrected {ec:.3f} m against 0.168 m "
                   f"({(ec - 0.168) / 0.168:+.0%}): metres off without the correction, "
                   "decimetres with it, as in the thesis, but not the same numbers. ")
                + "Poses taken at the planned arrival (end of the Dubins path); the thesis "
                "does not say when its 'final pose' is taken (its uncorrected x matches ours "
                "at 250 s, its corrected pose ours at arrival)"),
        assumptions=ASSUMED,
        table_md=md,
    )


# Table 5.1: (symbol, parameter name in the HDF5 'parameters', thesis value, unit)
TABLE_5_1 = [
    ("m_b", "m_b", "1 kg", "kg"), ("m_d", "m_d", "16 kg", "kg"), ("r_i", "r_i", "0.25 m", "m"),
    ("disk radius", "R_disk", "0.1 m", "m"), ("k", "k", "1000 N/m", "N/m"),
    ("μ", "mu", "−12 N·s/m", "N·s/m"),
    ("k_p,α", "tau_alpha_kp", "5", "N·m/rad"), ("k_d,α", "tau_alpha_kd", "1", "N·m·s/rad"),
    ("k_p,d", "tau_d_kp", "10000", "N/m"),
]
NOT_IN_TABLE = [("L", "L", "m"), ("J_b1", "J_b1", "kg·m²"), ("J_b2", "J_b2", "kg·m²"),
                ("J_d1", "J_d1", "kg·m²"), ("J_d2", "J_d2", "kg·m²"), ("g", "g", "m/s²")]


@register("table-5.1", "Table 5.1: system parameters and controller gains (with the values the "
          "table omits), and the rest state", [REST, UNCORR])
def table_5_1(results: Path, out: Path) -> Outcome:
    tr, attrs = load(results, REST)
    _, au = load(results, UNCORR)
    p = {**_params(attrs), **_params(au)}
    from dde.models.sfeir_flat import build, static_radius

    sources = {q.name: q.source for q in build().parameters}
    rows = []
    for sym, key, thesis, unit in TABLE_5_1:
        rows.append({"symbol": sym, "thesis": thesis, "used": p[key], "unit": unit,
                     "source": sources.get(key, "thesis Table 5.1")})
    for sym, key, unit in NOT_IN_TABLE:
        rows.append({"symbol": sym, "thesis": "—", "used": p[key], "unit": unit,
                     "source": sources.get(key, "")})
    rows.append({"symbol": "α̇_d", "thesis": "—", "used": p["tau_alpha_r_slope"], "unit": "rad/s",
                 "source": "assumed: reproduces the thesis' durations (5.1.2)"})
    rows.append({"symbol": "d on the arcs", "thesis": "—",
                 "used": max(abs(p[f"tau_d_r_v{i}"]) for i in range(4)), "unit": "m",
                 "source": "assumed: reproduces the thesis' durations (5.1.2)"})
    rows.append({"symbol": "turning radius ρ", "thesis": "—", "used": p["plan_rho"], "unit": "m",
                 "source": "computed: static tilt at that offset"})
    df = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / "table-5.1.csv", index=False)
    md = to_markdown(df)
    (out / "table-5.1.md").write_text(md + "\n")
    sys_p = {k: p[k] for k in ("m_b", "m_d", "r_i", "k", "g")}
    r_static = static_radius(sys_p)
    r_end = float(tr.column("r")[-1])
    comp = (p["r_i"] - r_end) / p["r_i"]
    ok = abs(r_end - r_static) < 1e-6
    return Outcome(
        [out / "table-5.1.csv", out / "table-5.1.md"],
        [Comparison("Table 5.1 values", "as printed", "used as printed (μ with positive sign)"),
         Comparison("rest radius, d centred and controlled", "—",
                    f"{fmt(r_end, 7)} m vs spring balance r_i − (m_b + m_d) g / 2k = "
                    f"{fmt(r_static, 7)} m; compression {fmt(100 * comp, 3)} % of r_i")],
        verdict="reproduced" if ok else "differs",
        tolerance="every printed value used as printed (μ with the sign of the damping "
                  "erratum); rest radius on the spring balance to 1e-6 m",
        reason="" if ok else "rest radius off the spring balance",
        assumptions=["values the table omits are marked assumed (source column)"],
        table_md=md,
    )

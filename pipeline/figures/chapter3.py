"""Thesis Chapter 3 figures: LQR tracking of a Dubins path by the diff drive (Figs. 3.3–3.5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from dde.figures.base import Comparison, Outcome, fmt, load, register
from dde.figures.style import label, panels, save
from dde.io.summary import to_markdown

RUN = "fig-3.3-diffdrive-lqr"
RUN_RICCATI = "fig-3.3-diffdrive-lqr-riccati"


def _centre(tr, prefix=""):
    x = 0.5 * (tr.column(f"{prefix}x1") + tr.column(f"{prefix}x2"))
    y = 0.5 * (tr.column(f"{prefix}y1") + tr.column(f"{prefix}y2"))
    return x, y


def _dubins_points(attrs) -> np.ndarray:
    """P1…P4 of Fig. 3.3 from the resolved spec's reference (start, transitions, end)."""
    import yaml

    from dde.paths import dubins_path

    ref = yaml.safe_load(attrs["spec"])["controller"]["reference"]
    dp = dubins_path(tuple(ref["start"]), tuple(ref["goal"]), ref["radius"], ref.get("word"))
    return np.vstack([np.asarray(ref["start"], float), dp.segment_end_poses()])


@register("fig-3.3", "Fig. 3.3: desired equilibrium trajectory (circle–line–circle Dubins path)",
          [RUN])
def fig_3_3(results: Path, out: Path) -> Outcome:
    tr, attrs = load(results, RUN)
    xr, yr = tr.reference["x_desired"], tr.reference["y_desired"]
    fig, (a,) = panels(1, "Fig. 3.3 — desired equilibrium trajectory (Dubins path)", size=(5.5, 5))
    a.plot(xr, yr, label="Dubins path")
    pts = _dubins_points(attrs)
    for i, (px, py, _) in enumerate(pts):
        a.plot(px, py, "o", color="C3")
        a.annotate(f"P{i + 1}", (px, py), textcoords="offset points", xytext=(5, 5))
    a.set_aspect("equal", "datalim")
    label(a, "a", "reference path", "x [m]", "y [m]")
    f = save(fig, out / "fig-3.3.png")
    return Outcome([f], [Comparison("path shape", "circle–line–circle, P1…P5",
                                    f"{len(pts)} marked points")],
                   verdict="reproduced in shape",
                   reason="the thesis gives no start, goal, radius or speed",
                   assumptions=["start (0, 0, 0), goal (10, 10, 0), radius 3 m, speed 1 m/s"])


@register("fig-3.4", "Fig. 3.4: torque inputs and wheel rates, linear and nonlinear systems",
          [RUN])
def fig_3_4(results: Path, out: Path) -> Outcome:
    tr, _ = load(results, RUN)
    t = tr.t
    fig, (a, b, c, d) = panels(4, "Fig. 3.4 — torques and wheel rates under LQR", ncols=2)
    for j, name in enumerate(tr.input_names):
        a.plot(t, tr.reference[f"linear_{name}"], label=name)
        b.plot(t, tr.inputs[:, j], label=name)
    label(a, "a", "torques, linear system", "time t [s]", "τ [N·m]")
    label(b, "b", "torques, nonlinear system", "time t [s]", "τ [N·m]")
    for w in ("phi1_dot", "phi2_dot"):
        c.plot(t, tr.reference[f"linear_{w}"], label=w.replace("_dot", "") + " rate")
        d.plot(t, tr.column(w), label=w.replace("_dot", "") + " rate")
    label(c, "c", "wheel rates, linear system", "time t [s]", "φ̇ [rad/s]")
    label(d, "d", "wheel rates, nonlinear system", "time t [s]", "φ̇ [rad/s]")
    f = save(fig, out / "fig-3.4.png")
    line = (t > t[-1] * 0.45) & (t < t[-1] * 0.55)
    w1, w2 = tr.column("phi1_dot"), tr.column("phi2_dot")
    arc = t < 2.0
    return Outcome(
        [f],
        [Comparison("wheel rates on the arcs", "one wheel faster than the other",
                    f"first arc: φ̇1 − φ̇2 = {fmt(np.mean(w1[arc] - w2[arc]), 3)} rad/s"),
         Comparison("wheel rates on the line", "equal",
                    f"|φ̇1 − φ̇2| = {fmt(np.max(np.abs(w1[line] - w2[line])), 3)} rad/s mid-run"),
         Comparison("torque peaks at transitions", "large accelerations demanded",
                    f"max |τ| = {fmt(np.max(np.abs(tr.inputs)), 3)} N·m")],
        verdict="reproduced in shape",
        reason="weights and path are not given in the thesis",
    )


@register("fig-3.5", "Fig. 3.5: x–y paths of the linear and the nonlinear closed loops", [RUN])
def fig_3_5(results: Path, out: Path) -> Outcome:
    tr, _ = load(results, RUN)
    xr, yr = tr.reference["x_desired"], tr.reference["y_desired"]
    xn, yn = _centre(tr)
    xl = 0.5 * (tr.reference["linear_x1"] + tr.reference["linear_x2"])
    yl = 0.5 * (tr.reference["linear_y1"] + tr.reference["linear_y2"])
    fig, (a, b) = panels(2, "Fig. 3.5 — x–y position, linear and nonlinear closed loops",
                         size=(5, 5))
    for ax, (x, y), name in ((a, (xl, yl), "linear"), (b, (xn, yn), "nonlinear")):
        ax.plot(xr, yr, "--", color="gray", label="Dubins path")
        ax.plot(x, y, label=f"{name} model")
        ax.set_aspect("equal", "datalim")
    label(a, "a", "linear model", "x [m]", "y [m]")
    label(b, "b", "nonlinear model", "x [m]", "y [m]")
    f = save(fig, out / "fig-3.5.png")
    gap = float(np.max(np.hypot(xn - xl, yn - yl)))
    err = float(np.max(np.hypot(xn - xr, yn - yr)))
    return Outcome(
        [f],
        [Comparison("linear vs nonlinear", "both follow the path (Fig. 3.5a, b)",
                    f"max distance between the two: {fmt(gap, 3)} m"),
         Comparison("nonlinear tracking", "follows the desired path",
                    f"max distance to the path: {fmt(err, 3)} m")],
        verdict="reproduced in shape" if err < 0.5 else "differs",
        reason=("the thesis shows the paths without a number; dde's nonlinear loop stays "
                "within 0.5 m of the path" if err < 0.5 else
                "the nonlinear loop leaves the Dubins path by more than 0.5 m"),
    )


@register("table-lqr-flavours", "Frozen-time LQR (thesis 5.3.2) against true TVLQR "
          "(Riccati ODE 3.47) on the same diff-drive run", [RUN, RUN_RICCATI])
def table_flavours(results: Path, out: Path) -> Outcome:
    rows = []
    for name, flavour in ((RUN, "frozen"), (RUN_RICCATI, "riccati")):
        tr, attrs = load(results, name)
        m = tr.metadata
        rows.append({"flavour": flavour,
                     "max lateral error to the scheduled point [m]": m["max_lateral_error"],
                     "RMS position error [m]": m["rms_position_error"],
                     "control effort ∫|τ|² dt": m["control_effort"],
                     "RHS evaluations": attrs.get("nfev")})
    df = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / "table-lqr-flavours.csv", index=False)
    md = to_markdown(df)
    (out / "table-lqr-flavours.md").write_text(md + "\n")
    return Outcome([out / "table-lqr-flavours.csv"], table_md=md, verdict="new result",
                   reason="the thesis uses only frozen-time gains")

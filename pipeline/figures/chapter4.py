"""Thesis Chapter 4 figures: the 2D flexible wheel (Figs. 4.2–4.4)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dde.figures.base import Comparison, Outcome, fmt, load, not_reached, register
from dde.figures.style import label, panels, save


def _settling_time(t, y, target, band=0.02):
    """First time after which |y − target| stays within band·|target|."""
    outside = np.abs(y - target) > band * abs(target)
    if not outside.any():
        return 0.0
    last = np.where(outside)[0][-1]
    return float(t[min(last + 1, len(t) - 1)])


@register("fig-4.2", "Fig. 4.2: the 2D disk over flat terrain for constant velocity",
          ["fig-4.2-wheel2d-flat"])
def fig_4_2(results: Path, out: Path) -> Outcome:
    tr, attrs = load(results, "fig-4.2-wheel2d-flat")
    t = tr.t
    fig, (a, b) = panels(2, "Fig. 4.2 — 2D flexible wheel on flat terrain, θ_d = 0.5 t")
    a.plot(t, tr.column("theta_dot"), label="θ̇ (simulated)")
    a.plot(t, tr.reference["theta_dot_desired"], "--", label="θ̇_d = 0.5 rad/s")
    label(a, "a", "rotational velocity", "time t [s]", "θ̇ [rad/s]")
    b.plot(t, tr.column("r"), label="r (simulated)")
    b.axhline(tr.column("r")[0], color="gray", ls=":", label="static radius r0 − mg/k")
    label(b, "b", "wheel radius", "time t [s]", "r [m]")
    f = save(fig, out / "fig-4.2.png")
    thd = tr.column("theta_dot")
    ts = _settling_time(t, thd, 0.5)
    overshoot = (thd.max() - 0.5) / 0.5
    r = tr.column("r")
    claim_holds = ts <= 0.25 and overshoot <= 0.02
    return Outcome(
        [f],
        [
            Comparison("θ̇ reaches 0.5 rad/s", "in 0.2 s, no overshoot",
                       f"enters ±2 % band at {fmt(ts, 3)} s; overshoot {overshoot:.0%}",
                       "the PD law 4.16 is not scaled by the inertia m r² (docs/errata.md)"),
            Comparison("radius increases with speed", "r grows (Fig. 4.2b)",
                       f"r: {fmt(r[0], 5)} → {fmt(r[-1], 5)} m"),
        ],
        verdict="reproduced" if claim_holds else "differs",
        tolerance="settling into ±2 % of 0.5 rad/s by 0.25 s, overshoot ≤ 2 %",
        reason=("" if claim_holds else
                f"the thesis' one quantitative claim (0.5 rad/s in 0.2 s, no overshoot) does "
                f"not hold with the printed gains: θ̇ overshoots by {overshoot:.1%} and "
                f"settles after {fmt(ts, 3)} s, because the PD law 4.16 is not scaled by the "
                "inertia m r²; the radius does grow with speed, as Fig. 4.2b shows"),
        errata="Chapter 4",  # the row "4.16 called PID"
        assumptions=["horizon 5 s", "damping μ = +10 N·s/m (sign erratum)"],
    )


@register("fig-4.3", "Fig. 4.3: single smooth bump used in 2D simulations (4.18)",
          ["fig-4.4-wheel2d-bump"])
def fig_4_3(results: Path, out: Path) -> Outcome:
    tr, attrs = load(results, "fig-4.4-wheel2d-bump")
    import yaml

    spec = yaml.safe_load(attrs["spec"])
    terr = spec["terrain"]
    from dde.terrain import terrain_from_spec

    terrain = terrain_from_spec(terr)
    x = np.linspace(0, 20, 801)
    z = np.asarray(terrain.height(x, np.zeros_like(x), terrain.parameters()), float)
    fig, (a,) = panels(1, "Fig. 4.3 — Gaussian bump f(x) = exp(−(x − 10)²/2)")
    a.plot(x, z, label="terrain f(x)")
    label(a, "a", "bump profile", "x [m]", "height f(x) [m]")
    f = save(fig, out / "fig-4.3.png")
    ok = abs(z.max() - 1.0) < 1e-9 and abs(x[np.argmax(z)] - 10.0) < 1e-9
    return Outcome([f], [Comparison("peak height at x = 10", "1", fmt(z.max()))],
                   verdict="reproduced" if ok else "differs",
                   tolerance="the plotted terrain is 4.18: peak 1 at x = 10 to 1e-9",
                   reason="" if ok else "the terrain is not the bump 4.18")


@register("fig-4.4", "Fig. 4.4: the 2D disk over a bump, radius and velocity",
          ["fig-4.4-wheel2d-bump"])
def fig_4_4(results: Path, out: Path) -> Outcome:
    tr, attrs = load(results, "fig-4.4-wheel2d-bump")
    t, x, r = tr.t, tr.column("x"), tr.column("r")
    V = tr.column("theta_dot") * r
    fig, (a, b, c) = panels(3, "Fig. 4.4 — 2D flexible wheel over the Gaussian bump 4.18")
    a.plot(t, r, label="r")
    label(a, "a", "radius against time", "time t [s]", "r [m]")
    b.plot(x, r, label="r")
    b.axvline(10, color="gray", ls=":", label="bump top x = 10")
    label(b, "b", "radius along the path", "contact position x [m]", "r [m]")
    c.plot(t, V, label="V = θ̇ r")
    label(c, "c", "total velocity", "time t [s]", "V [m/s]")
    f = save(fig, out / "fig-4.4.png")
    if x.max() < 13.0:
        return not_reached([f], float(x.max()), 13.0, "the bump and 1 m after it")
    before = r[(x > 4) & (x < 6)].mean()
    up = r[(x > 8) & (x < 9.8)].max()
    down = r[(x > 10.2) & (x < 12)].max()
    top = r[np.argmin(np.abs(x - 10))]
    after = r[x > x[-1] - 1].mean()
    x_up = x[(x > 8) & (x < 9.8)][np.argmax(r[(x > 8) & (x < 9.8)])]
    shape_ok = up > before and down > before and top < min(up, down) and abs(after - before) < 2e-3
    return Outcome(
        [f],
        [
            Comparison("radius on the slopes", "rises to a maximum near the inflection point",
                       f"max {fmt(up, 5)} m at x = {fmt(x_up, 3)} (inflection at x = 9); "
                       f"flat {fmt(before, 5)} m"),
            Comparison("radius at the top", "decreases again", f"{fmt(top, 5)} m"),
            Comparison("radius after the bump", "returns to its stable value",
                       f"{fmt(after, 5)} m (before: {fmt(before, 5)} m)"),
            Comparison("total velocity over the bump", "increases",
                       f"V max {fmt(V[(x > 8) & (x < 12)].max(), 4)} vs flat "
                       f"{fmt(V[(x > 4) & (x < 6)].mean(), 4)} m/s"),
        ],
        verdict="reproduced in shape" if shape_ok else "differs",
        reason=("the thesis describes the radius over the bump in words only; every phase it "
                "names is there" if shape_ok else "radius shape over the bump does not match"),
        assumptions=["horizon 40 s", "constraint 4.6 as printed (not the material no-slip)"],
    )

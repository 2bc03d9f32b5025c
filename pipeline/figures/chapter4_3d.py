"""Thesis Chapter 4, Sections 4.2–4.3: the 3D flexible disk over bumps (Figs. 4.6–4.10).

Figures read HDF5 only (docs/architecture.md). Velocities are those of the
contact point (x, y, f(x, y)), the thesis' coordinates: ẋ is a state and
ż = ∇f·(ẋ, ẏ); the centre's velocities (4.22) are drawn dashed beside them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from dde.figures.base import Comparison, Outcome, fmt, load, not_reached, register
from dde.figures.style import label, panels, save

GAUSSIAN = "fig-4.6-disk3d-gaussian"
STEP = "fig-4.8-disk3d-step"
WHEEL_2D = "fig-4.4-wheel2d-bump"  # optional: the 2D run for the "identical" claim
STATIC_DEG = (0, 5, 10, 15, 20, 25, 30)
RELEASE_DEG = (10, 20, 30)
STATIC = [f"fig-4.10-disk3d-static-{d:02d}deg" for d in STATIC_DEG]
RELEASE = [f"fig-4.10-disk3d-release-{d:02d}deg" for d in RELEASE_DEG]
RELEASE_WINDOW = 0.01  # s: the acceleration at release is the mean over this window


# --------------------------------------------------------------------------- reading
def _terrain(attrs):
    from dde.terrain import terrain_from_spec

    spec = yaml.safe_load(attrs["spec"])
    return terrain_from_spec(spec["terrain"]), spec


def _params(attrs, spec) -> dict:
    params = attrs.get("parameters")
    if isinstance(params, dict) and "r_i" in params:
        return {k: float(v) for k, v in params.items() if isinstance(v, (int, float))}
    return {k: float(v) for k, v in spec["model"]["params"].items()}


def disk_series(tr, terrain) -> dict[str, np.ndarray]:
    """Contact and centre positions/velocities and ε of a disk trajectory."""
    from dde.models.flexible_disk_3d import geometry
    from dde.terrain import gradient

    x, y, th, r = (tr.column(c) for c in ("x", "y", "theta", "r"))
    xd, yd = tr.column("x_dot"), tr.column("y_dot")
    f, eps, center = geometry(terrain, x, y, th, r)
    gx, gy = gradient(terrain, x, y, terrain.parameters())
    return {
        "t": tr.t, "x": x, "r": r, "phi_dot": tr.column("phi_dot"), "eps": eps, "f": f,
        "x_dot": xd, "z_dot": gx * xd + gy * yd,
        "cx_dot": np.gradient(center[:, 0], tr.t), "cz_dot": np.gradient(center[:, 2], tr.t),
    }


# --------------------------------------------------------------------------- phase analysis
def bump_phases(x, r, xd, center=10.0) -> dict[str, float]:
    """Radius and x-velocity landmarks over a bump at ``center`` (Fig. 4.7)."""
    flat = (x > center - 6) & (x < center - 4)
    up = (x > center - 2) & (x < center - 0.2)
    down = (x > center + 0.2) & (x < center + 2)
    after = x > x[-1] - 1.0
    i_top = int(np.argmin(np.abs(x - center)))
    near_top = (x > center - 0.5) & (x < center + 0.5)
    return {
        "r_flat": float(r[flat].mean()), "r_up": float(r[up].max()),
        "x_up": float(x[up][np.argmax(r[up])]), "r_top": float(r[i_top]),
        "r_down": float(r[down].max()), "x_down": float(x[down][np.argmax(r[down])]),
        "r_after": float(r[after].mean()),
        "v_flat": float(xd[flat].mean()), "v_dip_up": float(xd[up].min()),
        "v_top": float(xd[near_top].max()), "v_dip_down": float(xd[down].min()),
        "v_after": float(xd[after].mean()),
    }


def step_phases(x, r, xd, zd, position=10.0) -> dict[str, float]:
    """Landmarks over the step at ``position`` (Fig. 4.9): dip, rise, settle."""
    flat = (x > position - 6) & (x < position - 4)
    foot = (x > position - 1.5) & (x < position - 0.5)
    across = (x > position - 1.5) & (x < position + 1.5)
    after = x > x[-1] - 1.0
    xa, va, ra = x[across], xd[across], r[across]
    i_min = int(np.argmin(va))
    i_max = i_min + int(np.argmax(va[i_min:]))
    return {
        "v_flat": float(xd[flat].mean()), "v_min": float(va[i_min]), "x_vmin": float(xa[i_min]),
        "v_max": float(va[i_max]), "x_vmax": float(xa[i_max]), "v_after": float(xd[after].mean()),
        "z_max": float(zd[across].max()), "z_after": float(np.abs(zd[after]).max()),
        "r_flat": float(r[flat].mean()), "r_foot": float(r[foot].min()),
        "r_max": float(ra.max()), "x_rmax": float(xa[np.argmax(ra)]),
        "r_after": float(r[after].mean()),
    }


# --------------------------------------------------------------------------- drawing helpers
def _surface(fig, ax, terrain, x_range, y_range, path=None, title=""):
    """Replace 2D axes ``ax`` by a 3D surface of the terrain."""
    pos = ax.get_subplotspec()
    ax.remove()
    ax3 = fig.add_subplot(pos, projection="3d")
    xs = np.linspace(*x_range, 121)
    ys = np.linspace(*y_range, 61)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    Z = np.broadcast_to(np.asarray(terrain.height(X, Y, terrain.parameters()), float), X.shape)
    ax3.plot_surface(X, Y, Z, cmap="terrain", linewidth=0, antialiased=True, alpha=0.85)
    if path is not None:
        px, py, pz = path
        inside = (px >= x_range[0]) & (px <= x_range[1]) & (py >= y_range[0]) & (py <= y_range[1])
        ax3.plot(px[inside], py[inside], pz[inside], color="crimson", lw=1.6, label="contact path")
        ax3.legend(loc="upper left")
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_title(title)
    return ax3


def _velocity_radius_panels(s, title, v2d=None):
    fig, (a, b, c) = panels(3, title)
    a.plot(s["t"], s["x_dot"], label="ẋ (contact)")
    a.plot(s["t"], s["z_dot"], label="ż (contact)")
    a.plot(s["t"], s["cx_dot"], "--", lw=0.9, label="ẋ (centre)")
    a.plot(s["t"], s["cz_dot"], "--", lw=0.9, label="ż (centre)")
    label(a, "a", "x and z velocities", "time t [s]", "velocity [m/s]")
    b.plot(s["t"], s["r"], label="r (3D disk)")
    if v2d is not None:
        b.plot(v2d[0], v2d[1], ":", color="k", label="r (2D wheel, fig-4.4 run)")
    label(b, "b", "radius against time", "time t [s]", "r [m]")
    c.plot(s["t"], s["phi_dot"], label="φ̇")
    c.axhline(0.5, color="gray", ls=":", label="φ̇_d = 0.5 rad/s")
    label(c, "c", "rotational velocity (PD on φ)", "time t [s]", "φ̇ [rad/s]")
    return fig


def _window(s, x_lo, x_hi):
    m = (s["x"] > x_lo) & (s["x"] < x_hi)
    return s["phi_dot"][m]


ASSUMED_DRIVE = ("drive: PD law 4.16 on φ, φ_d = 0.5 t (φ̇_d = 0.5 rad/s, ≈ 0.45 m/s), kp = 100, "
                 "kd = 10 — the thesis gives no law for Section 4.2 and starts at rest")
COMMON = ["μ = +10 N·s/m (sign erratum)", "constraints 4.25–4.26 as printed (no ε̇ term)",
          "λ̇ formulation with γ = 1", "horizon 40 s"]


# --------------------------------------------------------------------------- Fig. 4.6
@register("fig-4.6", "Fig. 4.6: Gaussian bump model (4.33)", [GAUSSIAN])
def fig_4_6(results: Path, out: Path) -> Outcome:
    tr, attrs = load(results, GAUSSIAN)
    terrain, _ = _terrain(attrs)
    x, y = tr.column("x"), tr.column("y")
    z = np.asarray(terrain.height(x, y, terrain.parameters()), float)
    fig, (a, b) = panels(2, "Fig. 4.6 — Gaussian bump f(x, y) = exp(−(x − 10)²/2 − y²/2)")
    _surface(fig, a, terrain, (5.0, 15.0), (-4.0, 4.0), (x, y, z + 0.01), "(a) bump surface")
    xs = np.linspace(0, 20, 801)
    b.plot(xs, np.asarray(terrain.height(xs, 0 * xs, terrain.parameters()), float),
           label="f(x, 0)")
    b.plot(x, z, "--", label="contact path z = f(x, y)")
    label(b, "b", "section y = 0", "x [m]", "height [m]")
    f = save(fig, out / "fig-4.6.png")
    p = terrain.parameters()
    ok = (float(p["amplitude"]), float(p["center_x"]), float(p["center_y"]),
          float(p["sigma_x"]), float(p["sigma_y"])) == (1.0, 10.0, 0.0, 1.0, 1.0)
    return Outcome(
        [f],
        [Comparison("bump 4.33", "centre (10, 0), σ = 1, amplitude 1",
                    f"centre ({fmt(p['center_x'])}, {fmt(p['center_y'])}), "
                    f"σ = ({fmt(p['sigma_x'])}, {fmt(p['sigma_y'])}), peak {fmt(z.max(), 5)} "
                    "on the path"),
         Comparison("disk path", "straight over the top (implied)",
                    f"|y| ≤ {np.abs(y).max():.1e} m, "
                    f"|θ| ≤ {np.abs(tr.column('theta')).max():.1e}")],
        verdict="reproduced" if ok else "differs",
        tolerance="the terrain's parameters are exactly those of 4.33",
        reason="" if ok else "the terrain is not the bump 4.33",
    )


# --------------------------------------------------------------------------- Fig. 4.7
def _optional_2d(results: Path):
    try:
        tr2, _ = load(results, WHEEL_2D)
    except (OSError, FileNotFoundError, ValueError, KeyError):
        return None
    return tr2.t, tr2.column("r")


@register("fig-4.7", "Fig. 4.7: results for the 1st bump model — (a) x and z velocities, "
          "(b) radius", [GAUSSIAN])
def fig_4_7(results: Path, out: Path) -> Outcome:
    tr, attrs = load(results, GAUSSIAN)
    terrain, _ = _terrain(attrs)
    s = disk_series(tr, terrain)
    v2d = _optional_2d(results)
    fig = _velocity_radius_panels(s, "Fig. 4.7 — 3D flexible disk over the Gaussian bump 4.33",
                                  v2d)
    f = save(fig, out / "fig-4.7.png")
    if s["x"].max() < 13.0:
        return not_reached([f], float(s["x"].max()), 13.0, "the bump and 1 m after it")
    ph = bump_phases(s["x"], s["r"], s["x_dot"])
    r_ok = (ph["r_up"] > ph["r_flat"] + 2e-3 and ph["r_down"] > ph["r_flat"] + 2e-3
            and ph["r_top"] < min(ph["r_up"], ph["r_down"]) - 2e-3
            and abs(ph["r_after"] - ph["r_flat"]) < 1e-3)
    v_ok = (ph["v_dip_up"] < ph["v_flat"] < ph["v_top"] and ph["v_dip_down"] < ph["v_flat"]
            and abs(ph["v_after"] - ph["v_flat"]) < 1e-3)
    pd = _window(s, 8.0, 12.0)
    comps = [
        Comparison("radius going up", "increases to a maximum",
                   f"{fmt(ph['r_flat'], 5)} → {fmt(ph['r_up'], 5)} m at x = {fmt(ph['x_up'], 3)} "
                   "(steepest point x = 9)"),
        Comparison("radius near the top", "decreases",
                   f"{fmt(ph['r_top'], 5)} m at x = 10"),
        Comparison("radius going down", "increases to the maximum again",
                   f"{fmt(ph['r_down'], 5)} m at x = {fmt(ph['x_down'], 3)}"),
        Comparison("radius after the bump", "back to the flat-terrain value",
                   f"{fmt(ph['r_after'], 5)} m (before {fmt(ph['r_flat'], 5)} m)"),
        Comparison("x velocity", "slight decrease on the bump, sharp increase over it, "
                   "drop again, then flat value",
                   f"{fmt(ph['v_flat'], 4)} → {fmt(ph['v_dip_up'], 4)} → {fmt(ph['v_top'], 4)} "
                   f"→ {fmt(ph['v_dip_down'], 4)} → {fmt(ph['v_after'], 4)} m/s",
                   "contact-point ẋ; with 4.25 ẋ = r φ̇ cos ε"),
        Comparison("z velocity", "complementary to the bump (up, then down)",
                   f"max {fmt(s['z_dot'].max(), 3)}, min {fmt(s['z_dot'].min(), 3)} m/s"),
        Comparison("φ̇ over the bump", "kept constant",
                   f"{fmt(pd.min(), 3)} … {fmt(pd.max(), 3)} rad/s (x in 8…12)",
                   "the PD law 4.16 does not hold φ̇ tightly on the bump"),
    ]
    if v2d is not None and len(v2d[0]) == len(s["t"]) and np.allclose(v2d[0], s["t"]):
        d = float(np.max(np.abs(v2d[1] - s["r"])))
        comps.append(Comparison("3D vs 2D (Fig. 4.4)", "identical",
                                f"max |r_3D − r_2D| = {d:.1e} m over 40 s"))
    ok = r_ok and v_ok
    return Outcome(
        [f], comps,
        verdict="reproduced in shape" if ok else "differs",
        reason=("the thesis describes the phases over the bump in words; each is there (the "
                "ẋ peak over the top comes from constraint 4.25 as printed, docs/errata.md)"
                if ok else "phase structure over the bump does not match the text"),
        assumptions=[ASSUMED_DRIVE, *COMMON],
    )


# --------------------------------------------------------------------------- Fig. 4.8
@register("fig-4.8", "Fig. 4.8: 2nd bump model going from 0 to 0.5", [STEP])
def fig_4_8(results: Path, out: Path) -> Outcome:
    tr, attrs = load(results, STEP)
    terrain, _ = _terrain(attrs)
    x, y = tr.column("x"), tr.column("y")
    z = np.asarray(terrain.height(x, y, terrain.parameters()), float)
    fig, (a, b) = panels(2, "Fig. 4.8 — smooth step from 0 to 0.5")
    _surface(fig, a, terrain, (5.0, 15.0), (-4.0, 4.0), (x, y, z + 0.01), "(a) step surface")
    xs = np.linspace(0, 20, 801)
    zs = np.asarray(terrain.height(xs, 0 * xs, terrain.parameters()), float)
    b.plot(xs, zs, label="f(x, 0)")
    label(b, "b", "section y = 0", "x [m]", "height [m]")
    f = save(fig, out / "fig-4.8.png")
    p = terrain.parameters()
    slope = np.degrees(np.arctan((p["z1"] - p["z0"]) / p["width"]))
    return Outcome(
        [f],
        [Comparison("heights", "0 → 0.5", f"{fmt(zs[0], 3)} → {fmt(zs[-1], 3)}"),
         Comparison("shape", "not given", f"tanh step at x = {fmt(p['position'])}, width "
                    f"{fmt(p['width'])} m, max slope {fmt(slope, 3)}°", "assumed")],
        verdict="reproduced in shape",
        reason="the thesis prints only the two heights; position and width are assumed",
        assumptions=["step at x = 10, width 1 m (tanh profile)"],
    )


# --------------------------------------------------------------------------- Fig. 4.9
@register("fig-4.9", "Fig. 4.9: results for the 2nd bump model — (a) x and z velocities, "
          "(b) radius", [STEP])
def fig_4_9(results: Path, out: Path) -> Outcome:
    tr, attrs = load(results, STEP)
    terrain, _ = _terrain(attrs)
    s = disk_series(tr, terrain)
    fig = _velocity_radius_panels(s, "Fig. 4.9 — 3D flexible disk over the step 0 → 0.5")
    f = save(fig, out / "fig-4.9.png")
    pos = terrain.parameters()["position"]
    if s["x"].max() < pos + 2.5:
        return not_reached([f], float(s["x"].max()), pos + 2.5, "the step and 1 m after it")
    ph = step_phases(s["x"], s["r"], s["x_dot"], s["z_dot"], pos)
    v_ok = (ph["v_min"] < ph["v_flat"] - 1e-3 and ph["v_max"] > ph["v_min"] + 1e-3
            and ph["x_vmax"] > ph["x_vmin"] and abs(ph["v_after"] - ph["v_flat"]) < 1e-3)
    z_ok = ph["z_max"] > 0.05 and ph["z_after"] < 1e-3
    r_ok = (ph["r_foot"] < ph["r_flat"] and ph["r_max"] > ph["r_flat"] + 2e-3
            and abs(ph["r_after"] - ph["r_flat"]) < 1e-3)
    pd = _window(s, pos - 2, pos + 2)
    ok = v_ok and z_ok and r_ok
    return Outcome(
        [f],
        [
            Comparison("x velocity", "first decreases, then increases to a maximum, then "
                       "constant on the plateau",
                       f"{fmt(ph['v_flat'], 4)} → min {fmt(ph['v_min'], 4)} (x = "
                       f"{fmt(ph['x_vmin'], 3)}) → max {fmt(ph['v_max'], 4)} (x = "
                       f"{fmt(ph['x_vmax'], 3)}) → {fmt(ph['v_after'], 4)} m/s",
                       "maximum above the flat value" if ph["v_max"] > ph["v_flat"] else
                       "maximum below the flat value"),
            Comparison("z velocity", "increases, then back to 0 soon after",
                       f"max {fmt(ph['z_max'], 3)} m/s, |ż| ≤ {ph['z_after']:.1e} at the end"),
            Comparison("radius at the foot", "decreases slightly",
                       f"{fmt(ph['r_flat'], 5)} → {fmt(ph['r_foot'], 5)} m "
                       f"(−{(ph['r_flat'] - ph['r_foot']) * 1e3:.2f} mm)"),
            Comparison("radius on the step", "increases to a maximum, then back",
                       f"max {fmt(ph['r_max'], 5)} m at x = {fmt(ph['x_rmax'], 3)}, end "
                       f"{fmt(ph['r_after'], 5)} m"),
            Comparison("φ̇ on the step", "(kept constant)",
                       f"{fmt(pd.min(), 3)} … {fmt(pd.max(), 3)} rad/s"),
        ],
        verdict="reproduced in shape" if ok else "differs",
        reason=("the thesis describes the phases over the step in words; each is there"
                if ok else "phase structure over the step does not match the text"),
        assumptions=[ASSUMED_DRIVE, "step at x = 10, width 1 m", *COMMON],
    )


# --------------------------------------------------------------------------- Fig. 4.10
def static_points(results: Path):
    """(ε, r, a_hold, r_analytic) of the held runs; a_hold = |λ₁| cos ε / m."""
    from dde.models.flexible_disk_3d import static_radius

    rows = []
    for name in STATIC:
        tr, attrs = load(results, name)
        terrain, spec = _terrain(attrs)
        prm = _params(attrs, spec)
        s = disk_series(tr, terrain)
        tail = s["t"] > s["t"][-1] - 1.0
        eps = float(np.mean(s["eps"][tail]))
        th = tr.column("theta")[tail]
        lam1, lam2 = tr.column("lambda_1_dot")[tail], tr.column("lambda_2_dot")[tail]
        f_t = (lam1 * np.cos(th) + lam2 * np.sin(th)) * np.cos(eps)  # along the slope
        rows.append((eps, float(np.mean(s["r"][tail])), float(np.abs(np.mean(f_t))) / prm["m"],
                     static_radius(prm, eps), prm))
    return rows


def release_points(results: Path):
    """(ε, a at release) of the released runs: along-slope acceleration of the contact."""
    rows = []
    for name in RELEASE:
        tr, attrs = load(results, name)
        terrain, spec = _terrain(attrs)
        s = disk_series(tr, terrain)
        speed = s["x_dot"] / np.cos(s["eps"])  # along the slope (θ = 0)
        w = s["t"] <= RELEASE_WINDOW + 1e-12
        a = np.polyfit(s["t"][w], speed[w], 1)[0]
        rows.append((float(s["eps"][0]), float(abs(a)), _params(attrs, spec)))
    return rows


@register("fig-4.10", "Fig. 4.10 / eqs. 4.34–4.35: static disk on a slope — radius and "
          "acceleration against slope angle", STATIC + RELEASE)
def fig_4_10(results: Path, out: Path) -> Outcome:
    held = static_points(results)
    rel = release_points(results)
    prm = held[0][4]
    g, k, m = prm["g"], prm["k"], prm["m"]
    eps = np.array([h[0] for h in held])
    r_sim = np.array([h[1] for h in held])
    a_hold = np.array([h[2] for h in held])
    r_an = np.array([h[3] for h in held])
    e_rel = np.array([h[0] for h in rel])
    a_rel = np.array([h[1] for h in rel])
    grid = np.radians(np.linspace(0, 35, 141))
    fig, (a, b) = panels(2, "Fig. 4.10 — static bump analysis (4.34–4.35), analytic vs simulated")
    a.plot(np.degrees(grid), prm["r_i"] - m * g * np.cos(grid) / k,
           label="4.35: r0 − m g cos ε / k")
    a.plot(np.degrees(eps), r_sim, "o", label="simulated, held on the slope")
    label(a, "a", "radius against slope", "slope angle ε [deg]", "r [m]")
    b.plot(np.degrees(grid), g * np.sin(grid), label="4.34: a = g sin ε")
    b.plot(np.degrees(eps), a_hold, "o", label="held: contact force along slope / m")
    b.plot(np.degrees(grid), g * np.sin(grid) / 2, "--",
           label="rolling ring: g sin ε / (1 + J/(m r²)), J = m r²")
    b.plot(np.degrees(e_rel), a_rel, "s", label="released: acceleration at release")
    label(b, "b", "acceleration against slope", "slope angle ε [deg]", "a [m/s²]")
    f = save(fig, out / "fig-4.10.png")
    dr = float(np.max(np.abs(r_sim - r_an)))
    da = float(np.max(np.abs(a_hold - g * np.sin(eps))))
    ratio = a_rel / (g * np.sin(e_rel))
    ok = dr < 1e-6 and da < 1e-6
    return Outcome(
        [f],
        [
            Comparison("radius 4.35", "r = r0 − m g cos ε / k (larger on a slope)",
                       f"max |r_sim − r_4.35| = {dr:.1e} m over ε = 0…30°; r: "
                       f"{fmt(r_sim[0], 5)} → {fmt(r_sim[-1], 5)} m"),
            Comparison("along-slope force 4.34", "m g sin ε = m a",
                       f"max |F_t/m − g sin ε| = {da:.1e} m/s² (held disk)"),
            Comparison("acceleration of the released disk", "a = g sin ε (4.34)",
                       "a / (g sin ε) = " + ", ".join(f"{v:.4f}" for v in ratio)
                       + f" at ε = {', '.join(f'{np.degrees(e):.0f}°' for e in e_rel)}",
                       "4.34 omits the rolling inertia: a rim-mass disk rolls down at "
                       "g sin ε / 2"),
        ],
        verdict="not a data figure",
        reason=("the thesis' Fig. 4.10 is a schematic (\"a static figure showing the disk on "
                "a bump\"); dde draws instead the analysis of 4.34–4.35 it illustrates, "
                "analytic against simulated: "
                + ("4.35 and 4.34 as a force balance hold to integration tolerance (1e-6); "
                   "as the acceleration of a free rolling disk 4.34 is twice too large" if ok
                   else "the held equilibrium does NOT match 4.34–4.35")),
        errata="Eq. 4.34: a force balance, not the acceleration of the rolling disk",
        assumptions=["inclined plane = step terrain of width 1e4 m (no plane type)",
                     "held by the PD law 4.16 on φ with φ_d = 0 (assumed)",
                     "released runs: acceleration over the first 10 ms",
                     "μ = +10 N·s/m (sign erratum)"],
    )

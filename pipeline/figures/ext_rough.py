"""Beyond the thesis (issue 19): the 13-coordinate rough-terrain vehicle in closed loop.

``fig-ext-rough-closed-loop``: the Fig. 5.13 bump under wheel 1 with no correction, with
the thesis' open-loop disk schedule (fig-5.13-*) and under LQR through τ_d, τ_α
(ext-rough-bump-lqr); and a field of six bumps, the thesis' open-loop law against the
same LQR (ext-rough-field-*). Plotted against the axle centre's x, since the open-loop
runs start at rest and the LQR runs at speed. Metrics are recomputed from the stored
trajectories by the model's ``metrics`` (``mean_heading_change_after_bump``: mean
θ − θ(0) from 2 s after the wheels leave the relief to the end; ``final_heading_change``:
θ − θ(0) at the end).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from dde.figures.base import Comparison, Outcome, fmt, load, register
from dde.figures.style import label, panels, save

BUMP = {"no correction (thesis law)": "fig-5.13-rough-bump-uncorrected",
        "open-loop correction (thesis)": "fig-5.13-rough-bump-corrected",
        "LQR (τ_d, τ_α)": "ext-rough-bump-lqr"}
FIELD = {"open loop, disk centred (thesis law)": "ext-rough-field-open",
         "LQR (τ_d, τ_α)": "ext-rough-field-lqr"}
DUBINS = {"open-loop schedule (thesis, ρ 12.5 m)": "fig-5.11-rough-dubins-flat",
          "LQR (τ_d, τ_α), ρ 15 m": "ext-dubins-rough-flat",
          "open-loop schedule over five bumps": "ext-dubins-rough-field-open",
          "LQR over five bumps": "ext-dubins-rough-field-lqr"}
DUBINS_BUMPS = ((6.33, 0.03), (11.05, 6.82), (16.16, 13.31), (15.22, 21.76), (22.14, 26.28))
COLOURS = {"no correction (thesis law)": ("C7", "-"), "open-loop correction (thesis)": ("C1", "--"),
           "LQR (τ_d, τ_α)": ("C0", "-"), "open loop, disk centred (thesis law)": ("C7", "-"),
           "open-loop schedule (thesis, ρ 12.5 m)": ("C1", "--"),
           "LQR (τ_d, τ_α), ρ 15 m": ("C0", "-"),
           "open-loop schedule over five bumps": ("C5", ":"),
           "LQR over five bumps": ("C2", "--")}
NAN = float("nan")
HEADING_TARGET, ENDPOINT_TARGET = 0.005, 0.1  # rad, m: issue 19
ASSUMED = ["LQR: one gain from the linearization of the 34-state λ̇ system about steady "
           "rolling on flat ground at 2.6 m/s (radii from the model); λ1–λ8, φ, α, α̇ left "
           "out; no feedforward (the nominal inputs are 0); start on the nominal",
           "the six-bump field is hand-placed (heights 0.15–0.4 m)"]


def _params(attrs) -> dict:
    raw = attrs.get("parameters", "{}")
    params = json.loads(raw) if isinstance(raw, str) else dict(raw)
    return {k: float(v) for k, v in params.items()}


def _load(results: Path, runs: dict) -> dict:
    from dde.models.rough_terrain_vehicle import metrics, trajectory_centre

    out = {}
    for lab, name in runs.items():
        tr, attrs = load(results, name)
        params = _params(attrs)
        x, y = trajectory_centre(tr, params)
        out[lab] = (tr, x, y, metrics(tr, params))
    return out


@register("fig-ext-rough-closed-loop",
          "Beyond the thesis: the rough-terrain vehicle (13 coordinates) under LQR through "
          "τ_d, τ_α: the Fig. 5.12 Dubins problem on flat ground and the Fig. 5.13 bump "
          "against the thesis' open-loop schedules, and a six-bump field",
          [*DUBINS.values(), *BUMP.values(), *FIELD.values()])
def fig_ext_rough_closed_loop(results: Path, out: Path) -> Outcome:
    from dde.paths import dubins_path

    dub = _load(results, DUBINS)
    bump = _load(results, BUMP)
    field = _load(results, FIELD)
    fig, (e1, e2, a, b, c, d) = panels(6, "Beyond the thesis — the rough-terrain vehicle in "
                                       "closed loop (LQR through τ_d, τ_α)", ncols=2,
                                       size=(5.4, 3.3))
    for rho, ls in ((12.5, ":"), (15.0, "-.")):
        path = dubins_path((0.0, 0.0, 0.0), (30.0, 30.0, 0.0), rho).sample(0.1)
        e1.plot(path.x, path.y, ls, color="k", lw=1.0, label=f"Dubins path ρ = {rho:g} m")
    for lab, (_tr, x, y, _m) in dub.items():
        col, ls = COLOURS[lab]
        e1.plot(x, y, color=col, ls=ls, label=lab)
    e1.plot(*np.array(DUBINS_BUMPS).T, "o", mfc="none", color="C5", ms=9,
            label="bump centres (five-bump runs)")
    e1.plot(30.0, 30.0, "k*", ms=9, label="goal")
    e1.set_aspect("equal", adjustable="datalim")
    label(e1, "a", "Fig. 5.12 problem, flat and over five bumps: axle centre", "x [m]",
          "y [m]")
    tr, x, y, m = dub["LQR (τ_d, τ_α), ρ 15 m"]
    if "path_x" in tr.reference:
        from dde.control.tracking import project_onto_path

        err = project_onto_path(tr.t, x, y, tr.column("theta"), tr.reference["path_x"],
                                tr.reference["path_y"], tr.reference["path_theta"])
        e2.plot(tr.t, err.cross_track, color="C0", label="cross-track error")
        e2.plot(tr.t, err.along_track_lag, color="C2", ls="--", label="along-track lag")
    e2.plot(tr.t, tr.column("d"), color="C3", ls=":", label="disk offset d [m]")
    label(e2, "b", "LQR on the Dubins path: errors of the axle centre", "time t [s]",
          "error [m], d [m]")
    for lab, (tr, x, _, _) in bump.items():
        col, ls = COLOURS[lab]
        a.plot(x, tr.column("theta") - tr.column("theta")[0], color=col, ls=ls, label=lab)
        b.plot(x, tr.column("d"), color=col, ls=ls, label=lab)
    for ax in (a, b):
        ax.axvline(15.0, color="gray", lw=0.8, alpha=0.6)
        ax.set_xlim(0, 60)
    label(a, "c", "bump under wheel 1 (x = 15 m): heading", "axle centre x [m]",
          "θ − θ(0) [rad]")
    b.axhline(1.25, color="k", lw=0.8, ls=":", label="half axle ±1.25 m")
    b.axhline(-1.25, color="k", lw=0.8, ls=":")
    label(b, "d", "bump: disk offset", "axle centre x [m]", "d [m]")
    for lab, (tr, x, y, _) in field.items():
        col, ls = COLOURS[lab]
        c.plot(x, y - y[0], color=col, ls=ls, label=lab)
        d.plot(x, tr.column("theta") - tr.column("theta")[0], color=col, ls=ls, label=lab)
    for ax in (c, d):
        for xc in (10.0, 16.0, 22.0, 28.0, 33.0, 40.0):
            ax.axvline(xc, color="gray", lw=0.6, alpha=0.5)
    label(c, "e", "six-bump field: lateral offset", "axle centre x [m]", "y − y(0) [m]")
    label(d, "f", "six-bump field: heading", "axle centre x [m]", "θ − θ(0) [rad]")
    f = save(fig, out / "fig-ext-rough-closed-loop.png")

    class _M(dict):  # a metric missing (QUICK horizons end before the relief) is NaN
        def __getitem__(self, k):
            return self.get(k, NAN)

    mb = {lab: _M(v[3]) for lab, v in bump.items()}
    mf = {lab: _M(v[3]) for lab, v in field.items()}
    md = {lab: _M(v[3]) for lab, v in dub.items()}
    lqr = mb["LQR (τ_d, τ_α)"]
    mean = "mean_heading_change_after_bump"
    dl, do = md["LQR (τ_d, τ_α), ρ 15 m"], md["open-loop schedule (thesis, ρ 12.5 m)"]
    d_max = float(np.max(np.abs(bump["LQR (τ_d, τ_α)"][0].column("d"))))
    ok = bool(abs(lqr["mean_heading_change_after_bump"]) <= HEADING_TARGET and d_max < 1.25
              and dl["endpoint_error"] <= ENDPOINT_TARGET)
    rows = [
        Comparison("Fig. 5.12 problem, flat ground: endpoint error",
                   "open loop 0.913 m (thesis); issue 19 target for the closed loop ≤ 0.1 m",
                   f"LQR {fmt(dl['endpoint_error'], 3)} m at the arrival "
                   f"({fmt(dl['t_arrival'], 4)} s; max cross-track "
                   f"{fmt(dl['max_cross_track_error'], 3)} m, heading "
                   f"{fmt(dl['max_heading_error'], 3)} rad); dde's open-loop replay "
                   f"{fmt(do['position_error'], 3)} m"),
        Comparison("Fig. 5.12 problem over five bumps: endpoint error", "—",
                   f"LQR {fmt(md['LQR over five bumps']['endpoint_error'], 3)} m (max "
                   f"cross-track {fmt(md['LQR over five bumps']['max_cross_track_error'], 3)}"
                   f" m); open-loop schedule "
                   f"{fmt(md['open-loop schedule over five bumps']['position_error'], 3)} m"),
        Comparison("bump: mean heading change from 2 s after the bump to the end",
                   "open-loop correction cancels it (Fig. 5.13); issue 19 target for the "
                   "closed loop ≤ 0.005 rad",
                   f"LQR {fmt(lqr['mean_heading_change_after_bump'], 3)} rad (at the end "
                   f"{fmt(lqr['final_heading_change'], 3)} rad); open-loop correction "
                   f"{fmt(mb['open-loop correction (thesis)'][mean], 3)}"
                   " rad; uncorrected "
                   f"{fmt(mb['no correction (thesis law)'][mean], 3)}"
                   " rad"),
        Comparison("bump: lateral offset at the end", "—",
                   f"LQR {fmt(lqr['lateral_offset_final'], 3)} m; open-loop correction "
                   f"{fmt(mb['open-loop correction (thesis)']['lateral_offset_final'], 3)} m; "
                   f"uncorrected "
                   f"{fmt(mb['no correction (thesis law)']['lateral_offset_final'], 3)} m"),
        Comparison("bump: disk excursion (LQR)", "|d| ≤ 1.25 m (on the axle)",
                   f"max |d| = {fmt(d_max, 3)} m; peak heading swing on the bump "
                   f"{fmt(lqr['heading_peak'], 3)} rad"),
        Comparison("six-bump field (straight line): lateral offset at the end / mean heading "
                   "change after the last bump", "—",
                   f"LQR {fmt(mf['LQR (τ_d, τ_α)']['lateral_offset_final'], 3)} m / "
                   f"{fmt(mf['LQR (τ_d, τ_α)']['mean_heading_change_after_bump'], 3)} rad; "
                   "open loop "
                   f"{fmt(mf['open loop, disk centred (thesis law)']['lateral_offset_final'], 3)}"
                   " m / "
                   f"{fmt(mf['open loop, disk centred (thesis law)'][mean], 3)}"
                   " rad"),
    ]
    reason = ("beyond the thesis: Section 5.2 applies open-loop schedules only"
              + ("" if ok else "; an issue-19 target is missed (see above)"))
    return Outcome([f], rows, verdict="target met" if ok else "target missed", reason=reason,
                   assumptions=ASSUMED)

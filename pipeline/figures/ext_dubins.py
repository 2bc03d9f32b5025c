"""Beyond the thesis (issue 19): closed-loop Dubins-path following (docs/extensions.md).

``fig-ext-dubins-simplified3d``: the simplified 3D model under LQR along the whole
Fig. 5.12 Dubins problem (0, 0, 0) → (30, 30, 0), on the blended, dynamically
consistent contact-midpoint nominal (frozen-time and Riccati gains), against the
exact Dubins curvature with the thesis' per-instant steady-turn nominal, and with a
0.4 rad β impulse on the first arc. The errors are those of
``dde.control.tracking`` (cross-track to the path, along-track lag, heading),
recomputed from the stored trajectories by the model's ``metrics``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from dde.figures.base import Comparison, Outcome, fmt, load, register
from dde.figures.style import label, panels, save

BASE = "ext-dubins-simplified3d"
RUNS = {"frozen": BASE, "riccati": f"{BASE}-riccati", "exact Dubins, steady-turn nominal":
        f"{BASE}-unblended", "β impulse, frozen": f"{BASE}-beta",
        "β impulse, riccati": f"{BASE}-beta-riccati"}
STYLE = {"frozen": ("C0", "-"), "riccati": ("C3", "--"),
         "exact Dubins, steady-turn nominal": ("C7", "-"), "β impulse, frozen": ("C2", "-"),
         "β impulse, riccati": ("C1", "--")}
# issue 19, "What must hold"
CROSS_SETTLED, CROSS_ALL, ENDPOINT, BETA_TOL, BETA_RECOVERY = 0.05, 0.15, 0.05, 0.01, 6.0
ASSUMED = ["Dubins LSR, radius 6 m, 2 m/s, 2 s straight before; curvature jumps blended "
           "over 1 m (C² quintic smoothstep); the contact midpoint follows the path",
           "start on the nominal (at speed, steady line height); weights, γ and exclusions "
           "of fig-5.14; β impulse 0.4 rad raw at 3.5 s (first arc)"]


class _M(dict):
    def __getitem__(self, k):
        return self.get(k, float("nan"))


def _params(attrs) -> dict:
    raw = attrs.get("parameters", "{}")
    params = json.loads(raw) if isinstance(raw, str) else dict(raw)
    return {k: float(v) for k, v in params.items()}


def _load(results: Path) -> dict:
    from dde.models.simplified_3d import metrics

    out = {}
    for lab, name in RUNS.items():
        tr, attrs = load(results, name)
        out[lab] = (tr, metrics(tr, _params(attrs)))
    return out


def _cross_track(tr) -> np.ndarray:
    from dde.control.tracking import project_onto_path
    from dde.models.simplified_3d import contact_midpoint

    ref = tr.reference
    if "path_x" in ref:
        x, y = contact_midpoint(tr)
        return project_onto_path(tr.t, x, y, tr.column("theta"), ref["path_x"], ref["path_y"],
                                 ref["path_theta"]).cross_track
    return project_onto_path(tr.t, tr.column("x"), tr.column("y"), tr.column("theta"),
                             ref["x_desired"], ref["y_desired"], ref["theta_desired"]).cross_track


@register("fig-ext-dubins-simplified3d",
          "Beyond the thesis: the simplified 3D model under LQR along the Fig. 5.12 Dubins "
          "path (0, 0, 0) → (30, 30, 0): path, cross-track error, β after a 0.4 rad impulse "
          "on an arc, nominal lean", list(RUNS.values()))
def fig_ext_dubins_simplified3d(results: Path, out: Path) -> Outcome:
    from dde.control.tracking import curvature_change_mask
    from dde.models.simplified_3d import contact_midpoint
    from dde.paths import dubins_path

    data = _load(results)
    for lab in data:  # a metric missing (QUICK horizons end before the arrival) is NaN
        data[lab] = (data[lab][0], _M(data[lab][1]))
    fig, (a, b, c, d) = panels(4, "Beyond the thesis — LQR along a whole Dubins path "
                               "(simplified 3D model)", ncols=2, size=(5.4, 3.6))
    tr0, m0 = data["frozen"]
    ref = tr0.reference
    goal = [float(ref[f"path_goal_{k}"][0]) for k in ("x", "y", "theta")]
    exact = dubins_path((0.0, 0.0, 0.0), tuple(goal), 6.0).sample(0.05)
    a.plot(exact.x, exact.y, ":", color="k", lw=2.0, label="Dubins path (exact)")
    a.plot(ref["path_x"], ref["path_y"], "-", color="0.6", lw=0.8, label="blended reference")
    for lab in ("frozen", "β impulse, frozen"):
        tr = data[lab][0]
        x, y = contact_midpoint(tr)
        col, ls = STYLE[lab]
        a.plot(x, y, color=col, ls=ls, label=f"{lab} (contact midpoint)")
    a.plot(*goal[:2], "k*", ms=9, label="goal")
    a.set_aspect("equal", adjustable="datalim")
    label(a, "a", "x–y path", "x [m]", "y [m]")

    busy = curvature_change_mask(tr0.t, ref["path_kappa"], 1.0)
    for lab in ("frozen", "riccati", "exact Dubins, steady-turn nominal"):
        tr = data[lab][0]
        col, ls = STYLE[lab]
        b.semilogy(tr.t, np.maximum(np.abs(_cross_track(tr)), 1e-7), color=col, ls=ls,
                   label=lab)
    b.fill_between(tr0.t, 1e-7, 1.0, where=busy, color="0.85", step="mid",
                   label="≤ 1 s after a curvature change")
    b.axhline(CROSS_SETTLED, color="k", lw=0.8, ls="--", label="targets 0.05 / 0.15 m")
    b.axhline(CROSS_ALL, color="k", lw=0.8, ls="--")
    b.set_ylim(1e-7, 1.0)
    label(b, "b", "cross-track error |e_c| (to the path)", "time t [s]", "|e_c| [m]")

    times = []
    for lab in ("β impulse, frozen", "β impulse, riccati"):
        tr, m = data[lab]
        col, ls = STYLE[lab]
        c.plot(tr.t, tr.column("beta") - tr.reference["beta_desired"], color=col, ls=ls,
               label=lab)
        times = [float(v) for v in m.get("disturbance_times", "").split(",") if v.strip()]
    c.axhspan(-BETA_TOL, BETA_TOL, color="C2", alpha=0.15, label="±0.01 rad")
    for td in times:
        c.axvline(td, color="gray", lw=0.8)
    label(c, "c", "β − β̄ after the 0.4 rad impulse", "time t [s]", "β − β̄ [rad]")

    ex = data["exact Dubins, steady-turn nominal"][0]
    d.plot(tr0.t, tr0.reference["beta_desired"], color="C0", label="β̄, blended nominal")
    d.plot(ex.t, ex.reference["beta_desired"], ":", color="C7", label="β̄, steady-turn nominal")
    d.plot(tr0.t, tr0.column("beta"), "--", color="C3", lw=0.9, label="β, frozen run")
    label(d, "d", "nominal lean through the joins", "time t [s]", "β [rad]")
    f = save(fig, out / "fig-ext-dubins-simplified3d.png")

    rows = []
    ok = True
    for lab in ("frozen", "riccati"):
        m = data[lab][1]
        good = bool(m["max_cross_track_error_settled"] <= CROSS_SETTLED
                and m["max_cross_track_error"] <= CROSS_ALL and m["endpoint_error"] <= ENDPOINT)
        ok &= good
        rows.append(Comparison(
            f"{lab}: tracking", "— (not run in the thesis; issue 19 targets: cross-track "
            "≤ 0.05 m settled, ≤ 0.15 m everywhere, endpoint ≤ 0.05 m)",
            f"cross-track max {fmt(m['max_cross_track_error'], 3)} m, settled "
            f"{fmt(m['max_cross_track_error_settled'], 3)} m; along-track lag "
            f"{fmt(m['max_along_track_lag'], 3)} m; heading {fmt(m['max_heading_error'], 3)} "
            f"rad; endpoint {fmt(m['endpoint_error'], 3)} m (the blended path itself misses "
            f"the goal by {fmt(m['reference_goal_miss'], 3)} m)"))
    mu = data["exact Dubins, steady-turn nominal"][1]
    rows.append(Comparison(
        "exact Dubins curvature, steady-turn nominal", "the conclusion's \"a combination of "
        "the two\"", f"cross-track max {fmt(mu['max_cross_track_error'], 3)} m, endpoint "
        f"{fmt(mu['endpoint_error'], 3)} m: β̄ jumps at each join"))
    for lab in ("β impulse, frozen", "β impulse, riccati"):
        m = data[lab][1]
        rec = m.get("beta_recovery_1", float("nan"))
        ok &= bool(rec <= BETA_RECOVERY)
        rows.append(Comparison(
            f"{lab}: β recovery", "— (issue 19 target: |β − β̄| < 0.01 rad within 6 s)",
            f"{fmt(rec, 3)} s; max cross-track {fmt(m['max_cross_track_error'], 3)} m, "
            f"endpoint {fmt(m['endpoint_error'], 3)} m"))
    reason = ("beyond the thesis: its conclusion proposes, but never runs, a Dubins path "
              "under LQR" + ("" if ok else "; an issue-19 target is missed (see above)"))
    return Outcome([f], rows, verdict="target met" if ok else "target missed", reason=reason,
                   assumptions=ASSUMED)

"""Tracking errors against any planar reference path (beyond the thesis, docs/extensions.md).

The thesis judges tracking by the state minus the desired state at the same time
(Figs. 5.14–5.20), which on a curved path mixes two different things: how far the
vehicle is from the path (cross-track) and how far behind its schedule it is
(along-track). Here each sample of the vehicle is projected onto the reference
polyline (the reference sampled on the output grid, so its chords are within
v² dt² κ / 8 of the path: 8 µm at 2 m/s, dt = 0.01 s on a 6 m arc):

- cross-track error e_c: signed distance to the nearest point of the path (left of the
  path's direction positive);
- along-track lag: arc length of the reference point *due* at that time minus the arc
  length of the projection (positive: behind schedule);
- heading error: vehicle heading minus the path tangent at the projection, wrapped;
- endpoint error: distance from the goal at the arrival time.

The projection searches the path segments within ``window`` seconds of the sample's
own reference time, so a path that passes near itself (RLR, LRL, loops) is not
confused with its other branch. A sample beyond either end of the reference (ahead of
its last point, behind its first) is measured against the end tangent: its distance
along the tangent is along-track, not cross-track.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PathErrors:
    cross_track: np.ndarray  # (n,) signed distance to the path [m], left positive
    along_track_lag: np.ndarray  # (n,) scheduled minus projected arc length [m]
    heading: np.ndarray  # (n,) heading minus path tangent at the projection [rad]
    s_projection: np.ndarray  # (n,) arc length of the projection [m]


def wrap(a):
    """Angle(s) wrapped to (−π, π]."""
    return -((-np.asarray(a, float) + np.pi) % (2 * np.pi) - np.pi)


def project_onto_path(t, x, y, heading, xr, yr, psir, window: float = 3.0) -> PathErrors:
    """Project the vehicle samples (x, y, heading)(t) onto the reference polyline
    (xr, yr, ψr)(t) (the same time grid), searching ± ``window`` seconds around the
    sample's own reference time."""
    t, x, y, xr, yr = (np.asarray(a, float) for a in (t, x, y, xr, yr))
    n = len(t)
    if n < 2:
        raise ValueError("a path needs at least two samples")
    dx, dy = np.diff(xr), np.diff(yr)
    seg_len = np.hypot(dx, dy)
    s_ref = np.concatenate([[0.0], np.cumsum(seg_len)])
    dt = float(np.median(np.diff(t)))
    w = max(1, int(np.ceil(window / dt)))
    best = np.full(n, np.inf)
    s_proj = np.zeros(n)
    signed = np.zeros(n)
    seg_of = np.zeros(n, int)
    k = np.arange(n)
    len2 = np.maximum(seg_len**2, 1e-30)
    u_of = np.zeros(n)
    for off in range(-w, w + 1):
        j = k + off
        ok = (j >= 0) & (j < n - 1)
        if not np.any(ok):
            continue
        kk, jj = k[ok], j[ok]
        u_raw = ((x[kk] - xr[jj]) * dx[jj] + (y[kk] - yr[jj]) * dy[jj]) / len2[jj]
        u = np.clip(u_raw, 0.0, 1.0)
        px, py = xr[jj] + u * dx[jj], yr[jj] + u * dy[jj]
        d = np.hypot(x[kk] - px, y[kk] - py)
        better = d < best[kk]
        kb = kk[better]
        best[kb] = d[better]
        s_proj[kb] = s_ref[jj[better]] + u[better] * seg_len[jj[better]]
        seg_of[kb] = jj[better]
        u_of[kb] = u_raw[better]
        cross = dx[jj] * (y[kk] - yr[jj]) - dy[jj] * (x[kk] - xr[jj])
        signed[kb] = np.sign(cross[better]) * d[better]
    # beyond either end of the reference (a vehicle ahead of the last reference sample, or
    # behind the first): distance to the end tangent, the rest is along-track
    for j_end, beyond in ((n - 2, u_of > 1.0), (0, u_of < 0.0)):
        kb = k[(seg_of == j_end) & beyond & (seg_len[j_end] > 0)]
        if kb.size:
            L = seg_len[j_end]
            signed[kb] = (dx[j_end] * (y[kb] - yr[j_end]) - dy[j_end] * (x[kb] - xr[j_end])) / L
            s_proj[kb] = s_ref[j_end] + u_of[kb] * L
    psi_u = np.unwrap(np.asarray(psir, float))
    psi_at = np.interp(s_proj, s_ref, psi_u) if np.all(seg_len > 0) else psi_u[seg_of]
    return PathErrors(signed, s_ref - s_proj, wrap(np.asarray(heading, float) - psi_at), s_proj)


def curvature_change_mask(t, kappa, settle: float = 1.0, tol: float = 1e-9) -> np.ndarray:
    """True where the curvature changed within the last ``settle`` seconds (or changes
    now): the samples excluded from the "settled" cross-track error."""
    t, kappa = np.asarray(t, float), np.asarray(kappa, float)
    changing = np.concatenate([[False], np.abs(np.diff(kappa)) > tol])
    if not np.any(changing):
        return np.zeros(len(t), bool)
    last = np.where(changing, t, -np.inf)
    last = np.maximum.accumulate(last)
    # a change between samples i−1 and i starts at t[i−1]
    prev = np.concatenate([changing[1:], [False]])
    return (t - last <= settle) | prev


def tracking_metrics(t, x, y, heading, xr, yr, psir, kappa=None, *, settle: float = 1.0,
                     arrival: float | None = None, goal=None, window: float = 3.0) -> dict:
    """Summary of :func:`project_onto_path`: ``max_cross_track_error``,
    ``rms_cross_track_error``, ``max_cross_track_error_settled`` (outside the
    ``settle`` seconds after each curvature change; needs ``kappa``),
    ``max_along_track_lag`` (largest |lag|), ``max_heading_error``,
    ``final_cross_track_error`` and ``endpoint_error``: at ``arrival`` the distance of
    the vehicle from ``goal`` (x, y[, ψ]; ``endpoint_heading_error`` too; NaN if the run
    ends before the arrival), else at the last sample the distance from the last
    reference point."""
    t = np.asarray(t, float)
    err = project_onto_path(t, x, y, heading, xr, yr, psir, window)
    ec = np.abs(err.cross_track)
    out = {"max_cross_track_error": float(np.max(ec)),
           "rms_cross_track_error": float(np.sqrt(np.mean(ec**2))),
           "final_cross_track_error": float(ec[-1]),
           "max_along_track_lag": float(np.max(np.abs(err.along_track_lag))),
           "max_heading_error": float(np.max(np.abs(err.heading)))}
    if kappa is not None:
        busy = curvature_change_mask(t, kappa, settle)
        out["curvature_changes"] = int(np.sum(np.diff(np.concatenate([[0], busy.astype(int)]))
                                           > 0))
        out["max_cross_track_error_settled"] = float(np.max(ec[~busy])) if np.any(~busy) \
            else float("nan")
    if arrival is not None and goal is not None and not t[0] <= arrival <= t[-1]:
        out["endpoint_error"] = float("nan")  # the run ended before the arrival
    elif arrival is not None and goal is not None:
        g = np.asarray(goal, float)
        px, py = np.interp(arrival, t, x), np.interp(arrival, t, y)
        out["t_arrival"] = float(arrival)
        out["endpoint_error"] = float(np.hypot(px - g[0], py - g[1]))
        if g.size > 2:
            th = np.interp(arrival, t, np.unwrap(np.asarray(heading, float)))
            out["endpoint_heading_error"] = float(abs(wrap(th - g[2])))
    else:
        out["endpoint_error"] = float(np.hypot(np.asarray(x)[-1] - np.asarray(xr)[-1],
                                               np.asarray(y)[-1] - np.asarray(yr)[-1]))
    return out

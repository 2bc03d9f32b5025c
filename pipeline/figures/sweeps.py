"""Figures drawn from sweep tables (results/<sweep-name>/sweep.parquet), never simulating.

``fig-sweep-disk3d``: the 3D flexible disk's radius excursion over the Gaussian
bump (max r − static r) against the radial stiffness k and the bump amplitude,
from ``experiments/sweeps/disk3d-stiffness-amplitude.yaml`` (run it with
``dde sweep experiments/sweeps/disk3d-stiffness-amplitude.yaml`` first).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dde.figures.base import Comparison, Outcome, fmt, register
from dde.figures.style import label, panels, save

DISK3D_SWEEP = "disk3d-stiffness-amplitude"
K, AMP = "model.params.k", "terrain.amplitude"


def load_sweep(results: Path, name: str):
    """The sweep table of results/<name>/ (parquet, else CSV)."""
    import pandas as pd

    folder = Path(results) / name
    if (folder / "sweep.parquet").is_file():
        return pd.read_parquet(folder / "sweep.parquet")
    if (folder / "sweep.csv").is_file():
        return pd.read_csv(folder / "sweep.csv")
    raise FileNotFoundError(f"no sweep table in {folder}: run `dde sweep "
                            f"experiments/sweeps/{name}.yaml` first")


def bump_excursion(results: Path, name: str, folder: str, r_static: float,
                   n_sigma: float = 3.0):
    """(max r − r_static, r_static − min r) while the disk is over the bump
    (|x − x_c| ≤ n_sigma·σ_x), from the run's HDF5 file; None if it cannot be read.

    The whole-run r_max of the sweep table also holds the start-up transient of the
    drive, which dominates for small bumps; the window keeps only the bump's effect."""
    import yaml

    from dde.io.hdf5 import read_trajectory

    path = Path(results) / name / folder / "trajectory.h5"
    if not path.is_file():
        return None
    traj, attrs = read_trajectory(path)
    terrain = (yaml.safe_load(attrs.get("spec", "")) or {}).get("terrain") or {}
    center, sigma = terrain.get("center"), terrain.get("sigma")
    if terrain.get("type") != "gaussian" or center is None or sigma is None:
        return None
    sx = sigma[0] if isinstance(sigma, list) else sigma
    x, r = traj.column("x"), traj.column("r")
    window = np.abs(x - center[0]) <= n_sigma * sx
    if not window.any():
        return None
    return float(r[window].max() - r_static), float(r_static - r[window].min())


def _grid(df, value: str):
    ks = np.sort(df[K].astype(float).unique())
    amps = np.sort(df[AMP].astype(float).unique())
    Z = np.full((len(ks), len(amps)), np.nan)
    for _, row in df.iterrows():
        i = int(np.searchsorted(ks, float(row[K])))
        j = int(np.searchsorted(amps, float(row[AMP])))
        Z[i, j] = row[value]
    return ks, amps, Z


def _monotone(Z: np.ndarray, axis: int, sign: int) -> bool:
    d = np.diff(Z, axis=axis) * sign
    d = d[np.isfinite(d)]
    return bool(d.size) and bool(np.all(d >= -1e-12))


@register("fig-sweep-disk3d",
          "Sweep: 3D flexible disk over the Gaussian bump, radius excursion (max r − static r) "
          "against stiffness k and bump amplitude",
          [f"sweeps/{DISK3D_SWEEP}"])
def fig_sweep_disk3d(results: Path, out: Path) -> Outcome:
    df = load_sweep(results, DISK3D_SWEEP)
    total = len(df)
    ok = df[df["status"] == "ok"].copy()
    if ok.empty:
        raise RuntimeError(f"no finished runs in the {DISK3D_SWEEP} sweep table")
    windowed = ([bump_excursion(results, DISK3D_SWEEP, f, rs)
                 for f, rs in zip(ok["folder"], ok["r_static"], strict=True)]
                if "folder" in ok else [None] * len(ok))
    from_h5 = all(w is not None for w in windowed)
    if from_h5:  # over the bump only (see bump_excursion)
        ok["excursion"] = [w[0] for w in windowed]
    else:  # whole run, from the table alone
        ok["excursion"] = ok["r_max"] - ok["r_static"]
    ok["whole_run"] = ok["r_max"] - ok["r_static"]
    ks, amps, Z = _grid(ok, "excursion")

    fig, (a, b, c) = panels(3, "Sweep — 3D flexible disk over a Gaussian bump: radius "
                               "excursion (max r − static r) against stiffness and bump height")
    cmap = __import__("matplotlib").colormaps["viridis"]
    for i, k in enumerate(ks):
        a.plot(amps, Z[i], "o-", color=cmap(i / max(len(ks) - 1, 1)), label=f"k = {k:g} N/m")
    label(a, "a", "against bump amplitude", "bump amplitude [m]", "max r − r_static [m]")
    for j, amp in enumerate(amps):
        b.loglog(ks, Z[:, j], "s-", color=cmap(j / max(len(amps) - 1, 1)),
                 label=f"amplitude {amp:g} m")
    if np.isfinite(Z[0, -1]) and Z[0, -1] > 0:
        b.loglog(ks, Z[0, -1] * ks[0] / ks, "k:", label="∝ 1/k")
    label(b, "b", "against stiffness", "stiffness k [N/m]", "max r − r_static [m]")
    with np.errstate(divide="ignore", invalid="ignore"):
        shown = np.log10(np.where(Z > 0, Z, np.nan))
    im = c.pcolormesh(np.arange(len(amps) + 1), np.arange(len(ks) + 1), shown,
                      cmap="viridis", shading="flat")
    c.set_xticks(np.arange(len(amps)) + 0.5, [f"{v:g}" for v in amps])
    c.set_yticks(np.arange(len(ks)) + 0.5, [f"{v:g}" for v in ks])
    fig.colorbar(im, ax=c, label="log10(max r − r_static / m)")
    label(c, "c", "excursion map", "bump amplitude [m]", "stiffness k [N/m]")
    f = save(fig, Path(out) / "fig-sweep-disk3d.png")

    _, _, W = _grid(ok, "whole_run")
    i_max = np.unravel_index(np.nanargmax(Z), Z.shape)
    grows_amp = _monotone(Z, 1, +1)
    falls_k = _monotone(Z, 0, -1)
    comparisons = [
        Comparison("runs in the sweep table", "—", f"{len(ok)} ok of {total}"),
        Comparison("largest excursion", "—",
                   f"{fmt(Z[i_max])} m at k = {ks[i_max[0]]:g} N/m, amplitude "
                   f"{amps[i_max[1]]:g} m"),
        Comparison("excursion grows with bump amplitude (each k)", "expected",
                   "yes" if grows_amp else "no"),
        Comparison("excursion shrinks with stiffness (each amplitude)", "expected (≈ 1/k)",
                   "yes" if falls_k else "no"),
        Comparison("whole-run max r − r_static (table), smallest bump, k = "
                   f"{ks[0]:g}", "—", f"{fmt(W[0, 0])} m (start-up transient included)"),
    ]
    window = ("over the bump only, |x − x_c| ≤ 3σ, from each run's trajectory.h5"
              if from_h5 else "whole run, from the sweep table (no trajectory files)")
    return Outcome(
        [f], comparisons,
        verdict="new result",
        reason="parameter study beyond the thesis, which shows k = 100 N/m and one bump only",
        assumptions=["drive and parameters of fig-4.6 (φ_d = 0.5 t PD law), start at x = 4 m",
                     f"excursion measured {window}"],
    )


# --------------------------------------------------------------------------- Sfeir half axle L
SFEIR_L_SWEEP = "sfeir-half-axle"
L_KEY, CORRECTION = "model.params.L", "controller.correction"
L_USED = 0.675  # m: the calibrated value of experiments/sfeir/_base.yaml
THESIS_ERROR = {"uncorrected": 3.72, "corrected": 0.168}  # m, Table 5.2
THESIS_T_C = {"uncorrected": 30.4607, "corrected": 22.1323}  # s, Section 5.1.2


def sfeir_l_points(results: Path) -> dict[str, dict[str, np.ndarray]]:
    """Per correction: L, position error at the planned arrival (NaN when the horizon ends
    first), arrival time and arc time T_c, sorted by L, from the sweep table and each
    point's trajectory.h5 (its ``parameters`` attribute holds the plan)."""
    import json

    from dde.io.hdf5 import read_trajectory

    df = load_sweep(results, SFEIR_L_SWEEP)
    ok = df[df["status"] == "ok"]
    if ok.empty:
        raise RuntimeError(f"no finished runs in the {SFEIR_L_SWEEP} sweep table")
    out = {}
    for corr in ("uncorrected", "corrected"):
        rows = ok[ok[CORRECTION] == corr].sort_values(L_KEY)
        t_c = []
        for folder in rows["folder"]:
            _, attrs = read_trajectory(Path(results) / SFEIR_L_SWEEP / folder / "trajectory.h5")
            p = attrs.get("parameters", "{}")
            t_c.append(float((json.loads(p) if isinstance(p, str) else p)["plan_T1"]))
        arrived = rows["arrived"].astype(bool).to_numpy()
        out[corr] = {"L": rows[L_KEY].astype(float).to_numpy(),
                     "error": np.where(arrived, rows["position_error"].astype(float), np.nan),
                     "t_arrival": rows["t_arrival"].astype(float).to_numpy(),
                     "t_end": rows["t_end"].astype(float).to_numpy(),
                     "end_error": np.where(arrived, np.nan, np.hypot(
                         rows["final_x"].astype(float) - rows["goal_x"].astype(float),
                         rows["final_y"].astype(float) - rows["goal_y"].astype(float))),
                     "T_c": np.asarray(t_c)}
    return out


def _slope_at(L: np.ndarray, y: np.ndarray, at: float) -> float:
    """Central-difference dy/dL at ``at`` from its two grid neighbours (NaN at an edge)."""
    i = int(np.argmin(np.abs(L - at)))
    if i == 0 or i == len(L) - 1:
        return float("nan")
    return float((y[i + 1] - y[i - 1]) / (L[i + 1] - L[i - 1]))


@register("fig-sweep-sfeir-L",
          "Sensitivity of Table 5.2 to the calibrated half axle L of Sfeir's vehicle: position "
          "errors at the planned arrival and arc times T_c of the uncorrected and corrected "
          "Dubins runs against L",
          [f"sweeps/{SFEIR_L_SWEEP}"])
def fig_sweep_sfeir_l(results: Path, out: Path) -> Outcome:
    pts = sfeir_l_points(results)
    fig, (a, b) = panels(2, "Sweep — Table 5.2 against the Sfeir half axle L (L = 0.675 m is "
                            "calibrated, not given by the thesis)", size=(5.4, 3.8))
    for corr, colour in (("uncorrected", "C0"), ("corrected", "C1")):
        p = pts[corr]
        a.semilogy(p["L"], p["error"], "o-", color=colour, label=f"{corr} (dde)")
        if np.isfinite(p["end_error"]).any():
            a.semilogy(p["L"], p["end_error"], "o", mfc="none", color=colour,
                       label=f"{corr}: horizon ended first (distance at t_end)")
        a.axhline(THESIS_ERROR[corr], color=colour, ls=":",
                  label=f"{corr}, thesis {THESIS_ERROR[corr]} m")
        b.plot(p["L"], p["T_c"], "s-", color=colour, label=f"T_c {corr} (dde plan)")
        b.axhline(THESIS_T_C[corr], color=colour, ls=":",
                  label=f"T_c {corr}, thesis {THESIS_T_C[corr]} s")
    for ax in (a, b):
        ax.axvline(L_USED, color="gray", lw=0.9, label=f"L used = {L_USED} m")
    label(a, "a", "distance from the goal at the planned arrival", "half axle L [m]",
          "position error [m]")
    label(b, "b", "arc time of the plan", "half axle L [m]", "T_c [s]")
    f = save(fig, Path(out) / "fig-sweep-sfeir-L.png")

    comps = []
    for corr in ("uncorrected", "corrected"):
        p = pts[corr]
        err = p["error"]
        i = int(np.argmin(np.abs(p["L"] - L_USED)))
        missed = [f"{v:g}" for v, e in zip(p["L"], err, strict=True) if not np.isfinite(e)]
        span = (f"{fmt(np.nanmin(err), 3)} … {fmt(np.nanmax(err), 3)} m"
                if np.isfinite(err).any() else "—")
        comps.append(Comparison(
            f"{corr} position error over L = {p['L'][0]:g} … {p['L'][-1]:g} m",
            f"{THESIS_ERROR[corr]} m", f"{span}; {fmt(err[i], 3)} m at L = {p['L'][i]:g} m",
            (f"no arrival within the horizon at L = {', '.join(missed)} m" if missed else "")))
        comps.append(Comparison(
            f"d(error)/dL at L = {L_USED} m, {corr}", "—",
            f"{fmt(_slope_at(p['L'], err, L_USED), 3)} m per m of L"))
    pc, pu = pts["corrected"], pts["uncorrected"]
    i = int(np.argmin(np.abs(pc["L"] - L_USED)))
    comps.append(Comparison(
        "corrected arc time T_c (the number L was fitted to)", f"{THESIS_T_C['corrected']} s",
        f"{fmt(pc['T_c'][i], 5)} s at L = {pc['L'][i]:g} m; {fmt(np.min(pc['T_c']), 3)} … "
        f"{fmt(np.max(pc['T_c']), 3)} s over the sweep; d T_c/dL = "
        f"{fmt(_slope_at(pc['L'], pc['T_c'], L_USED), 3)} s/m",
        "the uncorrected T_c also moves with L: α̇_d and d_turn were fitted at L = 0.675 m"))
    horizon = float(pu["t_end"].max())
    quick = horizon < float(np.nanmin(pu["t_arrival"]))
    return Outcome(
        [f], comps, verdict="new result",
        reason=("a sensitivity study of a calibrated parameter: Table 5.2's errors are not "
                "predictions of dde at L = 0.675 m but depend strongly on it"
                + ("; the horizon ends before every planned arrival (QUICK mode): no error"
                   if quick else "")),
        assumptions=["every other value of fig-5.6-sfeir-dubins-*.yaml, including α̇_d, "
                     "d_turn (fitted at L = 0.675 m) and J_b1 = 0.486875 kg·m² (held)",
                     "probe of the corrected plan 60 s in the turn (25 s in the thesis runs) so "
                     "that the turn speed settles at every L"],
    )

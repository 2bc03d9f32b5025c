"""Figures drawn from sweep tables (results/<sweep-name>/sweep.parquet), never simulating.

``fig-sweep-disk3d``: the 3D flexible disk's radius excursion over the Gaussian
bump (max r − static r) against the radial stiffness k and the bump amplitude,
from ``experiments/sweeps/disk3d-stiffness-amplitude.yaml`` (run it with
``dde sweep experiments/sweeps/disk3d-stiffness-amplitude.yaml`` first).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.figures.base import Comparison, Outcome, fmt, register
from pipeline.figures.style import label, panels, save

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

    from pipeline.io.hdf5 import read_trajectory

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
        verdict="extension (no thesis figure)",
        reason="parameter study beyond the thesis, which shows k = 100 N/m and one bump only",
        assumptions=["drive and parameters of fig-4.6 (φ_d = 0.5 t PD law), start at x = 4 m",
                     f"excursion measured {window}"],
    )

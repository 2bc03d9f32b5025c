"""The per-run summary table (summary.csv and summary.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.trajectory import Trajectory


def tracking_errors(traj: Trajectory) -> dict[str, float]:
    """max and RMS of (state − desired) for every ``<state>_desired`` reference."""
    out = {}
    for name, ref in traj.reference.items():
        if not name.endswith("_desired"):
            continue
        state = name.removesuffix("_desired")
        if state in traj.state_names:
            err = traj.column(state) - ref
            out[f"max_err_{state}"] = float(np.max(np.abs(err)))
            out[f"rms_err_{state}"] = float(np.sqrt(np.mean(err**2)))
    return out


def summary_row(name: str, traj: Trajectory, spec_hash: str, extra: dict | None = None) -> dict:
    row: dict = {
        "name": name,
        "model": traj.metadata.get("model", ""),
        "formulation": traj.metadata.get("formulation", ""),
        "solver": traj.stats.get("solver", ""),
        "t_end": float(traj.t[-1]),
        "complete": bool(traj.complete),
        "spec_hash": spec_hash,
    }
    if traj.residuals_holonomic is not None:
        row["max_abs_H"] = float(np.max(np.abs(traj.residuals_holonomic)))
    if traj.residuals_nonholonomic is not None:
        row["max_abs_N"] = float(np.max(np.abs(traj.residuals_nonholonomic)))
    if traj.energy is not None:
        row["energy_drift"] = float(np.max(np.abs(traj.energy - traj.energy[0])))
    balance = traj.energy_balance()
    if balance is not None:
        row["energy_balance_error"] = float(np.max(np.abs(balance)))
    row.update(tracking_errors(traj))
    row.update(extra or {})
    row["wall_s"] = float(traj.stats.get("wall_s", float("nan")))
    row["nfev"] = int(traj.stats.get("nfev", 0))
    row["nsteps"] = int(traj.stats.get("nsteps", 0))
    for k, v in traj.final_state().items():
        row[f"final_{k}"] = v
    return row


def write_summary(folder: Path, rows: list[dict]) -> None:
    df = pd.DataFrame(rows)
    df.to_csv(folder / "summary.csv", index=False)
    (folder / "summary.md").write_text(to_markdown(df) + "\n")


def _fmt(v) -> str:
    if isinstance(v, (float, np.floating)):
        return f"{v:.6g}"
    return str(v)


def to_markdown(df: pd.DataFrame) -> str:
    """A plain GitHub table (no tabulate dependency)."""
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join(["---"] * len(cols)) + "|"]
    for _, r in df.iterrows():
        lines.append("| " + " | ".join(_fmt(r[c]) for c in cols) + " |")
    return "\n".join(lines)

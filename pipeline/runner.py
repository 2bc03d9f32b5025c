"""Run one spec end to end: build, simulate, write HDF5 + tables + recording atomically.

Everything is written into a temporary folder beside the destination and
renamed into place at the end, so a failed or interrupted run leaves earlier
results intact and never a half-written folder. Runs are keyed by spec_hash:
an unchanged spec is skipped unless forced.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import shutil
import subprocess
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pipeline import __version__
from pipeline.build import Built, build
from pipeline.errors import SimulationFailure, SpecError
from pipeline.io.summary import summary_row, write_summary
from pipeline.simulate.run import simulate
from pipeline.spec import load_spec
from pipeline.trajectory import Trajectory

RESULTS_ROOT = Path("results")


@dataclass
class RunResult:
    name: str
    folder: Path
    spec_hash: str
    skipped: bool
    trajectory: Trajectory | None
    summary: dict | None


def git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=5, cwd=Path(__file__).parent)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def output_folder(name: str, out: str | Path | None, root: Path) -> Path:
    if out is not None:
        return Path(out)
    folder = (root / name).resolve()
    if root.resolve() not in folder.parents:
        raise SpecError("name", "would write outside the results folder", name)
    return folder


def is_up_to_date(folder: Path, h: str) -> bool:
    meta = folder / "run.json"
    if not meta.is_file():
        return False
    try:
        info = json.loads(meta.read_text())
    except (OSError, ValueError):
        return False
    return info.get("spec_hash") == h and info.get("complete") is True


def run_spec(
    spec_path: str | Path,
    overrides: list[str] | None = None,
    out: str | Path | None = None,
    force: bool = False,
    rerun: bool | None = None,
    progress: Callable[[float], None] | None = None,
    results_root: Path = RESULTS_ROOT,
) -> RunResult:
    raw = load_spec(spec_path, overrides)
    built = build(raw)
    return run_built(built, out, force, rerun, progress, results_root)


def run_built(
    built: Built,
    out: str | Path | None = None,
    force: bool = False,
    rerun: bool | None = None,
    progress: Callable[[float], None] | None = None,
    results_root: Path = RESULTS_ROOT,
) -> RunResult:
    spec, exp = built.spec, built.experiment
    folder = output_folder(spec.name, out, results_root)
    if not force and is_up_to_date(folder, built.spec_hash):
        return RunResult(spec.name, folder, built.spec_hash, True, None, None)
    traj = simulate(exp, progress=progress)
    write_rerun = spec.outputs.rerun if rerun is None else (rerun and spec.outputs.rerun)
    if not traj.complete:
        # a failed run never replaces earlier results: its partial trajectory
        # (complete = false) goes beside them, in <name>-failed/
        failed = folder.parent / f"{folder.name}-failed"
        write_outputs(built, traj, failed, False)
        raise SimulationFailure(
            f"simulation of {spec.name} failed: {traj.failure.get('message')}",
            traj.failure, partial=failed,
        )
    row = write_outputs(built, traj, folder, write_rerun)
    return RunResult(spec.name, folder, built.spec_hash, False, traj, row)


def write_outputs(built: Built, traj: Trajectory, folder: Path, write_rerun: bool) -> dict:
    """Write everything into a temporary folder, then swap it into place."""
    import yaml

    from pipeline.io.hdf5 import write_trajectory

    spec, exp = built.spec, built.experiment
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = folder.parent / f".{folder.name}.tmp-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    try:
        params = exp.system_parameters()
        extra = exp.model.metrics(traj, params) if exp.model.metrics and traj.complete else {}
        row = summary_row(spec.name, traj, built.spec_hash, extra)
        traj.metadata.update(extra)
        attrs = {
            "spec": yaml.safe_dump(built.resolved, sort_keys=True, allow_unicode=True),
            "spec_hash": built.spec_hash,
            "dde_version": __version__,
            "git_commit": git_commit(),
            "model": exp.model.name,
            "formulation": exp.fos.formulation,
            "created": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
            "nsteps": int(traj.stats.get("nsteps", 0)),
            "nfev": int(traj.stats.get("nfev", 0)),
            "wall_s": float(traj.stats.get("wall_s", 0.0)),
            "parameters": json.dumps(exp.params, sort_keys=True),
            "metrics": json.dumps(extra, sort_keys=True),
            "figure": spec.figure or "",
        }
        if spec.outputs.hdf5:
            write_trajectory(tmp / "trajectory.h5", traj, attrs)
        if spec.outputs.table:
            write_summary(tmp, [row])
        if write_rerun:
            from pipeline.io.recording import write_recording

            scene = exp.model.scene(traj, exp.params, exp.terrain) if exp.model.scene else None
            write_recording(tmp / "recording.rrd", traj, scene, recording_name=spec.name)
        (tmp / "spec.yaml").write_text(attrs["spec"])
        (tmp / "run.json").write_text(json.dumps(
            {"spec_hash": built.spec_hash, "complete": traj.complete, "name": spec.name,
             "failure": traj.failure}, indent=2, default=str))
        _swap_into_place(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return row


def _swap_into_place(tmp: Path, folder: Path) -> None:
    old = None
    if folder.exists() or folder.is_symlink():
        if folder.is_symlink() or not folder.is_dir():
            raise SpecError("out", "destination exists and is not a folder", str(folder))
        old = folder.parent / f".{folder.name}.old-{uuid.uuid4().hex[:8]}"
        os.replace(folder, old)
    os.replace(tmp, folder)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)

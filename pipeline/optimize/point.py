"""One point of a sweep over an ``optimize:`` spec (``dde sweep``, docs/optimize.md).

A sweep point whose spec has an ``optimize:`` section is an optimization, not a run:
the worker solves it (:func:`pipeline.optimize.problem.optimize_spec`, the replay by
``dde run`` included) and writes one *flat* folder ``runs/<key>/`` (flat, so that the
Dask transfer, which ships a folder's files, carries it whole):

- the optimizer's files: ``optimization.h5``, ``inputs.csv``, ``replay.yaml``,
  ``optimize.json``;
- the replay's files: ``trajectory.h5``, ``spec.yaml``, ``summary.md``, ... (its own
  manifest kept as ``replay-run.json``);
- ``summary.csv``: the replay's summary row plus the optimizer's statistics
  (``ipopt_status``, ``ipopt_success``, ``ipopt_iterations``, ``objective``,
  ``constraint_violation``, ``t_final``, ``solve_s``, ``n_variables``) and the
  verification numbers (``replay_position_error``, ``optimizer_position_error``,
  ``replay_terminal_error_max``, ``replay_effort``, ...): the sweep table's row;
- ``run.json`` last: the point's key (:func:`pipeline.optimize.problem.problem_key`) as
  its ``spec_hash``, ``complete``, and the SHA-256 of every file (what a sweep checks
  to resume).

An IPOPT failure writes the best iterate and the optimizer's row into
``runs/<key>-failed/`` (``complete = false``) and raises
:class:`~pipeline.errors.SimulationFailure`, like a failed run.
"""

from __future__ import annotations

import copy
import csv
import json
import shutil
import uuid
from pathlib import Path
from typing import Any

import yaml

from pipeline.errors import SimulationFailure, SpecError

OPTIMIZER_COLUMNS = {"status": "ipopt_status", "success": "ipopt_success",
                     "iterations": "ipopt_iterations", "objective": "objective",
                     "constraint_violation": "constraint_violation", "t_final": "t_final",
                     "solve_s": "solve_s", "n_variables": "n_variables"}


def is_optimization_raw(raw: Any) -> bool:
    """A raw spec dict with an ``optimize:`` section (a sweep point dde optimize solves)."""
    return isinstance(raw, dict) and raw.get("optimize") is not None


def point_build(raw: dict):
    """(built experiment without the section, the point's key): the section validated
    (SpecError naming ``optimize.<field>``), the experiment assembled as dde run does."""
    from pipeline.optimize.problem import problem_key
    from pipeline.run.assemble import build
    from pipeline.spec.optimize import validate_optimize

    base = copy.deepcopy(raw)
    section = base.pop("optimize")
    validate_optimize(section)
    built = build(base)
    return built, problem_key(built.spec_hash, section, False)


def quick_raw(raw: dict) -> dict:
    """The QUICK version of an optimize spec (``make reproduce QUICK=1``): its own
    ``optimize.quick`` keys replace theirs; the horizon is kept (a shorter one would
    change the problem, e.g. make a terminal pose unreachable)."""
    raw = copy.deepcopy(raw)
    section = raw["optimize"]
    quick = section.pop("quick", None) or {}
    section.update(quick)
    return raw


def _debris(dest: Path) -> Path:
    """A staging folder beside ``dest`` named as the runner's temporary folders
    (``.<name>.tmp-<8 hex>``), which :func:`pipeline.io.store.clean_stale` removes."""
    return dest.parent / f".{dest.name}.tmp-{uuid.uuid4().hex[:8]}"


def _row(info: dict, replay_summary: Path | None) -> dict:
    row: dict[str, Any] = {}
    if replay_summary is not None and replay_summary.is_file():
        with replay_summary.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
        if rows:
            row.update(rows[0])
    for key, col in OPTIMIZER_COLUMNS.items():
        if key in info:
            row[col] = info[key]
    for key, v in info.items():
        if key.startswith(("replay_", "optimizer_")):
            row[key] = v
    return row


def _write_folder(src: Path, dest: Path, key: str, info: dict, complete: bool) -> Path:
    """The flat point folder from dde optimize's output ``src``, swapped into ``dest``."""
    from pipeline.io.store import _swap_into_place, file_checksums

    tmp = _debris(dest)
    tmp.mkdir(parents=True)
    for p in sorted(src.iterdir()):
        if p.is_file():
            shutil.copy2(p, tmp / p.name)
    replay = src / "replay"
    if replay.is_dir():
        for p in sorted(replay.iterdir()):
            if p.is_file():
                shutil.copy2(p, tmp / ("replay-run.json" if p.name == "run.json" else p.name))
    if (tmp / "replay.yaml").is_file():  # the table file where the point now lives
        spec = yaml.safe_load((tmp / "replay.yaml").read_text())
        spec["controller"]["file"] = str(dest.resolve() / "inputs.csv")
        (tmp / "replay.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    row = _row(info, replay / "summary.csv" if replay.is_dir() else None)
    row["spec_hash"] = key
    with (tmp / "summary.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(row))
        w.writeheader()
        w.writerow(row)
    (tmp / "run.json").write_text(json.dumps(
        {"spec_hash": key, "name": info.get("name"), "kind": "optimization",
         "complete": bool(complete), "status": info.get("status"),
         "files": file_checksums(tmp)}, indent=1, default=str))
    _swap_into_place(tmp, dest)
    return dest


def execute_point(raw: dict, folder: str | Path, expected_key: str, force: bool = False,
                  rerun: bool = False) -> Path:
    """Solve and replay the optimization ``raw`` into the flat point folder ``folder``
    (see the module docstring). Raises SimulationFailure (``partial``: the
    ``<folder>-failed`` folder) when IPOPT or the replay fails, SpecError when the
    point's key is not ``expected_key`` (another code version). ``rerun``: the replay
    also writes recording.rrd (``dde sweep --rerun``), if the spec's outputs allow it."""
    from pipeline.io.store import is_up_to_date
    from pipeline.optimize.problem import optimize_spec

    folder = Path(folder)
    built, key = point_build(raw)
    if key != expected_key:
        raise SpecError("optimize", f"the point's key {key} differs from {expected_key} on the "
                        "driver: the worker runs another version of the code")
    if not force and is_up_to_date(folder, key):
        return folder
    folder.parent.mkdir(parents=True, exist_ok=True)
    work = _debris(folder)  # a killed worker leaves debris the next sweep removes
    work.mkdir()
    out = work / "opt"
    try:
        try:
            res = optimize_spec(raw, out=out, force=True, rerun=rerun)
        except SimulationFailure as exc:
            info = {"name": built.spec.name, "complete": False, **exc.diagnostics}
            marker = out / "optimize.json"
            if marker.is_file():
                info.update(json.loads(marker.read_text()))
            info["complete"] = False
            failed = folder.parent / f"{folder.name}-failed"
            if out.is_dir():
                _write_folder(out, failed, key, info, False)
            raise SimulationFailure(str(exc), exc.diagnostics,
                                    partial=failed if out.is_dir() else None) from None
        return _write_folder(out, folder, key, res.info, True)
    finally:
        shutil.rmtree(work, ignore_errors=True)

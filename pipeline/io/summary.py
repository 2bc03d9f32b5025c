"""The per-run summary table (summary.csv and summary.md)."""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from dde.simulate.trajectory import Trajectory


def tracking_errors(traj: Trajectory) -> dict[str, float]:
    """For every ``<state>_desired`` reference: ``max_err_<state>``, the largest
    |state − desired| on the output samples, and ``rms_err_<state>``, its root mean square
    over time, √(∫ (state − desired)² dt / T) (the integrator's quadrature:
    docs/output-format.md, "Integrals")."""
    out = {}
    span = float(traj.t[-1] - traj.t[0]) if len(traj.t) else 0.0
    for name in traj.reference:
        if not name.endswith("_desired"):
            continue
        state = name.removesuffix("_desired")
        if state in traj.state_names:
            err = traj.column(state) - traj.reference[name]
            out[f"max_err_{state}"] = float(np.max(np.abs(err)))
            if span > 0:
                sq = traj.integral(f"sq_err_{state}", lambda err=err: err**2)
                out[f"rms_err_{state}"] = float(np.sqrt(max(sq, 0.0) / span))
            else:
                out[f"rms_err_{state}"] = float(np.sqrt(np.mean(err**2)))
    return out


def efforts(traj: Trajectory) -> dict[str, float]:
    """``effort_<input>`` = ∫ u² dt over the run for every input (the integrator's
    quadrature; docs/output-format.md, "Integrals")."""
    if not len(traj.t):
        return {}
    return {f"effort_{n}": traj.integral(f"effort_{n}", lambda j=j: traj.inputs[:, j] ** 2)
            for j, n in enumerate(traj.input_names)}


class SummaryChecks:
    """The constraint and energy checks of the summary (``max_abs_H``, ``max_abs_N``,
    ``energy_drift``, ``energy_balance_error``) accumulated over consecutive blocks of
    samples (a streamed run: as it is integrated). Maxima of absolute values, so the
    result is that of the whole arrays to the last bit, NaN included (np.max)."""

    def __init__(self) -> None:
        self.values: dict[str, float] = {}
        self._e0: float | None = None

    def _max(self, key: str, block_max) -> None:
        v = float(block_max)
        self.values[key] = v if key not in self.values else float(
            np.max([self.values[key], v]))

    def update(self, traj: Trajectory) -> None:
        if not len(traj.t):
            return
        if traj.residuals_holonomic is not None:
            self._max("max_abs_H", np.max(np.abs(traj.residuals_holonomic)))
        if traj.residuals_nonholonomic is not None:
            self._max("max_abs_N", np.max(np.abs(traj.residuals_nonholonomic)))
        if traj.energy is not None:  # NaN (written empty) for a failed run's infinite energy
            if self._e0 is None:
                self._e0 = traj.energy[0]
            e0 = self._e0
            with np.errstate(invalid="ignore"):
                self._max("energy_drift", np.max(np.abs(traj.energy - e0)))
                if traj.work_input is not None and traj.work_dissipated is not None:
                    self._max("energy_balance_error", np.max(np.abs(
                        traj.energy - e0 - traj.work_input + traj.work_dissipated)))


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
    checks = getattr(traj, "checks", None)  # accumulated while streaming
    if checks is None:
        checks = SummaryChecks()
        for block in traj.blocks():
            checks.update(block)
    for key in ("max_abs_H", "max_abs_N", "energy_drift", "energy_balance_error"):
        if key in checks.values:
            row[key] = checks.values[key]
    row.update(tracking_errors(traj))
    row.update(efforts(traj))
    row.update(extra or {})
    row["wall_s"] = float(traj.stats.get("wall_s", float("nan")))
    row["nfev"] = int(traj.stats.get("nfev", 0))
    row["nsteps"] = int(traj.stats.get("nsteps", 0))
    for k, v in traj.final_state().items():
        row[f"final_{k}"] = v
    return row


def read_summary(folder: Path) -> dict | None:
    """The one row of ``folder/summary.csv`` as a dict of Python scalars (floats
    round-trip exactly; an empty cell is NaN), or None where there is none: the one
    reader of a result's summary (the Python API, sweeps, the optimization kind)."""
    path = Path(folder) / "summary.csv"
    return summary_from_csv(path) if path.is_file() else None


def summary_from_csv(source) -> dict | None:
    """The first row of a summary.csv (a path or a binary file object) as a dict of Python
    scalars, or None for an empty table: what ``pandas.read_csv`` gives for it (its type
    inference and missing-value words, :func:`read_csv_rows`), without importing pandas,
    which costs 0.4 s of CPU in every process that reads a summary (every sweep worker)."""
    rows = read_csv_rows(source)
    return rows[0] if rows else None


_NA_CELLS = frozenset({  # pandas.read_csv's default missing-value words
    "", "#N/A", "#N/A N/A", "#NA", "-1.#IND", "-1.#QNAN", "-NaN", "-nan", "1.#IND",
    "1.#QNAN", "<NA>", "N/A", "NA", "NULL", "NaN", "None", "n/a", "nan", "null"})
_TRUE_CELLS, _FALSE_CELLS = frozenset({"True", "TRUE", "true"}), frozenset({"False", "FALSE",
                                                                           "false"})
_INT_CELL = re.compile(r"\s*[+-]?\d+\s*")
_NUMBER_CELL = re.compile(  # an integer too
    r"\s*[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf(?:inity)?)\s*", re.IGNORECASE)


def read_csv_rows(source) -> list[dict]:
    """The rows of a CSV table (a path or a binary file object) as dicts of Python scalars,
    as ``pandas.read_csv(source).iloc[i]`` gives them (checked against pandas in
    tests/io/test_summary.py). Columns are typed as pandas types them: integers are int
    (float when a cell is missing), numbers float, ``True``/``False`` bool, anything else
    the cells' text; a missing cell (empty, ``NA``, ``None``, ``nan`` ...) is NaN; blank
    lines are skipped. A row of numbers only is one numeric type, as a pandas row is: its
    integers are floats when it also holds a float. Integers beyond int64, which dde never
    writes, are Python ints (pandas' uint64 and object fallbacks are not followed)."""
    import csv

    raw = source.read() if hasattr(source, "read") else Path(source).read_bytes()
    text = raw.decode("utf-8") if isinstance(raw, bytes) else raw
    lines = [r for r in csv.reader(io.StringIO(text.removeprefix("\ufeff")))
             if r and not (len(r) == 1 and r[0] and not r[0].strip())]
    if not lines:
        return []
    header, body = _unique(lines[0]), lines[1:]
    typed = [_typed([row[j] if j < len(row) else "" for row in body])
             for j in range(len(header))]
    kinds = {kind for kind, _ in typed}
    if kinds == {"int", "float"}:  # a pandas row of int64 and float64 columns is float64
        typed = [("float", [float(v) for v in col]) for _, col in typed]
    return [{name: col[i] for name, (_, col) in zip(header, typed, strict=True)}
            for i in range(len(body))]


def _unique(names: list[str]) -> list[str]:
    """Column names as pandas makes them unique: the second ``a`` is ``a.1``."""
    seen: dict[str, int] = {}
    out = []
    for name in names:
        if name in seen:
            seen[name] += 1
            name = f"{name}.{seen[name]}"
        seen.setdefault(name, 0)
        out.append(name)
    return out


def _typed(cells: list[str]) -> tuple[str, list]:
    """A column's pandas type (``int``, ``float``, ``bool`` or ``object``) and values."""
    missing = [c in _NA_CELLS for c in cells]
    given = [c for c, m in zip(cells, missing, strict=True) if not m]
    nan = float("nan")
    pairs = list(zip(cells, missing, strict=True))
    if not given:
        return "float", [nan] * len(cells)
    if all(c in _TRUE_CELLS or c in _FALSE_CELLS for c in given):
        return ("object" if any(missing) else "bool",
                [nan if m else c in _TRUE_CELLS for c, m in pairs])
    if all(_INT_CELL.fullmatch(c) for c in given):
        if any(missing):
            return "float", [nan if m else float(int(c)) for c, m in pairs]
        return "int", [int(c) for c in cells]
    if all(_NUMBER_CELL.fullmatch(c) for c in given):
        return "float", [nan if m else float(c) for c, m in pairs]
    return "object", [nan if m else c for c, m in pairs]


def write_summary(folder: Path, rows: list[dict], units: dict[str, str] | None = None,
                  notes: dict[str, list[str]] | None = None) -> None:
    """summary.csv (one wide row per run, for machines) and summary.md (for people).

    A one-run summary.md is a vertical table grouped by kind (run, constraints and
    energy, tracking, model metrics, solver, final state, timings); several runs stay one
    row each. Timings (:func:`is_timing`) are their own block in both: the last table of
    summary.md, the last columns of summary.csv.
    ``notes``: sections of lines shown first (a run's warnings, its expectations).
    """
    # the timings (is_timing) as the table's last block of columns, after every result
    rows = [{**{k: v for k, v in r.items() if not is_timing(k)},
             **{k: v for k, v in r.items() if is_timing(k)}} for r in rows]
    write_csv(folder / "summary.csv", rows)
    if len(rows) == 1:
        md = run_markdown(rows[0], units, notes)
    else:
        import pandas as pd

        md = to_markdown(pd.DataFrame(rows))
    (folder / "summary.md").write_text(md + "\n")


def _csv_cell(v) -> str:
    """As pandas writes it: NaN and None empty, floats in their shortest round-trip form."""
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (float, np.floating)):
        return "" if np.isnan(v) else repr(float(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return str(v)


def write_csv(path: Path, rows: list[dict]) -> None:
    """Rows with the union of their keys as columns, in first-seen order (without
    pandas: importing it costs a third of a second of every ``dde run``)."""
    import csv

    cols = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(cols)
        for r in rows:
            w.writerow([_csv_cell(r.get(c)) for c in cols])


RUN_KEYS = ("model", "formulation", "solver", "t_end", "complete", "spec_hash", "warnings")
CHECK_KEYS = ("max_abs_H", "max_abs_N", "energy_drift", "energy_balance_error")
SOLVER_KEYS = ("nfev", "nsteps")
TIMING_KEYS = ("wall_s", "solve_s")
"""Wall-clock times that are not ``time_*`` columns: the Timings block of summary.md."""


def is_timing(key: str) -> bool:
    """A column of where the run's time went (wall-clock seconds): ``time_*`` (run.json's
    ``timings``), ``wall_s`` (simulate()), ``solve_s`` (an optimization's IPOPT solve).
    They are the summary's Timings block, never model metrics (``dde runs`` shows them
    apart too)."""
    return key.startswith("time_") or key in TIMING_KEYS
CHECK_DOCS = {
    "max_abs_H": "largest holonomic residual, max abs(H)",
    "max_abs_N": "largest nonholonomic residual, max abs(N)",
    "energy_drift": "max abs(E(t) − E(0)), J",
    "energy_balance_error": "max abs(E(t) − E(0) − W_in + W_diss), J",
    "wall_s": "wall time of simulate(), s",
    "nfev": "right-hand-side evaluations",
    "nsteps": "integrator steps",
}


def run_markdown(row: dict, units: dict[str, str] | None = None,
                 notes: dict[str, list[str]] | None = None) -> str:
    """One run's summary as grouped two-column Markdown tables, after its ``notes``
    (title → lines: warnings, expectations), where there are any."""
    units = units or {}
    tracking = [k for k in row if k.startswith(("max_err_", "rms_err_"))]
    # the final state: ``final_<state>`` of the states named in ``units`` (a model metric
    # may start with final_ too, e.g. final_position_error)
    final = ([f"final_{n}" for n in units if f"final_{n}" in row] if units
             else [k for k in row if k.startswith("final_")])
    timings = [k for k in row if is_timing(k)]
    known = {"name", *RUN_KEYS, *CHECK_KEYS, *SOLVER_KEYS, *tracking, *final, *timings}
    metrics = [k for k in row if k not in known]

    def table(title: str, keys, head: str = "quantity", doc=None) -> list[str]:
        keys = [k for k in keys if k in row]
        if not keys:
            return []
        out = ["", f"## {title}", "", f"| {head} | value |", "|---|---|"]
        for k in keys:
            label = doc(k) if doc else k
            out.append(f"| {_cell(label)} | {_cell(_fmt(row[k]))} |")
        return out

    def final_label(k: str) -> str:
        name = k.removeprefix("final_")
        return f"{name} ({units[name]})" if units.get(name) else name

    lines = [f"# {row.get('name', 'run')}: summary"]
    for title, items in (notes or {}).items():
        if items:
            lines += ["", f"## {title}", "", *(f"- {_cell(i)}" for i in items)]
    lines += table("Run", RUN_KEYS)
    lines += table("Constraints and energy", CHECK_KEYS,
                   doc=lambda k: f"{k}: {CHECK_DOCS[k]}")
    lines += table("Tracking errors (state − desired)", tracking)
    lines += table("Model metrics", metrics, head="metric")
    lines += table("Solver", SOLVER_KEYS, doc=lambda k: f"{k}: {CHECK_DOCS[k]}")
    lines += table("Final state", final, head="state", doc=final_label)
    lines += table("Timings (wall clock, s)", timings, head="where",
                   doc=lambda k: f"{k}: {CHECK_DOCS[k]}" if k in CHECK_DOCS else k)
    return "\n".join(lines)


def _fmt(v) -> str:
    """A table cell; NaN (a quantity that does not apply to this run) shows as —."""
    if isinstance(v, (float, np.floating)):
        return "—" if np.isnan(v) else f"{v:.6g}"
    return str(v)


def _cell(text: str) -> str:
    """A Markdown table cell: pipes escaped."""
    return text.replace("|", "\\|")


def to_markdown(df) -> str:
    """A plain GitHub table (no tabulate dependency)."""
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join(["---"] * len(cols)) + "|"]
    for _, r in df.iterrows():
        lines.append("| " + " | ".join(_fmt(r[c]) for c in cols) + " |")
    return "\n".join(lines)

"""The runs under a results folder, listed, filtered and compared (``dde runs``, ``dde runs
diff``; the Python face ``dde.runs()``), read from what every result folder ends with:
``run.json`` (kind, key, canonical, overrides, complete) and ``summary.csv`` (the metrics),
with neither pandas nor the checksums' hashing: a listing of 1,000 results is a matter of
reading 2,000 small files (``python -m dde.bench.runs``).

An entry is a folder holding ``run.json`` (``results/<name>/``, an override run's
``results/<name>+<hash>/``, a failed run's ``<folder>-failed/``), or a sweep's folder
(``sweep.yaml``), whose points (``runs/<key>/``) are listed with ``points=True``.
"""

from __future__ import annotations

import csv
import fnmatch
import functools
import json
import math
import os
import re
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dde.io.summary import CHECK_KEYS, RUN_KEYS, SOLVER_KEYS, is_timing

STATUSES = ("ok", "failed", "incomplete")
ORIGINS = ("canonical", "override", "sweep", "point")


@dataclass
class RunEntry:
    """One result: ``folder`` (relative to the listed root), ``name`` (the spec's),
    ``key`` (run.json's ``spec_hash``; a sweep's ``sweep_key``), ``kind``, ``origin``
    (``canonical``: the spec as written in ``results/<name>/``; ``override``: a run
    changed by ``-s`` or written elsewhere; ``sweep``: a sweep's folder; ``point``: one
    of its runs), ``overrides``, ``status`` (``ok``, ``failed``: incomplete with a
    failure, ``incomplete``), ``metrics`` (the summary row's results: constraint and
    energy checks, tracking errors, model metrics; no timings, no final state), ``timings``
    (run.json's), ``modified`` (run.json's mtime, s since the epoch)."""

    folder: str
    name: str
    key: str
    kind: str
    origin: str
    overrides: list[str] = field(default_factory=list)
    status: str = "ok"
    metrics: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    modified: float = math.nan
    points: int | None = None  # a sweep: how many

    def age_s(self, now: float | None = None) -> float:
        return (time.time() if now is None else now) - self.modified

    def as_dict(self) -> dict[str, Any]:
        return {"folder": self.folder, "name": self.name, "key": self.key, "kind": self.kind,
                "origin": self.origin, "overrides": list(self.overrides),
                "status": self.status, "metrics": dict(self.metrics),
                "timings": dict(self.timings), "modified": self.modified,
                **({"points": self.points} if self.points is not None else {})}


_INT = re.compile(r"[-+]?\d+\Z")
_FLOAT_START = frozenset("0123456789-+.iInN")


def _number(text: str) -> Any:
    """A summary.csv cell as a Python value (as pandas reads it, without pandas)."""
    if text == "":
        return math.nan
    if text in ("True", "False"):
        return text == "True"
    if text[0] not in _FLOAT_START:
        return text
    if _INT.match(text):
        return int(text)
    try:
        return float(text)
    except ValueError:
        return text


def read_summary_row(folder: str | Path, only=None) -> dict[str, Any]:
    """The first row of ``folder/summary.csv`` ({} where there is none or it is broken);
    ``only(column)``: the columns to keep (converted: the others are not read)."""
    try:
        with open(os.path.join(folder, "summary.csv"), newline="") as f:
            reader = csv.reader(f)
            head = next(reader, None)
            row = next(reader, None)
    except (OSError, csv.Error, UnicodeDecodeError):
        return {}
    if not head or not row:
        return {}
    return {k: _number(v) for k, v in zip(head, row, strict=False) if only is None or only(k)}


_NOT_METRICS = frozenset({"name", *RUN_KEYS, *SOLVER_KEYS})


@functools.lru_cache(maxsize=4096)
def is_metric(column: str) -> bool:
    """A summary column that is a result of the run (see :func:`metrics_of`)."""
    return (column not in _NOT_METRICS and not column.startswith("final_")
            and not is_timing(column))


def metrics_of(row: Mapping[str, Any]) -> dict[str, Any]:
    """A summary row's results: everything but the run's identity, the solver counters,
    the final state and the timings (their own block: :func:`dde.io.summary.is_timing`)."""
    return {k: v for k, v in row.items() if is_metric(k)}


def _record(folder: str | Path) -> dict | None:
    try:
        with open(os.path.join(folder, "run.json"), "rb") as f:
            data = json.loads(f.read())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return data if isinstance(data, dict) else None


def _status(record: Mapping[str, Any]) -> str:
    if record.get("complete") is True:
        return "ok"
    return "failed" if record.get("failure") or record.get("status") else "incomplete"


def _entry(folder: str | Path, rel: str, origin: str | None = None) -> RunEntry | None:
    record = _record(folder)
    if record is None:
        return None
    try:
        modified = os.stat(os.path.join(folder, "run.json")).st_mtime
    except OSError:
        modified = math.nan
    row = read_summary_row(folder, is_metric)
    overrides = record.get("overrides")
    if not isinstance(overrides, list):
        invocation = (record.get("provenance") or {}).get("invocation") or {}
        overrides = invocation.get("overrides") if isinstance(invocation, dict) else None
    overrides = [str(o) for o in overrides or []]
    if origin is None:
        origin = "canonical" if record.get("canonical") is True else "override"
    timings = record.get("timings") if isinstance(record.get("timings"), dict) else {}
    return RunEntry(rel, str(record.get("name", os.path.basename(folder))),
                    str(record.get("spec_hash", "")), str(record.get("kind", "simulation")),
                    origin, overrides, _status(record), row,
                    {k: v for k, v in timings.items() if isinstance(v, int | float)}, modified)


def _sweep_entry(folder: Path, rel: str) -> RunEntry | None:
    import yaml

    try:
        doc = yaml.safe_load((folder / "sweep.yaml").read_text())
        modified = (folder / "sweep.yaml").stat().st_mtime
    except (OSError, yaml.YAMLError, UnicodeDecodeError):
        return None
    doc = doc if isinstance(doc, dict) else {}
    status = "ok"
    table = folder / "sweep.csv"
    if table.is_file():
        try:
            with open(table, newline="") as f:
                states = [r.get("status") for r in csv.DictReader(f)]
            status = ("ok" if all(s == "ok" for s in states) else
                      "failed" if any(s in ("failed", "error") for s in states)
                      else "incomplete")
        except (OSError, csv.Error, UnicodeDecodeError):
            status = "incomplete"
    else:
        status = "incomplete"
    keys = [str(k) for k in doc.get("keys") or []]
    return RunEntry(rel, str(doc.get("spec_name") or folder.name), str(doc.get("sweep_key", "")),
                    "sweep", "sweep", [f"axes: {', '.join(keys)}"] if keys else [], status,
                    {}, {}, modified, int(doc.get("points") or 0))


def scan(root: str | Path = "results", *, points: bool = False) -> list[RunEntry]:
    """Every result under ``root`` (one level: ``<root>/<folder>/``; a sweep's points with
    ``points``), in folder order. Hidden folders (a run being written) are skipped."""
    root = Path(root)
    out: list[RunEntry] = []
    try:
        children = sorted(os.scandir(root), key=lambda e: e.name)
    except OSError:
        return out
    for child in children:
        if child.name.startswith(".") or not child.is_dir(follow_symlinks=False):
            continue
        entry = _entry(child.path, child.name)  # None: no (readable) run.json
        if entry is None and os.path.isfile(os.path.join(child.path, "sweep.yaml")):
            folder = Path(child.path)
            entry = _sweep_entry(folder, child.name)
            if entry is not None and points:
                out.append(entry)
                entry = None
                runs = folder / "runs"
                for run in sorted(runs.iterdir()) if runs.is_dir() else []:
                    if run.name.startswith(".") or not run.is_dir():
                        continue
                    point = _entry(run, f"{child.name}/runs/{run.name}", origin="point")
                    if point is not None:
                        out.append(point)
        if entry is not None:
            out.append(entry)
    return out


def runs(results: str | Path = "results", *, points: bool = False, **filters) -> list[RunEntry]:
    """The runs under ``results`` (``dde.runs()``: what ``dde runs`` lists), filtered as
    :func:`select` does (``name``, ``kind``, ``status``, ``origin``, ``since_s``)."""
    return select(scan(results, points=points), **filters)


def diff_runs(a: str | Path, b: str | Path, results: str | Path = "results") -> RunDiff:
    """``dde.diff_runs(a, b)``: what ``dde runs diff A B`` shows (:func:`diff`)."""
    return diff(a, b, results)


_DURATION = re.compile(r"^\s*(\d+(?:\.\d*)?)\s*([smhdw]?)\s*$")
_UNIT_S = {"": 1, "s": 1, "m": 60, "h": 3600, "d": 86400, "w": 604800}


def parse_duration(text: str) -> float:
    """``90``, ``90s``, ``15m``, ``2h``, ``3d``, ``1w`` in seconds (ValueError otherwise)."""
    m = _DURATION.match(str(text))
    if not m:
        raise ValueError(f"not a duration: {text!r} (e.g. 90s, 15m, 2h, 3d, 1w)")
    return float(m.group(1)) * _UNIT_S[m.group(2)]


def select(entries: Iterable[RunEntry], *, name: str | None = None, kind: str | None = None,
           status: str | None = None, origin: str | None = None,
           since_s: float | None = None, now: float | None = None) -> list[RunEntry]:
    """The entries matching every filter given: ``name`` a glob on the name or the folder
    (``fig-4.*``, ``*+3f2a*``), ``kind``, ``status``, ``origin`` (canonical, override,
    sweep, point), modified within the last ``since_s`` seconds."""
    now = time.time() if now is None else now
    out = []
    for e in entries:
        if name and not (fnmatch.fnmatchcase(e.name, name)
                         or fnmatch.fnmatchcase(e.folder, name)):
            continue
        if kind and e.kind != kind:
            continue
        if status and e.status != status:
            continue
        if origin and e.origin != origin:
            continue
        if since_s is not None and not e.age_s(now) <= since_s:
            continue
        out.append(e)
    return out


def key_metrics(entry: RunEntry, wanted: list[str] | None = None, at_most: int = 3
                ) -> dict[str, Any]:
    """The metrics shown in a listing: ``wanted`` (names or globs) if given, else the
    constraint and energy checks present and the first model metrics, ``at_most`` in all."""
    if wanted:
        return {k: v for k, v in entry.metrics.items()
                if any(fnmatch.fnmatchcase(k, w) for w in wanted)}
    order = [k for k in CHECK_KEYS if k in entry.metrics]
    order += [k for k in entry.metrics if k not in order and k not in CHECK_KEYS
              and not k.startswith(("max_err_", "rms_err_"))]
    picked = [k for k in order if _finite(entry.metrics[k])][:at_most]
    return {k: entry.metrics[k] for k in picked}


def _finite(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def cell(v: Any) -> str:
    """A value as a table cell: floats to 3 significant digits, NaN as —."""
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        return "—" if math.isnan(v) else f"{v:.3g}"
    return str(v)


HEAD = ("folder", "key", "kind", "origin", "overrides", "status", "metrics", "age")


def render(entries: list[RunEntry], metric: list[str] | None = None,
           now: float | None = None) -> list[str]:
    """The lines of ``dde runs``: a header, one line per entry (folder, key's first 8
    digits, kind, origin, overrides, status, key metrics, age), columns aligned."""
    now = time.time() if now is None else now
    rows = []
    for e in entries:
        shown = key_metrics(e, metric)
        rows.append([e.folder, e.key[:8], e.kind, e.origin,
                     " ".join(e.overrides) if e.overrides else "-", e.status,
                     "  ".join(f"{k}={cell(v)}" for k, v in shown.items()) or "-",
                     format_age(e.age_s(now))])
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(HEAD)]
    widths[4] = min(widths[4], 40)
    widths[6] = min(widths[6], 70)

    def line(cells) -> str:
        out = []
        for i, (c, w) in enumerate(zip(cells, widths, strict=True)):
            c = c if len(c) <= w else c[: w - 1] + "…"
            out.append(c if i == len(cells) - 1 else c.ljust(w))
        return "  ".join(out).rstrip()

    return [line(HEAD), *(line(r) for r in rows)]


def format_age(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = max(0.0, seconds)
    for unit, size in (("d", 86400), ("h", 3600), ("m", 60)):
        if seconds >= size:
            return f"{seconds / size:.0f}{unit}"
    return f"{seconds:.0f}s"


# --------------------------------------------------------------------------- diff


def resolve(ref: str, root: str | Path = "results") -> Path:
    """A run's folder from what a user types: a folder path, a folder name under ``root``,
    a spec name, or a prefix of its key (``3f2a9c1d``), unique among the listed runs."""
    path = Path(ref)
    if (path / "run.json").is_file():
        return path
    root = Path(root)
    if (root / ref / "run.json").is_file():
        return root / ref
    hits = [e for e in scan(root, points=True) if e.kind != "sweep"
            and (e.name == ref or e.key.startswith(ref) or e.folder == ref)]
    canonical = [e for e in hits if e.origin == "canonical"]
    if len(hits) > 1 and len(canonical) == 1 and canonical[0].name == ref:
        hits = canonical
    if len(hits) != 1:
        from dde.errors import SpecError

        found = ", ".join(e.folder for e in hits[:6])
        raise SpecError("run", "no such run" if not hits else
                        f"ambiguous: {len(hits)} runs match ({found})", ref)
    return root / hits[0].folder


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out or ({prefix: {}} if prefix else {})
    if isinstance(value, list) and any(isinstance(v, Mapping | list) for v in value):
        out = {}
        for i, v in enumerate(value):
            out.update(_flatten(v, f"{prefix}[{i}]"))
        return out or {prefix: []}
    return {prefix: value}


def _spec(folder: Path) -> dict:
    import yaml

    for name in ("spec.yaml", "replay/spec.yaml"):
        try:
            doc = yaml.safe_load((folder / name).read_text())
        except (OSError, yaml.YAMLError, UnicodeDecodeError):
            continue
        if isinstance(doc, dict):
            return doc
    return {}


@dataclass
class RunDiff:
    """Two runs compared: their entries, the spec keys whose values differ (dotted key →
    (a, b); a key absent from one side is ``None`` there), the metrics (name → (a, b)) of
    either, the timings (run.json's) and the code each ran (dde version, git commit)."""

    a: RunEntry
    b: RunEntry
    spec: dict[str, tuple[Any, Any]]
    metrics: dict[str, tuple[Any, Any]]
    timings: dict[str, tuple[Any, Any]]
    code: dict[str, tuple[Any, Any]]

    def changed_metrics(self, rtol: float = 0.0) -> dict[str, tuple[Any, Any]]:
        out = {}
        for k, (x, y) in self.metrics.items():
            if _finite(x) and _finite(y):
                if abs(x - y) > rtol * max(abs(x), abs(y)):
                    out[k] = (x, y)
            elif not (x == y or (_nan(x) and _nan(y))):
                out[k] = (x, y)
        return out


def _nan(v: Any) -> bool:
    return isinstance(v, float) and math.isnan(v)


def diff(a: str | Path, b: str | Path, root: str | Path = "results") -> RunDiff:
    """Compare two runs (folders, names or key prefixes: :func:`resolve`)."""
    fa, fb = resolve(str(a), root), resolve(str(b), root)
    ea, eb = _entry(fa, str(fa)), _entry(fb, str(fb))
    assert ea is not None and eb is not None  # resolve found run.json
    sa, sb = _flatten(_spec(fa)), _flatten(_spec(fb))
    spec = {k: (sa.get(k), sb.get(k)) for k in sorted(set(sa) | set(sb), key=_spec_order)
            if sa.get(k) != sb.get(k)}
    ra, rb = read_summary_row(fa), read_summary_row(fb)
    ma, mb = metrics_of(ra), metrics_of(rb)
    ma.update({k: v for k, v in ra.items() if k.startswith("final_")})
    mb.update({k: v for k, v in rb.items() if k.startswith("final_")})
    metrics = {k: (ma.get(k), mb.get(k)) for k in [*ma, *(k for k in mb if k not in ma)]}
    timings = {k: (ea.timings.get(k), eb.timings.get(k))
               for k in [*ea.timings, *(k for k in eb.timings if k not in ea.timings)]}

    def code(folder: Path) -> dict[str, Any]:
        prov = (_record(folder) or {}).get("provenance") or {}
        versions = prov.get("versions") or {}
        git = prov.get("git") or {}
        return {"dde": versions.get("dde"), "git": git.get("commit"),
                "dirty": git.get("dirty")}

    ca, cb = code(fa), code(fb)
    return RunDiff(ea, eb, spec, metrics, timings, {k: (ca[k], cb[k]) for k in ca})


def _spec_order(key: str) -> tuple:
    top = key.split(".", 1)[0].split("[", 1)[0]
    sections = ["name", "description", "model", "formulation", "terrain", "initial",
                "controller", "disturbances", "horizon", "solver", "outputs", "optimize"]
    return (sections.index(top) if top in sections else len(sections), key)

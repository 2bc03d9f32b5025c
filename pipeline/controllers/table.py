"""``table``: replay tabulated input signals, e.g. the optimum of ``dde optimize``.

The table (CSV) has one row per interval [t0, t1] and, per signal, the coefficients
``<signal>_c0 … <signal>_c<n>`` of the polynomial Σ_j c_j s^j in the local time
s = (t − t0)/(t1 − t0) (one coefficient: piecewise constant). A signal is either a
model input (``tau_d``: the generalized input itself, open loop) or a set-point
``<coordinate>_desired`` of a ``pd`` law of the ``base`` controller (closed loop
around the tabulated set-point, as 5.18 is around the thesis' schedule). Inputs the
table does not name follow the ``base`` controller (default: 0).

The expression is the one :mod:`dde.optimize.problem` collocates, with the
coefficients picked by ``casadi.pw_const``: the replay by CVODES integrates exactly
the input the optimizer chose. Outside the table's span [t0 of the first row, t1 of the
last] ``outside: hold`` (default) holds the first polynomial's start value before it
and the last polynomial's end value after it; ``outside: base`` hands the tabulated
signals back to the ``base`` controller there (its own set-point, or its law for an
input): the replay of an optimization over a window of the horizon
(``optimize.window``, docs/optimize.md).

Spec::

    controller:
      type: table
      file: inputs.csv        # relative: to the folder of the spec that names it
      digest: 3f2a…          # optional sha256 of the file (checked; part of spec_hash)
      base: {type: pd, laws: {tau_alpha: {...}, tau_d: {kp: 10000.0, ...}}}
      outside: hold          # or base: the base controller before and after the table
"""

from __future__ import annotations

import csv
import hashlib
import re
from contextlib import contextmanager
from pathlib import Path

import casadi as ca
import numpy as np

from dde.config import ComponentConfig, choice, mapping, param, typed
from dde.controllers.base import Controller, controller_from_spec, register_controller
from dde.controllers.pd import PDController
from dde.errors import SpecError

_COEF = re.compile(r"^(?P<name>.+)_c(?P<j>\d+)$")
MAX_ROWS = 200_000
OUTSIDE = ["hold", "base"]


def _file(v, path: str) -> str:
    if not isinstance(v, str) or not v:
        raise SpecError(path, "must be the path of a CSV table", v)
    return v


def _digest(v, path: str) -> str | None:
    if v is not None and (not isinstance(v, str) or not re.fullmatch(r"[0-9a-f]{64}", v)):
        raise SpecError(path, "must be a sha256 hex digest (64 characters 0-9a-f)", v)
    return v


def table_path(file: str | Path, base_dir: str | Path | None) -> Path:
    """Where a table ``file`` is read: as given when absolute, else relative to
    ``base_dir`` (the folder of the spec that names it: ``replay.yaml`` beside its
    ``inputs.csv``), or to the working directory when the spec has no file."""
    p = Path(file)
    return p if p.is_absolute() or base_dir is None else Path(base_dir) / p


def file_digest(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_table(file: str | Path, path: str = "controller.file"
               ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Mesh breaks (N + 1,) and the coefficients per signal (N, degree + 1) of a table."""
    p = Path(file)
    if not p.is_file():
        raise SpecError(path, "no such file", str(file))
    try:
        with p.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise SpecError(path, f"unreadable table: {exc}", str(file)) from None
    if len(rows) < 2 or len(rows) > MAX_ROWS + 1:
        raise SpecError(path, f"needs a header and 1 to {MAX_ROWS} rows", str(file))
    header = [h.strip() for h in rows[0]]
    if header[:2] != ["t0", "t1"]:
        raise SpecError(path, "header must start with t0,t1", header[:2])
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:]], float)
    except ValueError as exc:
        raise SpecError(path, f"non-numeric entry: {exc}", str(file)) from None
    if data.shape[1] != len(header) or not np.all(np.isfinite(data)):
        raise SpecError(path, "every row needs one finite number per column", str(file))
    t0, t1 = data[:, 0], data[:, 1]
    if np.any(t1 <= t0) or np.any(np.abs(t0[1:] - t1[:-1]) > 1e-12 * max(1.0, abs(t1[-1]))):
        raise SpecError(path, "rows must be contiguous intervals t0 < t1 (t0 of a row = t1 "
                        "of the previous)", str(file))
    signals: dict[str, dict[int, np.ndarray]] = {}
    for i, h in enumerate(header[2:], start=2):
        m = _COEF.match(h)
        if not m:
            raise SpecError(path, "columns after t0,t1 are <signal>_c<j>", h)
        signals.setdefault(m["name"], {})[int(m["j"])] = data[:, i]
    out = {}
    for name, cols in signals.items():
        if sorted(cols) != list(range(len(cols))):
            raise SpecError(path, f"coefficients of {name} must be c0..c{len(cols) - 1}",
                            sorted(cols))
        out[name] = np.stack([cols[j] for j in range(len(cols))], axis=1)
    return np.append(t0, t1[-1]), out


def write_table(file: str | Path, breaks: np.ndarray, coefficients: dict[str, np.ndarray]) -> str:
    """Write a table (full float precision); returns its sha256."""
    header = ["t0", "t1"]
    cols = [breaks[:-1], breaks[1:]]
    for name, c in coefficients.items():
        for j in range(c.shape[1]):
            header.append(f"{name}_c{j}")
            cols.append(c[:, j])
    with Path(file).open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in np.stack(cols, axis=1):
            w.writerow([repr(float(v)) for v in row])
    return file_digest(file)


def polynomial(t, coef, t0, h):
    """Σ_j coef_j s^j, s = (t − t0)/h clipped to [0, 1] (the collocation's interpolant,
    :mod:`dde.optimize.problem`). CasADi differentiates the clip ``fmin(fmax(s, 0), 1)``
    as 0.5 where s is exactly 0 or 1; the table controller clips its time instead
    (:meth:`TableController._signals`), so its set-point rates are exact there."""
    s = ca.fmin(ca.fmax((t - t0) / h, 0), 1)
    out = 0 * t
    for j in range(coef.numel() if hasattr(coef, "numel") else len(coef)):
        out = out + coef[j] * s**j
    return out


def signal_names(fos, base) -> tuple[list[str], list[str]]:
    """The names a table may set: model inputs, and ``<coord>_desired`` of base PD laws."""
    setpoints = []
    if isinstance(base, PDController):
        setpoints = [f"{law['coordinate']}_desired" for law in base.laws.values()]
    return list(fos.input_names), setpoints


@contextmanager
def _setpoints(base, overrides: dict):
    """``base``'s PD set-points replaced by ``overrides`` (input name → expression of t)
    while an expression is built (an instance attribute shadows ``_desired``)."""
    if not overrides:
        yield
        return

    def desired(name, t, p):
        if name in overrides:
            return overrides[name]
        return PDController._desired(base, name, t, p)

    base._desired = desired
    try:
        yield
    finally:
        del base._desired


def base_signals(base, fos, t, p) -> dict:
    """What the ``base`` controller itself gives every signal a table may set: its
    inputs (0 without a base) and its pd set-points ``<coord>_desired``."""
    u = base.expression(t, fos, p) if base is not None else ca.SX.zeros(fos.nu)
    out = {n: u[i] for i, n in enumerate(fos.input_names)}
    if isinstance(base, PDController):
        for name, law in base.laws.items():
            out[f"{law['coordinate']}_desired"] = PDController._desired(base, name, t, p)
    return out


def _within(signals: dict, inside, base, fos, t, p) -> dict:
    """``signals`` where ``inside`` (an SX condition) holds, the base's values elsewhere."""
    if inside is None:
        return signals
    own = base_signals(base, fos, t, p)
    return {n: ca.if_else(inside, e, own[n]) for n, e in signals.items()}


def combined_inputs(base, fos, t, p, signals: dict, inside=None) -> ca.SX:
    """The input vector: ``signals`` (name → expression of t) where they name an input
    or a base set-point, the ``base`` law elsewhere (0 without a base). With ``inside``
    (an SX condition on t), the signals act only where it holds, the base everywhere
    else."""
    signals = _within(signals, inside, base, fos, t, p)
    overrides = {}
    if isinstance(base, PDController):
        for name, law in base.laws.items():
            key = f"{law['coordinate']}_desired"
            if key in signals:
                overrides[name] = signals[key]
    if base is not None:
        with _setpoints(base, overrides):
            u = base.expression(t, fos, p)
    else:
        u = ca.SX.zeros(fos.nu)
    rows = [signals[n] if n in signals else u[i] for i, n in enumerate(fos.input_names)]
    return ca.vertcat(*rows) if rows else ca.SX(0, 1)


class TableController(Controller):
    """Tabulated inputs or set-points, piecewise polynomial (the optimizer's output)."""

    type_name = "table"
    equations = "—"  # not a thesis law: it replays what dde optimize found

    class Config(ComponentConfig):
        file: typed(_file) = param(..., "-", "CSV table: t0, t1, <signal>_c<j> per interval")
        digest: typed(_digest) = param(None, "-", "sha256 of the file (checked when given)")
        base: typed(mapping) = param(None, "-", "controller for the inputs the table does not "
                                     "set; its pd set-points may be tabulated "
                                     "(<coord>_desired)")
        outside: typed(choice, OUTSIDE) = param(
            "hold", "-", "outside the table's span: hold its first/last value, or hand the "
            "signals back to the base controller")

    def __init__(self, spec: dict, fos, path: str = "controller", context: dict | None = None):
        file = table_path(spec["file"], (context or {}).get("base_dir"))
        if spec.get("digest") and Path(file).is_file() and file_digest(file) != spec["digest"]:
            raise SpecError(f"{path}.digest", "does not match the file's sha256 (the table "
                            "changed since the spec was written)", spec["digest"])
        self.breaks, self.coef = read_table(file, f"{path}.file")
        self.digest = file_digest(file)
        self.outside = spec.get("outside") or "hold"
        if self.outside not in OUTSIDE:
            raise SpecError(f"{path}.outside", "unknown choice", self.outside, OUTSIDE)
        base_spec = spec.get("base")
        self.base = controller_from_spec(base_spec, fos, f"{path}.base", context) \
            if base_spec else None
        inputs, setpoints = signal_names(fos, self.base)
        for name in self.coef:
            if name not in inputs + setpoints:
                raise SpecError(f"{path}.file", f"column {name}_c0 names neither an input nor "
                                "a set-point of the base controller", name, inputs + setpoints)

    def _shape(self) -> str:
        base = self.base.structure() if self.base is not None else "none"
        out = f"{self.digest}:{base}"
        return out if self.outside == "hold" else f"{out}:outside={self.outside}"

    def parameters(self) -> dict[str, float]:
        return self.base.parameters() if self.base is not None else {}

    def max_step(self, values: dict | None = None) -> float:
        """Half the shortest interval (the coefficients jump at the breaks), or the
        base's cap if tighter."""
        cap = 0.5 * float(np.min(np.diff(self.breaks)))
        other = self.base.max_step(values) if self.base is not None else 0.0
        return min(cap, other) if other > 0 else cap

    def _signals(self, t) -> dict:
        """Each tabulated signal at ``t``: Σ_j c_j s^j with s = (t − t0)/h on the row
        whose interval holds t. Inside the span s is in [0, 1] without clipping (the
        row is chosen by ``pw_const``; rounding is monotonic), so the rate (the
        derivative a ``pd`` law takes) is the polynomial's own up to and at both ends
        of the span, the horizon's t = 0 and t = T included. Outside the span the time
        is held at the nearer end (``outside: hold``): the value is held, its rate is 0.
        The clip is ``if_else`` on t, whose derivative at the ends is the inner one
        (``fmin``/``fmax`` would give 0.5 there: the rate at half weight)."""
        first, last = float(self.breaks[0]), float(self.breaks[-1])
        tc = ca.if_else(t < first, first, ca.if_else(t > last, last, t))
        inner = [float(v) for v in self.breaks[1:-1]]
        t0 = ca.pw_const(tc, inner, [float(v) for v in self.breaks[:-1]])
        h = ca.pw_const(tc, inner, [float(v) for v in np.diff(self.breaks)])
        out = {}
        for name, c in self.coef.items():
            coef = [ca.pw_const(tc, inner, [float(v) for v in c[:, j]])
                    for j in range(c.shape[1])]
            s = (tc - t0) / h
            val = 0 * tc
            for j, cj in enumerate(coef):
                val = val + cj * s**j
            out[name] = val
        return out

    def _inside(self, t):
        """Where the table acts (``outside: base``): t0 of the first row ≤ t ≤ t1 of the
        last; None (everywhere) with ``outside: hold``."""
        if self.outside == "hold":
            return None
        return ca.logic_and(t >= float(self.breaks[0]), t <= float(self.breaks[-1]))

    def expression(self, t, fos, p):
        return combined_inputs(self.base, fos, t, p, self._signals(t), self._inside(t))

    def reference(self, t, fos, p):
        if self.base is None:
            return {}
        signals = _within(self._signals(t), self._inside(t), self.base, fos, t, p)
        overrides = {n: signals[f"{law['coordinate']}_desired"]
                     for n, law in getattr(self.base, "laws", {}).items()
                     if f"{law['coordinate']}_desired" in signals}
        with _setpoints(self.base, overrides):
            return self.base.reference(t, fos, p)


register_controller(TableController)

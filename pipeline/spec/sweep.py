"""Sweep definitions: the ``sweep:`` section of a spec, command-line axes, expansion.

A sweep is a list of *points*; each point maps swept keys (dotted spec paths such
as ``model.params.k``, ``terrain.amplitude`` or ``disturbances[0].impulse``) to
values. Three ways to make points:

``grid`` (default)
    The Cartesian product of value lists, the first key varying slowest (like
    nested loops in the order written)::

        sweep:
          parameters:
            model.params.k: [100, 350, 1000]
            terrain.amplitude: range(0.2, 1.0, 0.2)     # or {range: [0.2, 1.0, 0.2]}
            horizon.dt: linspace(0.01, 0.02, 3)        # or {linspace: [0.01, 0.02, 3]}

``random`` (alias ``monte_carlo``) and ``lhs``
    ``count`` draws from one distribution per key, reproducible from ``seed``;
    ``lhs`` is Latin-hypercube sampling (each key's range cut into ``count``
    equally likely strata, each stratum hit exactly once). An optional ``grid``
    mapping is crossed with the draws (every grid point gets the same draws)::

        sweep:
          method: lhs            # or random / monte_carlo
          count: 20
          seed: 1
          parameters:
            model.params.k: [100, 1000]               # two numbers: uniform bounds
            terrain.amplitude: {loguniform: [0.1, 1]}
            disturbances[0].impulse: {normal: [0.5, 0.1], clip: [0, 1]}
            disturbances[0].t: uniform(5, 10)
            formulation.method: {choice: [lambda_dot, baumgarte]}
          grid: {model.params.mu: [5, 10]}           # optional, crossed with the draws

``range(a, b, step)`` is half-open like ``numpy.arange`` but robust to float
error: it has ``n = ceil((b − a)/step − 1e-9)`` values ``a + i·step``, each
rounded to 12 significant digits, so ``range(0.2, 1.0, 0.2)`` is exactly
``[0.2, 0.4, 0.6, 0.8]`` and ``range(1, 1.3, 0.1)`` is ``[1, 1.1, 1.2]`` (arange
gives four values there). With integer arguments the values are integers.
``linspace(a, b, n)`` includes both ends.

On the command line ``-s key=v1,v2,v3``, ``-s key=range(a,b,step)`` and
``-s key=linspace(a,b,n)`` add grid axes; ``-s key=uniform(a,b)`` (also
``loguniform``, ``normal``, ``choice``) adds a distribution for ``--method
random|lhs``; a plain ``-s key=value`` (no top-level comma; brackets and quotes
protect commas, e.g. ``-s terrain.center=[10,0]``) is an ordinary override
applied to every run.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from dde.errors import SpecError
from dde.spec.load import load_value, short

METHODS = ("grid", "random", "lhs", "monte_carlo")
SAMPLING = ("random", "lhs", "monte_carlo")
MAX_RUNS = 100_000
RANGE_TOL = 1e-9
SIG_DIGITS = 12
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$"
# top-level spec sections a sweep may change (not name/extends/sweep itself); optimize:
# a sweep of optimizations, each point solved by dde optimize (pipeline/optimize/point.py)
SWEEPABLE = ("model", "formulation", "terrain", "initial", "controller", "disturbances",
             "horizon", "solver", "outputs", "description", "optimize")
GRID_FUNCS = ("range", "linspace")
DIST_FUNCS = ("uniform", "loguniform", "normal", "choice")
_FUNC_RE = re.compile(r"^\s*([a-z_]+)\s*\((.*)\)\s*$", re.S)
_KEY_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z0-9_]+|\[\d+\])*$")
_PART_RE = re.compile(r"\.?([A-Za-z0-9_]+)|\[(\d+)\]")


class SweepSection(BaseModel):
    """Schema of the ``sweep:`` section (unknown keys are errors).

    It is the type of :attr:`dde.spec.Spec.sweep`, so every spec load validates
    it; :func:`check_section` adds the checks that need more than a schema. This
    module must therefore not import :mod:`dde.spec` at import time.
    """

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)
    name: str | None = Field(default=None, pattern=NAME_PATTERN)
    method: Literal[METHODS] = "grid"  # type: ignore[valid-type]
    parameters: dict[str, Any] = Field(default_factory=dict)
    grid: dict[str, Any] = Field(default_factory=dict)
    count: int | None = Field(default=None, ge=1, le=MAX_RUNS)
    seed: int | None = Field(default=None, ge=0)


# --------------------------------------------------------------------------- values


def _tidy(v: float) -> float:
    out = float(f"{v:.{SIG_DIGITS}g}")
    return 0.0 if out == 0 else out


def _number(v, path: str, what: str) -> float | int:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SpecError(path, f"{what} must be a number", v)
    if not math.isfinite(v):
        raise SpecError(path, f"{what} must be finite", v)
    return v


def frange(start, stop, step, path: str = "range") -> list:
    """``range(start, stop, step)``: half-open, robust to float error (module docstring)."""
    start = _number(start, path, "start")
    stop = _number(stop, path, "stop")
    step = _number(step, path, "step")
    if step == 0:
        raise SpecError(path, "step must not be 0", step)
    span = (stop - start) / step
    n = math.ceil(span - RANGE_TOL * max(1.0, abs(span))) if span > 0 else 0
    if n <= 0:
        raise SpecError(path, "range is empty", f"range({start}, {stop}, {step})")
    if n > MAX_RUNS:
        raise SpecError(path, f"range has more than {MAX_RUNS} values", n)
    if all(isinstance(v, int) for v in (start, stop, step)):
        return [start + i * step for i in range(n)]
    return [_tidy(start + i * step) for i in range(n)]


def linspace(start, stop, num, path: str = "linspace") -> list:
    """``linspace(start, stop, num)``: both ends included, values tidied like :func:`frange`."""
    start = _number(start, path, "start")
    stop = _number(stop, path, "stop")
    if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= MAX_RUNS:
        raise SpecError(path, f"number of values must be an integer in 1..{MAX_RUNS}", num)
    if num == 1:
        return [start]
    return [_tidy(v) for v in np.linspace(float(start), float(stop), num).tolist()]


def split_top(text: str) -> list[str]:
    """Split at commas outside brackets, parentheses, braces and quotes."""
    parts, depth, quote, cur = [], 0, None, []
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append("".join(cur))
            cur = []
            continue
        cur.append(ch)
    parts.append("".join(cur))
    return [p.strip() for p in parts]


def _yaml_value(text: str):
    """A command-line value as the spec's loader reads it (``1e-6`` is a number there, as
    in a spec file and in ``dde run -s``; plain YAML 1.1 would read it as text)."""
    try:
        return load_value(text) if text.strip() else ""
    except yaml.YAMLError:
        return text


def _func_args(text: str) -> tuple[str, list] | None:
    m = _FUNC_RE.match(text) if isinstance(text, str) else None
    if not m or m.group(1) not in GRID_FUNCS + DIST_FUNCS:
        return None
    args = [_yaml_value(a) for a in split_top(m.group(2))] if m.group(2).strip() else []
    return m.group(1), args


def _call_grid(func: str, args: list, path: str) -> list:
    if func == "range":
        if len(args) not in (2, 3):
            raise SpecError(path, "range takes (start, stop[, step])", args)
        return frange(*args, path=path) if len(args) == 3 else frange(args[0], args[1], 1, path)
    if len(args) != 3:
        raise SpecError(path, "linspace takes (start, stop, num)", args)
    return linspace(*args, path=path)


def parse_axis(value, path: str) -> list:
    """A grid axis: a list, ``range(...)``/``linspace(...)`` text or ``{range: [...]}``."""
    if isinstance(value, dict) and len(value) == 1 and next(iter(value)) in GRID_FUNCS:
        func, args = next(iter(value.items()))
        if not isinstance(args, list):
            raise SpecError(f"{path}.{func}", "must be a list of arguments", args)
        return _call_grid(func, args, path)
    if isinstance(value, str):
        fa = _func_args(value)
        if fa and fa[0] in GRID_FUNCS:
            return _call_grid(fa[0], fa[1], path)
        if fa:
            raise SpecError(path, f"a distribution ({fa[0]}) needs method random, lhs or "
                            "monte_carlo", value, list(METHODS))
    if isinstance(value, list):
        if not value:
            raise SpecError(path, "grid axis is empty")
        if len(value) > MAX_RUNS:
            raise SpecError(path, f"more than {MAX_RUNS} values")
        return list(value)
    raise SpecError(path, "grid axis must be a list of values, range(a, b, step) or "
                    "linspace(a, b, n)", value)


# --------------------------------------------------------------------------- distributions


@dataclass(frozen=True)
class Dist:
    """A one-dimensional distribution given by its inverse CDF (for stratified draws)."""

    kind: str
    args: tuple
    clip: tuple[float, float] | None = None

    def ppf(self, u: np.ndarray) -> list:
        u = np.asarray(u, float)
        if self.kind == "uniform":
            lo, hi = self.args
            v = lo + u * (hi - lo)
        elif self.kind == "loguniform":
            lo, hi = self.args
            v = np.exp(math.log(lo) + u * (math.log(hi) - math.log(lo)))
        elif self.kind == "normal":
            from scipy.special import ndtri

            mean, std = self.args
            v = mean + std * ndtri(np.clip(u, 1e-12, 1 - 1e-12))
        else:  # choice
            idx = np.minimum((u * len(self.args)).astype(int), len(self.args) - 1)
            return [self.args[i] for i in idx]
        if self.clip is not None:
            v = np.clip(v, *self.clip)
        return [float(x) for x in v]

    def cdf(self, v) -> np.ndarray:
        """Inverse of :meth:`ppf` (numeric kinds; for tests and diagnostics)."""
        v = np.asarray(v, float)
        if self.kind == "uniform":
            lo, hi = self.args
            return (v - lo) / (hi - lo)
        if self.kind == "loguniform":
            lo, hi = self.args
            return (np.log(v) - math.log(lo)) / (math.log(hi) - math.log(lo))
        if self.kind == "normal":
            from scipy.special import ndtr

            return ndtr((v - self.args[0]) / self.args[1])
        raise ValueError("cdf of a choice is not defined")


def _make_dist(kind: str, args, path: str, clip=None) -> Dist:
    if not isinstance(args, (list, tuple)):
        raise SpecError(f"{path}.{kind}", "must be a list of arguments", args)
    args = list(args)
    if kind == "choice":
        if not args:
            raise SpecError(path, "choice needs at least one value")
        if clip is not None:
            raise SpecError(f"{path}.clip", "only numeric distributions can be clipped")
        return Dist(kind, tuple(args))
    if len(args) != 2:
        names = "mean, std" if kind == "normal" else "low, high"
        raise SpecError(path, f"{kind} takes ({names})", args)
    a, b = (_number(x, path, "argument") for x in args)
    if kind in ("uniform", "loguniform") and not a < b:
        raise SpecError(path, f"{kind} needs low < high", args)
    if kind == "loguniform" and a <= 0:
        raise SpecError(path, "loguniform needs low > 0", args)
    if kind == "normal" and b <= 0:
        raise SpecError(path, "normal needs std > 0", args)
    if clip is not None:
        if (not isinstance(clip, list) or len(clip) != 2
                or not _number(clip[0], f"{path}.clip", "clip") < _number(clip[1], path, "clip")):
            raise SpecError(f"{path}.clip", "must be [low, high] with low < high", clip)
        clip = (float(clip[0]), float(clip[1]))
    return Dist(kind, (float(a), float(b)), clip)


def parse_dist(value, path: str) -> Dist:
    """A distribution: ``[low, high]`` (uniform), ``{uniform|loguniform|normal|choice: args}``
    with optional ``clip: [low, high]``, or text such as ``normal(0.5, 0.1)``."""
    if isinstance(value, list):
        if len(value) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                   for v in value):
            return _make_dist("uniform", value, path)
        raise SpecError(path, "a list here must be [low, high] bounds of a uniform draw "
                        "(use {choice: [...]} for a set of values)", value)
    if isinstance(value, str):
        fa = _func_args(value)
        if fa and fa[0] in DIST_FUNCS:
            return _make_dist(fa[0], fa[1], path)
        if fa:
            raise SpecError(path, f"{fa[0]}(...) is a grid axis: put it under sweep.grid",
                            value)
    if isinstance(value, dict):
        kinds = [k for k in value if k in DIST_FUNCS]
        extra = [k for k in value if k not in DIST_FUNCS and k != "clip"]
        if len(kinds) == 1 and not extra:
            return _make_dist(kinds[0], value[kinds[0]], path, value.get("clip"))
    raise SpecError(path, "distribution must be [low, high], {uniform|loguniform|normal|"
                    "choice: [...]} (optional clip: [low, high]) or text like uniform(a, b)",
                    value, list(DIST_FUNCS))


# --------------------------------------------------------------------------- keys


def parse_key(key: str, path: str) -> list[str | int]:
    """``disturbances[0].impulse`` -> ``["disturbances", 0, "impulse"]`` (validated)."""
    if not isinstance(key, str) or not _KEY_RE.match(key):
        raise SpecError(path, "swept key must be a dotted spec path such as model.params.k "
                        "or disturbances[0].impulse", key)
    parts: list[str | int] = [int(m.group(2)) if m.group(2) is not None else m.group(1)
                              for m in _PART_RE.finditer(key)]
    if parts[0] not in SWEEPABLE:
        raise SpecError(path, "not a sweepable spec section", parts[0], list(SWEEPABLE))
    return parts


def set_key(raw: dict, key: str, value, path: str) -> None:
    """Set ``key`` in the raw spec dict, creating missing mappings (not list elements)."""
    parts = parse_key(key, path)
    node: Any = raw
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        where = key if last else _join(parts[: i + 1])
        if isinstance(part, int):
            if not isinstance(node, list):
                raise SpecError(path, f"{_join(parts[:i])} is not a list", node)
            if part >= len(node):
                raise SpecError(path, f"{_join(parts[:i])} has no element [{part}] "
                                f"(it has {len(node)})")
        elif not isinstance(node, dict):
            raise SpecError(path, f"{_join(parts[:i])} is not a section", where)
        if last:
            node[part] = value
        else:
            if isinstance(part, str) and node.get(part) is None:
                node[part] = [] if isinstance(parts[i + 1], int) else {}
            node = node[part]


def _join(parts) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


# --------------------------------------------------------------------------- the definition


@dataclass
class SweepDef:
    """A validated sweep: grid axes and/or distributions, and how many draws."""

    method: str = "grid"
    axes: dict[str, list] = field(default_factory=dict)
    dists: dict[str, Dist] = field(default_factory=dict)
    count: int | None = None
    seed: int = 0
    name: str | None = None
    origin: dict[str, str] = field(default_factory=dict)  # key -> field path for errors

    @property
    def keys(self) -> list[str]:
        return list(self.axes) + [k for k in sorted(self.dists) if k not in self.axes]

    def size(self) -> int:
        n = math.prod(len(v) for v in self.axes.values())
        return n * (self.count or 1) if self.method in SAMPLING else n

    def unit_samples(self) -> np.ndarray:
        """(count, n_dists) uniforms in [0, 1): iid (random) or Latin hypercube (lhs)."""
        rng = np.random.default_rng(self.seed)
        n, keys = int(self.count or 0), sorted(self.dists)
        u = np.empty((n, len(keys)))
        for j in range(len(keys)):
            if self.method == "lhs":
                u[:, j] = (rng.permutation(n) + rng.random(n)) / n
            else:
                u[:, j] = rng.random(n)
        return u

    def samples(self) -> list[dict]:
        keys = sorted(self.dists)
        u = self.unit_samples()
        cols = {k: self.dists[k].ppf(u[:, j]) for j, k in enumerate(keys)}
        return [{k: cols[k][i] for k in keys} for i in range(u.shape[0])]

    def points(self) -> list[dict]:
        """Every point of the sweep, grid order first (first key slowest), draws inside."""
        grid = [dict(zip(self.axes, combo, strict=True))
                for combo in itertools.product(*self.axes.values())]
        if self.method not in SAMPLING:
            return grid
        draws = self.samples()
        return [{**g, **s} for g in grid for s in draws]

    def describe(self) -> dict:
        """A plain, YAML-safe description (written to sweep.yaml)."""
        return {
            "name": self.name, "method": self.method, "count": self.count, "seed": self.seed,
            "grid": {k: list(v) for k, v in self.axes.items()},
            "distributions": {k: {d.kind: list(d.args), **({"clip": list(d.clip)} if d.clip
                                                           else {})}
                              for k, d in sorted(self.dists.items())},
            "runs": self.size(),
        }


_VALID = {  # what would be valid, for the schema errors of each field of the section
    "name": "letters, digits, . _ - (at most 128 characters, first a letter or digit)",
    "method": list(METHODS),
    "parameters": "a mapping of swept spec keys (model.params.k, disturbances[0].t, ...) "
                  "to values",
    "grid": "a mapping of swept spec keys to value lists (with method random, lhs or "
            "monte_carlo)",
    "count": f"an integer from 1 to {MAX_RUNS}",
    "seed": "an integer >= 0",
}


def _validate_section(data) -> SweepSection:
    if isinstance(data, SweepSection):
        return data
    if not isinstance(data, dict):
        raise SpecError("sweep", "must be a mapping", data)
    try:
        return SweepSection.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"] if not str(p).startswith("literal["))
        path = f"sweep.{loc}" if loc else "sweep"
        if err["type"] == "extra_forbidden":
            raise SpecError(path, "unknown key", None, list(SweepSection.model_fields)) from None

        field_name = str(err["loc"][0]) if err["loc"] else ""
        value = short(err.get("input")) if err["type"] != "missing" else None
        raise SpecError(path, err["msg"], value, _VALID.get(field_name)) from None


def _section_axes(sec: SweepSection) -> tuple[dict[str, list], dict[str, Dist], dict[str, str]]:
    """Grid axes, distributions and their field paths of a schema-valid section.

    Everything that can be checked from the section alone is checked here: the
    swept keys, the axes and distributions, and that ``grid``/``count``/``seed``
    fit the method."""
    origin: dict[str, str] = {}
    axes: dict[str, list] = {}
    dists: dict[str, Dist] = {}
    if sec.method in SAMPLING:
        for key, value in sec.grid.items():
            path = f"sweep.grid.{key}"
            parse_key(key, path)
            axes[key], origin[key] = parse_axis(value, path), path
        for key, value in sec.parameters.items():
            path = f"sweep.parameters.{key}"
            parse_key(key, path)
            if key in axes:
                raise SpecError(path, "is both a grid axis and a distribution", key)
            dists[key], origin[key] = parse_dist(value, path), path
        return axes, dists, origin
    if sec.grid:
        raise SpecError("sweep.grid", "only for random/lhs sampling; with method grid put "
                        "the axes under sweep.parameters")
    if sec.count is not None:
        raise SpecError("sweep.count", "only methods random, lhs and monte_carlo use a count: "
                        "set sweep.method (dde sweep --method) or remove the count", sec.count)
    if sec.seed is not None:
        raise SpecError("sweep.seed", "only methods random, lhs and monte_carlo use a seed: "
                        "set sweep.method (dde sweep --method) or remove the seed", sec.seed)
    for key, value in sec.parameters.items():
        path = f"sweep.parameters.{key}"
        parse_key(key, path)
        axes[key], origin[key] = parse_axis(value, path), path
    return axes, dists, origin


def check_section(section) -> SweepSection:
    """Validate a spec's ``sweep:`` section on its own (spec validation: ``dde validate``,
    ``dde run``, :func:`dde.spec.validate_structure`), raising a SpecError that
    names the field (``sweep.count``, ``sweep.parameters.model.params.k``, ...).

    The section is checked as written, with its own ``method``. What ``dde sweep``
    may still add on its command line is not required here: grid axes and
    distributions (``-s key=...``) and ``--count``; :func:`define` checks those
    when the sweep is expanded. Values of the swept keys are checked there too, as
    each point is validated as a spec."""
    sec = _validate_section(section)
    size = section_size(sec)
    if size > MAX_RUNS:
        raise SpecError("sweep", f"more than {MAX_RUNS} runs", size)
    return sec


def section_size(sec: SweepSection) -> int:
    """Runs of a validated section as written (without command-line axes)."""
    axes, dists, _ = _section_axes(sec)
    return SweepDef(sec.method, axes, dists, sec.count).size()


def define(section: dict | SweepSection | None, cli_axes: dict[str, list] | None = None,
           cli_dists: dict[str, str] | None = None, method: str | None = None,
           count: int | None = None, seed: int | None = None) -> SweepDef:
    """Validate a ``sweep:`` section merged with command-line axes/distributions/options."""
    if isinstance(section, SweepSection):
        section = section.model_dump(exclude_unset=True)
    data = dict(section or {})
    if method is not None:
        data["method"] = method
    if count is not None:
        data["count"] = count
    if seed is not None:
        data["seed"] = seed
    sec = _validate_section(data)
    sampling = sec.method in SAMPLING
    axes, dists, origin = _section_axes(sec)
    for key, values in (cli_axes or {}).items():
        path = f"-s {key}"
        parse_key(key, path)
        if key in dists:
            raise SpecError(path, "is already a sampled parameter of the sweep", key)
        axes[key], origin[key] = values, path
    for key, text in (cli_dists or {}).items():
        path = f"-s {key}"
        parse_key(key, path)
        if not sampling:
            raise SpecError(path, "a distribution needs --method random, lhs or monte_carlo",
                            text, list(SAMPLING))
        if key in axes:
            raise SpecError(path, "is already a grid axis of the sweep", key)
        dists[key], origin[key] = parse_dist(text, path), path
    if sampling:
        if sec.count is None:
            raise SpecError("sweep.count", f"is required for method {sec.method}")
        if not dists:
            raise SpecError("sweep.parameters", f"method {sec.method} needs at least one "
                            "distribution")
    if not axes and not dists:
        raise SpecError("sweep.parameters", "nothing to sweep: give sweep.parameters or "
                        "-s key=v1,v2,...")
    out = SweepDef(sec.method, axes, dists, sec.count, sec.seed or 0, sec.name, origin)
    if out.size() > MAX_RUNS:
        raise SpecError("sweep", f"more than {MAX_RUNS} runs", out.size())
    return out


def split_overrides(items: list[str]) -> tuple[list[str], dict[str, list], dict[str, str]]:
    """Command-line ``-s`` items -> (plain overrides, grid axes, distributions)."""
    plain, axes, dists = [], {}, {}
    for item in items:
        if "=" not in item:
            plain.append(item)  # spec.apply_overrides reports the error
            continue
        key, _, value = item.partition("=")
        key, value = key.strip(), value.strip()
        fa = _func_args(value)
        if fa and fa[0] in GRID_FUNCS:
            axes[key] = _call_grid(fa[0], fa[1], f"-s {key}")
        elif fa:
            dists[key] = value
        else:
            parts = split_top(value)
            if len(parts) > 1:
                if any(p == "" for p in parts):
                    raise SpecError(f"-s {key}", "empty value in comma-separated list", value)
                axes[key] = [_yaml_value(p) for p in parts]
            else:
                plain.append(item)
    return plain, axes, dists

"""The spec schema: one typed (pydantic) section per part of an experiment, validation
that names the offending field.

The spec is a public contract (README "Writing a spec"). Unknown keys are
errors; every error is a :class:`~dde.errors.SpecError` naming the field.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    field_serializer,
    field_validator,
    model_serializer,
    model_validator,
)

from dde.errors import SpecError, raise_all
from dde.mechanics.formulations import FORMULATION_DOCS, FORMULATIONS
from dde.simulate.integrators import SOLVERS
from dde.spec.limits import LimitsSection, check_sweep_points
from dde.spec.load import check_values, short
from dde.spec.sweep import SweepSection, check_section, section_size

MIN_STEP = 1e-9  # s: the smallest solver.max_step; the integrators normalize time by
#                  the chunk length and round to 12 digits, so a smaller cap would read 0


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class ModelSection(_Section):
    """``name`` (a registered model), ``file`` (a model file, read into ``define`` when the
    spec is loaded: pipeline/spec/model_file.py) or ``define`` (the model written inline,
    docs/models-in-yaml.md), and parameter values. The dump (the resolved spec, the
    spec_hash) has the model's name and, for a model file or an inline one, its content
    under ``define``; never the file's path."""

    name: str | None = None
    file: str | None = Field(default=None, exclude=True)
    define: dict[str, Any] | None = None
    params: dict[str, float] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _one_model(self) -> ModelSection:
        if self.name is None and self.file is None and self.define is None:
            raise ValueError("give the model's name, a model file (file:) or the model "
                             "itself (define:)")
        if self.define is not None:
            own = self.define.get("name")
            if self.name is None:
                self.name = own if isinstance(own, str) else (
                    Path(self.file).stem if self.file else "model")
        elif self.name is None:
            self.name = Path(self.file).stem
        return self

    @model_serializer(mode="wrap")
    def _dump(self, handler):
        out = handler(self)
        if out.get("define") is None:  # a registered model: the dump it always had
            out.pop("define", None)
        return out


class FormulationSection(_Section):
    method: Literal[tuple(FORMULATIONS)] | None = None  # type: ignore[valid-type]
    alpha: float | None = Field(default=None, ge=0)
    beta: float | None = Field(default=None, ge=0)
    gamma: float | None = Field(default=None, ge=0)
    sigma: float | None = Field(default=None, ge=0)


class InitialSection(_Section):
    q: dict[str, float] = Field(default_factory=dict)
    qdot: dict[str, float] = Field(default_factory=dict)
    lambda_: list[float] | None = Field(default=None, alias="lambda")
    consistent: bool = True


class DisturbanceSection(_Section):
    t: float = Field(ge=0)
    state: str
    impulse: float
    consistent: bool = False


class HorizonSection(_Section):
    t_end: float = Field(gt=0, le=1e7)
    dt: float = Field(default=0.01, gt=0)


class SolverSection(_Section):
    method: Literal[tuple(SOLVERS)] = "cvodes_bdf"  # type: ignore[valid-type]
    rtol: float = Field(default=1e-8, gt=0, lt=1)
    atol: float = Field(default=1e-10, gt=0, lt=1)
    max_step: float = Field(default=0.0, ge=0)  # 0: unbounded; else ≥ MIN_STEP
    max_residual: float = Field(default=1e-2, gt=0)
    compile: Literal["auto", "always", "never"] = "auto"  # gcc-compiled RHS (cached)


    @field_validator("max_step")
    @classmethod
    def _a_cap_stays_a_cap(cls, v: float) -> float:
        if 0 < v < MIN_STEP:
            raise ValueError(f"must be 0 (no cap) or at least {MIN_STEP:g} s (a smaller cap "
                             "is below the integrators' time resolution)")
        return v


def _expectation(name: str, bound: Any) -> float | dict[str, float]:
    """One ``outputs.expect`` entry: a number (the upper bound) or {min, max}."""
    def number(v: Any, what: str) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"{name}: {what} must be a number (got {v!r})")
        return float(v)

    if not isinstance(name, str) or not name:
        raise ValueError(f"{name!r}: a summary metric's name")
    if not isinstance(bound, dict):
        return number(bound, "the upper bound")
    unknown = sorted(set(bound) - {"min", "max"})
    if unknown or not bound:
        raise ValueError(f"{name}: give a number (the upper bound) or {{min, max}}"
                         + (f", not {', '.join(map(str, unknown))}" if unknown else ""))
    out = {k: number(v, k) for k, v in bound.items()}
    if "min" in out and "max" in out and out["min"] > out["max"]:
        raise ValueError(f"{name}: min {out['min']:g} is above max {out['max']:g}")
    return out


class OutputsSection(_Section):
    hdf5: bool = True
    table: bool = True
    rerun: bool = True
    # expectations on the summary row (metric → upper bound, or {min, max}): a missed
    # one is exit 3 (docs/output-format.md, "Expectations"); not part of the run, so not
    # of its dump (they are checked again against the summary of an up-to-date result)
    expect: dict[str, Any] = Field(default_factory=dict, exclude=True)

    @field_validator("expect")
    @classmethod
    def _expectations(cls, v: dict[str, Any]) -> dict[str, Any]:
        return {k: _expectation(k, b) for k, b in v.items()}


class Spec(_Section):
    """A validated spec.

    ``sweep`` (schema :class:`~dde.spec.sweep.SweepSection`, documented in
    :mod:`dde.spec.sweep`) describes *other* runs: ``dde sweep`` expands it
    into points, each this spec with the swept keys set and no sweep section. For
    everything else the section is inert but validated: ``dde validate`` and
    ``dde run`` reject a malformed one (exit 2, the field named, e.g.
    ``sweep.count``), ``dde run`` then runs the *base point* (the spec as written,
    into ``results/<name>/``), and the dump of a spec (the resolved spec: run.json,
    trajectory.h5, ``spec_hash``) always has ``sweep: null``. So adding, editing or
    removing a sweep section never changes a spec's ``spec_hash``: ``dde run`` of
    a sweep spec has the hash of the same spec without the section, and a sweep
    point equal to the base point shares its hash.
    """

    name: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$")
    description: str = ""
    model: ModelSection
    formulation: FormulationSection = Field(default_factory=FormulationSection)
    terrain: dict[str, Any] | None = None
    initial: InitialSection = Field(default_factory=InitialSection)
    controller: dict[str, Any] | None = None
    disturbances: list[DisturbanceSection] = Field(default_factory=list)
    horizon: HorizonSection
    solver: SolverSection = Field(default_factory=SolverSection)
    outputs: OutputsSection = Field(default_factory=OutputsSection)
    figure: str | None = None  # thesis figure/table this spec reproduces, e.g. "4.4"
    sweep: SweepSection | None = None
    # resource budgets (dde.spec.limits): not part of the run, so not of its dump
    limits: LimitsSection = Field(default_factory=LimitsSection, exclude=True)
    # the validated sections of run kinds (``optimize:``; dde.spec.kinds): each is
    # its kind's to read and to key; none is part of the experiment's dump
    _kind_sections: dict[str, Any] = PrivateAttr(default_factory=dict)

    @property
    def kind_sections(self) -> dict[str, Any]:
        """Kind section name -> its validated value (``{"optimize": OptimizeConfig}``)."""
        return self._kind_sections

    @field_serializer("sweep")
    def _sweep_is_not_part_of_the_run(self, value: SweepSection | None) -> None:
        return None  # see the class docstring: the dump (and spec_hash) never has a sweep

    @field_validator("name")
    @classmethod
    def _no_dots_only(cls, v: str) -> str:
        if set(v) <= {"."}:
            raise ValueError("must not be only dots")
        return v


def _loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            part = "lambda" if part == "lambda_" else str(part)
            if part.startswith(("literal[", "function-")):
                continue
            out += f".{part}" if out else part
    return out


def validate_structure(data: dict) -> Spec:
    """Section-level validation (types, ranges, unknown keys; the sweep section's own
    checks). Every error is reported in one pass, in the order of the spec file
    (:class:`~dde.errors.SpecErrors` when there are several)."""
    if not isinstance(data, dict):
        raise SpecError("", "spec must be a mapping of sections", type(data).__name__)
    check_values(data)
    from dde.spec.kinds import sections

    full = data
    kind_sections = {k: v for k, v in data.items() if k in sections() and v is not None}
    data = {k: v for k, v in data.items() if k != "extends" and k not in sections()}
    errors: list[SpecError] = []
    validated: dict[str, Any] = {}
    for key, value in kind_sections.items():  # every run kind's section, in this pass
        try:
            validated[key] = sections()[key].validate_section(value, key)
        except SpecError as exc:
            errors.append(exc)
    try:
        spec = Spec.model_validate(data)
    except ValidationError as exc:
        errors += _spec_errors(exc, data)
    else:
        if spec.sweep is not None:
            try:  # what a schema cannot check (count without sampling, ...)
                check_section(spec.sweep)
                check_sweep_points(section_size(spec.sweep), spec.limits)
            except SpecError as exc:
                errors.append(exc)
        if not errors:
            spec._kind_sections.update(validated)
            return spec
    raise_all(sort_errors(errors, full))
    raise AssertionError("unreachable")  # pragma: no cover


# values a required field takes while the rest of a spec with schema errors is checked
# (validate_repairing): any valid value does, since every error at or below a repaired
# path is the schema's to report
_PLACEHOLDERS = {"name": "spec", "horizon": {"t_end": 1.0}, "horizon.t_end": 1.0,
                 "disturbances[].t": 0.0, "disturbances[].state": "?",
                 "disturbances[].impulse": 0.0}


def _split(path: str) -> list[str | int]:
    import re

    return [int(i) if i else n for n, i in re.findall(r"\.?([^.\[\]]+)|\[(\d+)\]", path)]


def _generic(path: str) -> str:
    import re

    return re.sub(r"\[\d+\]", "[]", path)


def _repair(data: Any, path: str) -> bool:
    """Remove the value at ``path`` from ``data`` (in place), or put a placeholder where
    the field is required; False if the path does not name a value of ``data``."""
    parts = _split(path)
    if not parts:
        return False
    node = data
    for part in parts[:-1]:
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                return False
        elif not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    last = parts[-1]
    placeholder = _PLACEHOLDERS.get(_generic(path))
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            return False
        if placeholder is None:
            return False  # a list element: its index must stay; not repaired
        node[last] = placeholder
        return True
    if not isinstance(node, dict):
        return False
    if placeholder is not None:
        node[last] = copy_value(placeholder)
    elif last in node:
        del node[last]
    else:
        return False
    return True


def copy_value(v: Any) -> Any:
    import copy

    return copy.deepcopy(v)


def validate_repairing(data: dict) -> tuple[Spec | None, list[SpecError], list[str]]:
    """:func:`validate_structure`, collecting instead of raising: the validated spec, the
    schema's errors and the paths repaired to get it. When the schema finds errors, each
    offending value is removed (its default applies) or given a placeholder (a required
    field), and the spec validated again, so that the checks after the schema
    (registries, model parameters, terrain and controller keys, signals, names) run on the
    rest of it in the same pass (``dde validate``: every error of every layer at once).
    The spec is None when the repair does not reach a valid spec (then only the schema's
    errors are known)."""
    import copy

    try:
        return validate_structure(data), [], []
    except SpecError as exc:
        errors = list(getattr(exc, "errors", [exc]))
    if not isinstance(data, dict):
        return None, errors, []
    work = copy.deepcopy(data)
    repaired: list[str] = []
    pending = list(errors)
    for _ in range(4):  # a removed required key is missing next time: its placeholder
        for e in pending:
            if e.path and e.path not in repaired and _repair(work, e.path):
                repaired.append(e.path)
        try:
            return validate_structure(work), errors, repaired
        except SpecError as exc:
            again = list(getattr(exc, "errors", [exc]))
        pending = [e for e in again if e.path not in repaired]
        if not pending:
            break
        known = {e.path for e in errors}
        errors += [e for e in pending if e.path not in known and not _under(e.path, repaired)
                   and e.message != "Field required"]
    return None, errors, repaired


def _under(path: str, roots: list[str]) -> bool:
    """Whether ``path`` is one of ``roots`` or inside one (``a.b`` is inside ``a``)."""
    return any(path == r or path.startswith((f"{r}.", f"{r}[")) for r in roots)


def file_order(data: Any, path: str) -> tuple:
    """A sort key placing ``path`` (``solver.method``, ``disturbances[1].t``) where it
    stands in the spec ``data`` (keys in the order written; unknown ones last)."""
    import re

    key: list[int] = []
    node = data
    for name, index in re.findall(r"\.?([^.\[\]]+)|\[(\d+)\]", path):
        if index:
            i = int(index)
            key.append(i)
            node = node[i] if isinstance(node, list) and i < len(node) else None
        elif isinstance(node, dict):
            keys = list(node)
            key.append(keys.index(name) if name in keys else len(keys))
            node = node.get(name)
        else:
            key.append(10**9)
            node = None
    return tuple(key)


def sort_errors(errors: list[SpecError], data: Any) -> list[SpecError]:
    """``errors`` in the order of the spec file (stable for ties)."""
    return sorted(errors, key=lambda e: file_order(data, e.path or ""))


def _spec_errors(exc: ValidationError, data: dict) -> list[SpecError]:
    """Every error of ``exc`` as a SpecError naming the field and what is valid, in file
    order; a required key (``horizon``) that a misspelt key (``horizn``) was meant to
    be is reported once, as the misspelling ("did you mean 'horizon'?")."""
    errors = exc.errors()
    out: list[SpecError] = []
    sweep_done = False
    for err in errors:
        path = _loc(err["loc"])
        if path == "sweep" or path.startswith(("sweep.", "sweep[")):
            if sweep_done:
                continue
            sweep_done = True
            try:
                check_section(data["sweep"])  # the sweep schema words its own errors
            except SpecError as sweep_error:
                out.append(sweep_error)
                continue
        if err["type"] == "missing" and _misspelt(err, errors):
            continue
        out.append(_spec_error(err, path))
    return sort_errors(out, data)


def _misspelt(missing: dict, errors: list[dict]) -> bool:
    import difflib

    name = str(missing["loc"][-1])
    for e in errors:
        if e["type"] == "extra_forbidden" and e["loc"][:-1] == missing["loc"][:-1] \
                and difflib.get_close_matches(str(e["loc"][-1]), [name], n=1, cutoff=0.6):
            return True
    return False


def _spec_error(err: dict, path: str) -> SpecError:
    msg = err["msg"].removeprefix("Value error, ")
    valid = None
    if err["type"] == "extra_forbidden":
        import difflib

        parent = path.rsplit(".", 1)[0] if "." in path else ""
        valid = _valid_keys(parent)
        close = difflib.get_close_matches(str(err["loc"][-1]), valid, n=1, cutoff=0.6)
        msg = f"unknown key; did you mean {close[0]!r}?" if close else "unknown key"
    elif err["type"] == "literal_error":
        msg = "not one of the valid choices"  # listed once, below
        valid = err.get("ctx", {}).get("expected")
    elif err["type"] in ("float_type", "float_parsing", "int_type", "int_parsing") and \
            isinstance(err.get("input"), str):
        import re

        number = re.match(r"^\s*([-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)\s*\S", err["input"])
        if number:  # "150 N/m", "20 s": a number with its unit
            msg = (f"must be a plain number: units are implied (write {number.group(1)}; "
                   "dde list models and dde list terrains give each unit)")
    value = short(err.get("input")) if err["type"] != "missing" else None
    return SpecError(path, msg, value, valid)


def _valid_keys(section: str) -> list[str]:
    if not section:  # the top level: the spec's sections and every run kind's
        from dde.spec.kinds import sections

        return [f.alias or n for n, f in Spec.model_fields.items()] + sorted(sections())
    cls: Any = Spec
    for part in section.split(".") if section else []:
        field = cls.model_fields.get(part) if hasattr(cls, "model_fields") else None
        ann = getattr(field, "annotation", None)
        ann = getattr(ann, "__args__", [ann])[0] if ann is not None else None
        if ann is None or not hasattr(ann, "model_fields"):
            return []
        cls = ann
    return [f.alias or n for n, f in cls.model_fields.items()]


def default_gains(method: str) -> dict[str, float]:
    return dict(FORMULATION_DOCS[method]["gains"])

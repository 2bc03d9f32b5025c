"""The YAML experiment spec: loading, ``extends``, overrides, validation, hashing.

The spec is a public contract (README "Writing a spec"). Unknown keys are
errors; every error is a :class:`~pipeline.errors.SpecError` naming the field.
YAML is read with the safe loader only.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
import sys
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_serializer,
    field_validator,
)

from pipeline.errors import SpecError
from pipeline.mechanics.formulations import FORMULATION_DOCS, FORMULATIONS
from pipeline.simulate.integrators import SOLVERS
from pipeline.sweep_expand import SweepSection, check_section

MAX_SPEC_BYTES = 1_000_000
MAX_EXTENDS_DEPTH = 8


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class ModelSection(_Section):
    name: str
    params: dict[str, float] = Field(default_factory=dict)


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
    max_step: float = Field(default=0.0, ge=0)
    max_residual: float = Field(default=1e-2, gt=0)
    compile: Literal["auto", "always", "never"] = "auto"  # gcc-compiled RHS (cached)


class OutputsSection(_Section):
    hdf5: bool = True
    table: bool = True
    rerun: bool = True


class Spec(_Section):
    """A validated spec.

    ``sweep`` (schema :class:`~pipeline.sweep_expand.SweepSection`, documented in
    :mod:`pipeline.sweep_expand`) describes *other* runs: ``dde sweep`` expands it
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

    @field_serializer("sweep")
    def _sweep_is_not_part_of_the_run(self, value: SweepSection | None) -> None:
        return None  # see the class docstring: the dump (and spec_hash) never has a sweep

    @field_validator("name")
    @classmethod
    def _no_dots_only(cls, v: str) -> str:
        if set(v) <= {"."}:
            raise ValueError("must not be only dots")
        return v


# --- loading ---------------------------------------------------------------
MAX_ALIASES = 100
MAX_NODES = 200_000  # after alias expansion (billion laughs)
_FLOAT_12 = re.compile(
    r"^[-+]?(?:\d[\d_]*\.?[\d_]*|\.\d[\d_]*)(?:[eE][-+]?\d+)?$|^[-+]?\.(?:inf|Inf|INF)$"
    r"|^\.(?:nan|NaN|NAN)$"
)


class _SafeLoader(yaml.SafeLoader):
    """Safe loader that refuses alias-heavy documents (billion laughs) and reads
    YAML 1.2 floats such as ``1e-9`` as numbers (PyYAML's 1.1 rules read them as strings)."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.events.AliasEvent):
            self._aliases = getattr(self, "_aliases", 0) + 1
            if self._aliases > MAX_ALIASES:
                raise SpecError("", f"more than {MAX_ALIASES} YAML aliases (refusing expansion)")
        return super().compose_node(parent, index)


_SafeLoader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:float"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_SafeLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12,
                                  list("-+0123456789."))


def _float_or_int(loader, node):
    text = loader.construct_scalar(node).replace("_", "")
    if re.fullmatch(r"[-+]?\d+", text):
        return int(text)
    return loader.construct_yaml_float(node)


_SafeLoader.add_constructor("tag:yaml.org,2002:float", _float_or_int)


def load_value(text: str):
    """One YAML value with the spec's loader (used by overrides)."""
    return yaml.load(text, Loader=_SafeLoader)  # noqa: S506 - SafeLoader subclass


def load_yaml(path: str | Path) -> dict:
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SpecError("", f"spec file not found: {path}") from None
    except IsADirectoryError:
        raise SpecError("", f"spec path is a directory: {path}") from None
    if len(raw) > MAX_SPEC_BYTES:
        raise SpecError("", f"spec file larger than {MAX_SPEC_BYTES} bytes")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise SpecError("", "spec file is not UTF-8 text") from None
    return parse_yaml(text)


def parse_yaml(text: str) -> dict:
    try:
        data = yaml.load(text, Loader=_SafeLoader)  # noqa: S506 - SafeLoader subclass
    except SpecError:
        raise
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise SpecError("", f"malformed YAML{where}: {_one_line(problem)}") from None
    except RecursionError:
        raise SpecError("", f"nesting too deep (more than {MAX_DEPTH} levels)") from None
    except Exception as exc:  # noqa: BLE001 - whatever the safe constructors throw
        # a scalar they cannot build: an integer of more than 4300 digits, an
        # impossible !!timestamp, a malformed !!int / !!float, !!bool maybe ...
        raise SpecError("", f"malformed YAML value: {type(exc).__name__}: "
                        f"{_one_line(str(exc))}") from None
    if data is None:
        raise SpecError("", "spec is empty")
    if not isinstance(data, dict):
        raise SpecError("", "spec must be a mapping of sections", type(data).__name__)
    check_values(data)
    return data


def _one_line(text: str, limit: int = 200) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


class _Clipped:
    """A value whose repr is cut short (error messages must stay readable)."""

    def __init__(self, text: str):
        self.text = text

    def __repr__(self) -> str:
        return self.text


def short(value: Any, limit: int = 200) -> Any:
    """``value``, or a stand-in with a truncated repr when its repr is long."""
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - a repr that fails is replaced, never raised
        return _Clipped(f"<{type(value).__name__}>")
    return value if len(text) <= limit else _Clipped(text[: limit - 1] + "…")


MAX_DEPTH = 12
MAX_KEY = 200
_PLAIN_SCALARS = (str, bool, int, float, type(None))


def check_values(obj, path: str = "", depth: int = 0, budget: list[int] | None = None) -> None:
    """Everything in a spec is plain data: mappings with string keys, lists, strings,
    finite numbers, booleans and null; at most 12 levels and 200 000 nodes.

    Run on the parsed YAML and again on the merged dict (extends, overrides, sweeps)
    before validation, so that dates, sets, bytes, NaN, giant integers or strings
    that are not UTF-8 never reach the model and controller code.
    """
    budget = [MAX_NODES] if budget is None else budget
    budget[0] -= 1
    if budget[0] < 0:
        raise SpecError("", f"spec expands to more than {MAX_NODES} nodes (YAML alias bomb?)")
    if depth > MAX_DEPTH:
        raise SpecError(path, f"nesting too deep (more than {MAX_DEPTH} levels)")
    if isinstance(obj, dict):
        for k, v in obj.items():
            if not isinstance(k, str):
                raise SpecError(path, "keys must be strings", short(k))
            if len(k) > MAX_KEY:
                raise SpecError(path, f"key longer than {MAX_KEY} characters", short(k))
            sub = f"{path}.{k}" if path else k
            _check_text(k, sub, "key")
            check_values(v, sub, depth + 1, budget)
    elif isinstance(obj, list):
        if len(obj) > 100_000:
            raise SpecError(path, "list too long")
        for i, v in enumerate(obj):
            check_values(v, f"{path}[{i}]", depth + 1, budget)
    elif isinstance(obj, str):
        _check_text(obj, path, "string")
    elif isinstance(obj, float):
        if not math.isfinite(obj):
            raise SpecError(path, "must be a finite number", obj)
    elif isinstance(obj, int) and not isinstance(obj, bool):
        if abs(obj) > sys.float_info.max:
            raise SpecError(path, "number out of range", short(obj))
    elif not isinstance(obj, _PLAIN_SCALARS):
        raise SpecError(path, "values must be strings, numbers, booleans, null, lists or "
                        f"mappings, not {type(obj).__name__}", short(obj))


def _check_text(text: str, path: str, what: str) -> None:
    if "\x00" in text:
        raise SpecError(path, f"{what} contains a NUL character", short(text))
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise SpecError(path, f"{what} is not valid UTF-8 text", short(text)) from None


_check_depth = check_values  # former name


def deep_merge(base: dict, top: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in top.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def resolve_extends(data: dict, origin: Path | None, depth: int = 0) -> dict:
    parent = data.get("extends")
    if parent is None:
        return data
    if depth >= MAX_EXTENDS_DEPTH:
        raise SpecError("extends", f"chain longer than {MAX_EXTENDS_DEPTH} (a cycle?)", parent)
    if not isinstance(parent, str):
        raise SpecError("extends", "must be a path to another spec", parent)
    base_dir = origin.parent if origin else Path.cwd()
    ppath = (base_dir / parent).resolve()
    if not ppath.is_file():
        raise SpecError("extends", f"spec to extend not found: {ppath}", parent)
    base = resolve_extends(load_yaml(ppath), ppath, depth + 1)
    child = {k: v for k, v in data.items() if k != "extends"}
    merged = deep_merge(base, child)
    merged.pop("extends", None)
    return merged


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """``key.sub=value`` overrides (value parsed as YAML, safely)."""
    out = copy.deepcopy(data)
    for item in overrides:
        if "=" not in item:
            raise SpecError(_one_line(item, 120), "override must look like section.key=value")
        key, _, value = item.partition("=")
        parts = key.strip().split(".")
        where = _one_line(key, 120)
        if not all(parts):
            raise SpecError(where, "override key has an empty part")
        try:
            parsed = load_value(value) if value.strip() else ""
        except SpecError as exc:
            raise SpecError(where, str(exc).split(": ", 1)[-1]) from None
        except yaml.YAMLError:
            parsed = value  # not YAML: the text itself
        except RecursionError:
            raise SpecError(where, f"nesting too deep (more than {MAX_DEPTH} levels)") from None
        except Exception as exc:  # noqa: BLE001 - whatever the safe constructors throw
            raise SpecError(where, f"cannot read the value: {type(exc).__name__}: "
                            f"{_one_line(str(exc))}", short(value)) from None
        node = out
        for i, part in enumerate(parts[:-1]):
            nxt = node.get(part)
            if nxt is None:
                if i == 0 and part not in Spec.model_fields:
                    raise SpecError(where, "override of a key that does not exist", part,
                                    sorted(Spec.model_fields))
                nxt = node[part] = {}
            if not isinstance(nxt, dict):
                raise SpecError(".".join(parts[: i + 1]), "is not a section", short(nxt))
            node = nxt
        if len(parts) == 1 and parts[0] not in Spec.model_fields:
            raise SpecError(where, "override of a key that does not exist", parts[0],
                            sorted(Spec.model_fields))
        node[parts[-1]] = parsed
    return out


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
    """Section-level validation (types, ranges, unknown keys; the sweep section's own checks)."""
    if not isinstance(data, dict):
        raise SpecError("", "spec must be a mapping of sections", type(data).__name__)
    check_values(data)
    data = {k: v for k, v in data.items() if k != "extends"}
    try:
        spec = Spec.model_validate(data)
    except ValidationError as exc:
        error = _spec_error(exc, data)
    else:
        if spec.sweep is not None:
            check_section(spec.sweep)  # what a schema cannot check (count without sampling, ...)
        return spec
    raise error from None


def _spec_error(exc: ValidationError, data: dict) -> SpecError:
    """The first error of ``exc`` as a SpecError naming the field and what is valid."""
    err = exc.errors()[0]
    path = _loc(err["loc"])
    if path == "sweep" or path.startswith(("sweep.", "sweep[")):
        try:
            check_section(data["sweep"])  # the sweep schema words its own errors
        except SpecError as sweep_error:
            return sweep_error
    msg = err["msg"]
    valid = None
    if err["type"] == "extra_forbidden":
        parent = path.rsplit(".", 1)[0] if "." in path else ""
        msg = "unknown key"
        valid = _valid_keys(parent)
    elif err["type"] == "literal_error":
        valid = err.get("ctx", {}).get("expected")
    value = short(err.get("input")) if err["type"] != "missing" else None
    return SpecError(path, msg, value, valid)


def _valid_keys(section: str) -> list[str]:
    cls: Any = Spec
    for part in section.split(".") if section else []:
        field = cls.model_fields.get(part) if hasattr(cls, "model_fields") else None
        ann = getattr(field, "annotation", None)
        ann = getattr(ann, "__args__", [ann])[0] if ann is not None else None
        if ann is None or not hasattr(ann, "model_fields"):
            return []
        cls = ann
    return [f.alias or n for n, f in cls.model_fields.items()]


def load_spec(path: str | Path, overrides: list[str] | None = None) -> dict:
    """Raw spec dict after ``extends`` and overrides (validate with the runner)."""
    path = Path(path)
    data = load_yaml(path)
    data = resolve_extends(data, path.resolve())
    return apply_overrides(data, overrides or [])


def canonical_json(obj) -> str:
    def clean(o):
        if isinstance(o, float):
            if math.isnan(o) or math.isinf(o):
                raise SpecError("", "non-finite number in spec", o)
            return float(repr(o)) if o != int(o) or abs(o) > 2**52 else float(o)
        if isinstance(o, dict):
            return {k: clean(v) for k, v in sorted(o.items())}
        if isinstance(o, list):
            return [clean(v) for v in o]
        return o

    return json.dumps(clean(obj), sort_keys=True, separators=(",", ":"))


def spec_hash(resolved: dict, code_version: str) -> str:
    h = hashlib.sha256()
    h.update(canonical_json(resolved).encode())
    h.update(code_version.encode())
    return h.hexdigest()[:16]


def default_gains(method: str) -> dict[str, float]:
    return dict(FORMULATION_DOCS[method]["gains"])

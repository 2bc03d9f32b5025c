"""Models declared in YAML: a model file (or a spec's ``model: {define: ...}``) becomes a
:class:`~dde.mechanics.system.SystemBuilder` declaration and a
:class:`~dde.models.registry.ModelEntry` (docs/models-in-yaml.md).

A model file says what a Python model module says: coordinates, parameters with units
and provenance, point masses by position, extra kinetic terms, potential, Rayleigh
dissipation, holonomic and nonholonomic constraints, inputs (a generalized force on a
coordinate, or any input by its virtual power), named points, default initial
coordinates, default formulation and gains, a scene and metrics. Every expression is
text parsed by :mod:`dde.mechanics.expressions` (never ``eval``); dde derives the
rest exactly as for a Python model.

The files of ``pipeline/models/files/`` are registered here when the registry is first
read; a plugin package ships model files through the ``dde.models`` entry point group
(:func:`entry_from_package`). A spec names a file with ``model: {file: ...}``, or
writes the model inline with ``model: {define: {...}}`` (``pipeline/spec/model_file.py``
reads the file).

Identity: :meth:`DeclaredModel.code_version` covers the model's content and the code
that reads it (this module and everything it imports, :func:`dde.identity.code_key`),
so editing either reruns every result of the model.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import keyword
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import casadi as ca
import numpy as np
import yaml

from dde.errors import SpecError
from dde.identity import code_key
from dde.mechanics import dimensions as dims
from dde.mechanics import expressions as ex
from dde.mechanics.system import MechanicalSystem, SystemBuilder, multiplier_unit
from dde.models.common import TERRAIN_PREFIX
from dde.models.registry import MODELS, ModelEntry

FILES = Path(__file__).with_name("files")  # the model files dde ships (package data)
SUFFIXES = (".yaml", ".yml")
MAX_FILE_BYTES = 1_000_000

# the keys of a model file, in the order the docs list them
KEYS = ("name", "description", "equations", "coordinates", "parameters", "definitions",
        "points", "masses", "kinetic", "potential", "dissipation", "holonomic",
        "nonholonomic", "inputs", "initial", "formulation", "scene", "metrics")
COORDINATE_KEYS = ("unit", "meaning")
PARAMETER_KEYS = ("default", "unit", "meaning", "source", "positive")
MASS_KEYS = ("mass", "position")
CONSTRAINT_KEYS = ("expression", "unit", "meaning")
INPUT_KEYS = ("coordinate", "power", "unit", "meaning")
FORMULATION_KEYS = ("method", "alpha", "beta", "gamma", "sigma")
SCENE_KEYS = ("plane", "spheres", "segments", "disks", "arrows", "path", "terrain")
SPHERE_KEYS = ("at", "radius")
SEGMENT_KEYS = ("from", "to")
DISK_KEYS = ("center", "axis", "radius", "angle", "rim_points")
ARROW_KEYS = ("from", "vector")
METRIC_KEYS = ("expression", "reduce")
REDUCTIONS = ("final", "initial", "min", "max", "max_abs", "mean", "rms", "integral",
              "drift")

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,63}$")
_MODEL_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-]{0,127}$")
# names an expression cannot declare: the formulation gains and the controllers' parameter
# prefixes share the compiled functions' parameter vector with the model's parameters
_RESERVED = {"alpha", "beta", "gamma", "sigma", "t", "pi", "ddt"}
_RESERVED_PREFIXES = (TERRAIN_PREFIX, "u_", "plan_", "corr_", "lambda_", "nu_")
TERRAIN_FUNCTIONS = ("terrain", "terrain_dx", "terrain_dy", "terrain_gradient",
                     "terrain_normal")
_USES_TERRAIN = re.compile(r"\bterrain(?:_dx|_dy|_gradient|_normal)?\s*\(")


# ---- reading model files ---------------------------------------------------------------
class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """The safe loader (libyaml's parser where PyYAML has it: every dde process reads the
    shipped files when the registry is first read) with YAML 1.2 floats (``1e-3`` is a
    number) and duplicate keys refused (a key given twice would silently keep the
    second)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for key_node, _ in node.value:
                if isinstance(key_node, yaml.ScalarNode):
                    if key_node.value in seen:
                        raise SpecError(key_node.value, "key given twice (lines "
                                        f"{seen[key_node.value] + 1} and "
                                        f"{key_node.start_mark.line + 1}): keep one")
                    seen[key_node.value] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


_Loader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:float"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:\d[\d_]*\.?[\d_]*|\.\d[\d_]*)(?:[eE][-+]?\d+)?$"),
    list("-+0123456789."))


def read_model_text(text: str, where: str) -> dict:
    """The mapping of a model file's text (SpecError naming ``where`` otherwise). Used for
    the files dde and plugins ship; a spec's ``model.file`` is read by the spec loader."""
    if len(text) > MAX_FILE_BYTES:
        raise SpecError(where, f"model file larger than {MAX_FILE_BYTES} bytes")
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except SpecError as exc:
        raise SpecError(f"{where}:{exc.path}", exc.message) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise SpecError(where, f"malformed YAML{at}: {getattr(exc, 'problem', '') or exc}") \
            from None
    except RecursionError:
        raise SpecError(where, "nesting too deep") from None
    if not isinstance(data, dict):
        raise SpecError(where, "a model file must be a mapping (coordinates:, ...)",
                        type(data).__name__)
    return data


def read_model_file(path: Path) -> dict:
    path = Path(path)
    return read_model_text(path.read_text(encoding="utf-8"), _shown(path))


def _shown(path: Path) -> str:
    """A short name of a model file for messages: relative to pipeline/ when shipped."""
    try:
        return path.resolve().relative_to(FILES.parents[2]).as_posix()
    except ValueError:
        return str(path)


# ---- the entry -------------------------------------------------------------------------
@dataclass
class DeclaredModel(ModelEntry):
    """A :class:`ModelEntry` read from a model file or a ``define`` section."""

    # run/assemble checks the KKT matrix at the initial state before integrating a model
    # file (pipeline/analysis/kkt.py): a singular one is exit 3 with its diagnosis
    kkt_preflight: ClassVar[bool] = True
    data: dict = field(default_factory=dict)
    where: str = "model.define"  # the prefix of every error path: a file, model.define
    source: str = ""  # where it came from, for ``dde list models``: the file
    limits: ex.ExpressionLimits = field(default_factory=ex.ExpressionLimits)
    _built: dict = field(default_factory=dict, repr=False)

    def code_version(self) -> str:
        """Hash of the model's content and of the code that reads it
        (:func:`readers_digest`). Part of every spec_hash of the model."""
        h = hashlib.sha256(json.dumps(self.data, sort_keys=True, default=str).encode())
        h.update(readers_digest().encode())
        return h.hexdigest()[:16]

    def translation(self, terrain=None) -> _Translation:
        """The model declared for ``terrain`` (one per terrain structure and numbers, kept:
        the terrain's numbers are its parameters' defaults, as a Python model's build)."""
        key = json.dumps([terrain.structure(), terrain.parameters()], sort_keys=True,
                         default=str) if terrain is not None else ""
        if key not in self._built:
            if len(self._built) > 64:  # a sweep over a terrain's numbers: keep the last ones
                self._built.pop(next(k for k in self._built if k != "latest"))
            self._built[key] = _Translation(self, terrain)
        self._built["latest"] = self._built[key]
        return self._built[key]

    def latest(self, params: dict | None = None) -> _Translation:
        """A translation for the hooks that get parameter values only (initial values,
        metrics): the one built last whose terrain parameters are those of ``params`` (the
        run being written: a terrain of the same parameters has the same structure), else
        one on flat ground."""
        want = {k for k in params or {} if k.startswith(TERRAIN_PREFIX)}
        last = self._built.get("latest")
        candidates = ([last] if last is not None else []) + [
            t for k, t in self._built.items() if k != "latest"]
        for t in candidates:
            if {n for n in t.system.parameter_names if n.startswith(TERRAIN_PREFIX)} == want:
                return t
        if last is not None and not self.uses_terrain:
            return last
        return self.translation(_flat() if self.uses_terrain else None)


def readers_digest() -> str:
    """The identity of the code that reads a model file, by rule
    (:func:`dde.identity.code_key`): this module and every module it imports (the
    expression parser, the dimensions, the mechanics), once per process."""
    return code_key([__name__])


def at(where: str, path: str) -> str:
    """The error path of ``path`` in a model from ``where``: ``model.define.kinetic``, or
    ``models/robot.yaml:kinetic`` for a file."""
    return f"{where}:{path}" if where.endswith(SUFFIXES) else f"{where}.{path}"


def _check_keys(data: Any, valid: tuple[str, ...], path: str, what: str) -> dict:
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise SpecError(path, f"must be a mapping ({what})", type(data).__name__)
    for k in data:
        if not isinstance(k, str) or k not in valid:
            close = difflib.get_close_matches(str(k), valid, n=1, cutoff=0.6)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise SpecError(at(path, str(k)), f"unknown key{hint}", None, list(valid))
    return data


def _mapping(data: Any, path: str, what: str) -> dict:
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise SpecError(path, f"must be a mapping of {what}", type(data).__name__)
    return data


def _text(v: Any, path: str) -> str:
    if v is None:
        return ""
    if not isinstance(v, str):
        raise SpecError(path, "must be text", v)
    return v


def _name_ok(name: Any, path: str, taken: dict[str, str]) -> str:
    if not isinstance(name, str) or not _NAME.match(name):
        raise SpecError(path, "a name must start with a letter and hold only letters, digits "
                        "and _ (at most 64)", name)
    if keyword.iskeyword(name):
        raise SpecError(path, "a Python keyword cannot be a name (expressions are parsed by "
                        "Python's parser)", name)
    if name in _RESERVED or name.startswith(_RESERVED_PREFIXES) or name in ex.FUNCTIONS \
            or name in TERRAIN_FUNCTIONS:
        raise SpecError(path, "this name is reserved (a function, a formulation gain, or a "
                        f"prefix dde uses: {', '.join(_RESERVED_PREFIXES)})", name)
    if name in taken:
        raise SpecError(path, f"name already used by {taken[name]}", name)
    return name


def entry_from_data(data: dict, where: str = "model.define", source: str = "",
                    default_name: str = "model", module: Any = None,
                    limits: ex.ExpressionLimits | None = None) -> DeclaredModel:
    """A :class:`DeclaredModel` of a model mapping; the cheap checks (keys, names, the
    formulation) here, the expressions when it is first built. Errors name
    ``where``:<field>."""
    if not isinstance(data, dict):
        raise SpecError(where, "a model must be a mapping (coordinates:, ...)",
                        type(data).__name__)
    _check_keys(data, KEYS, where, "the sections of a model")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not _MODEL_NAME.match(name):
        raise SpecError(at(where, "name"), "must be letters, digits, '_', '-' or '.'", name)
    if not _mapping(data.get("coordinates"), at(where, "coordinates"), "coordinates"):
        raise SpecError(at(where, "coordinates"), "a model needs at least one coordinate")
    form = _check_keys(data.get("formulation"), FORMULATION_KEYS, at(where, "formulation"),
                       "method and gains")
    method = form.get("method", "lambda_dot")
    from dde.mechanics.formulations import FORMULATIONS

    if method not in FORMULATIONS:
        raise SpecError(at(where, "formulation.method"), "unknown formulation", method,
                        FORMULATIONS.names())
    gains = {}
    for k in FORMULATION_KEYS[1:]:
        if k in form:
            v = form[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0:
                raise SpecError(at(where, f"formulation.{k}"), "must be a number ≥ 0", v)
            gains[k] = float(v)
    uses_terrain = any(_USES_TERRAIN.search(s) for s in _strings(
        {k: data.get(k) for k in KEYS if k not in ("scene", "metrics", "description")}))
    entry = DeclaredModel(
        name=name, build=lambda terrain=None: None,
        description=_text(data.get("description"), at(where, "description"))
        or f"model file {source or where}",
        equations=_text(data.get("equations"), at(where, "equations")) or "-",
        uses_terrain=uses_terrain, default_formulation=method, default_gains=gains,
        module=module if module is not None else sys.modules[__name__],
        data=data, where=where, source=source, limits=limits or ex.ExpressionLimits())
    entry.build = lambda terrain=None: entry.translation(terrain).system
    entry.initial = lambda params: entry.latest(params).initial(params)
    if data.get("scene") is not None:
        entry.scene = lambda traj, params, terrain=None: entry.translation(
            terrain if entry.uses_terrain else None).scene(traj, params, terrain)
    if data.get("metrics") is not None:
        entry.metrics = lambda traj, params: entry.latest(params).metrics(traj, params)
    return entry


def _flat():
    from dde.terrain import terrain_from_spec

    return terrain_from_spec({"type": "flat"})


def _strings(obj: Any):
    if isinstance(obj, str):
        yield obj
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from _strings(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _strings(v)


def entry_from_file(path: Path, module: Any = None, origin: str = "") -> DeclaredModel:
    """The model of a model file (dde's own or a plugin's), named by its ``name:`` or its
    file name."""
    path = Path(path)
    shown = _shown(path)
    data = read_model_file(path)
    return entry_from_data(data, shown, origin or shown, path.stem, module)


def entry_from_package(package: Any, name: str) -> DeclaredModel | None:
    """The model file ``<name>.yaml`` shipped in ``package`` (a module): how a plugin ships
    model files through the ``dde.models`` entry point group (``name = "pkg"``, with
    ``pkg/name.yaml`` as package data). None when the package has no such file."""
    from importlib import resources

    try:
        root = resources.files(package)
    except (TypeError, ModuleNotFoundError):
        return None
    for suffix in SUFFIXES:
        candidate = root / f"{name}{suffix}"
        if candidate.is_file():
            where = f"{package.__name__}/{name}{suffix}"
            data = read_model_text(candidate.read_text(encoding="utf-8"), where)
            entry = entry_from_data(data, where, where, name, package)
            if entry.name != name:
                raise SpecError(f"{where}:name", "must equal the entry point's name",
                                entry.name, [name])
            return entry
    return None


# ---- the translation: expressions -> SystemBuilder ---------------------------------------
class _Translation:
    """One model declared on a SystemBuilder for one terrain, with the compiled pieces
    of its hooks (initial coordinates, scene, metrics)."""

    def __init__(self, entry: DeclaredModel, terrain):
        self.entry = entry
        self.terrain = terrain
        self.where = entry.where
        d = entry.data
        self.b = b = SystemBuilder(entry.name, entry.description, entry.equations)
        self.taken: dict[str, str] = {}
        self.symbols: dict[str, ex.Value] = {}
        self.coord_dims: dict[str, Any] = {}
        self.param_dims: dict[str, Any] = {}

        # coordinates and their velocities
        for name, spec in _mapping(d.get("coordinates"), self.at("coordinates"),
                                   "coordinates").items():
            path = self.at(f"coordinates.{name}")
            _name_ok(name, path, self.taken)
            spec = _check_keys(spec, COORDINATE_KEYS, path, "unit, meaning")
            unit = _text(spec.get("unit", "m"), f"{path}.unit") or "m"
            q = b.coordinate(name, unit, _text(spec.get("meaning"), f"{path}.meaning"))
            dim = dims.parse_unit(unit)
            self.coord_dims[name] = dim
            self.taken[name] = f"coordinate {name}"
            self.taken[f"{name}_dot"] = f"the velocity of {name}"
            self.symbols[name] = ex.scalar(q, dim)
            self.symbols[f"{name}_dot"] = ex.scalar(
                b.velocity(name), None if dim is None else dims.div(dim, dims.TIME))
        self.q, self.qd, _ = b.symbols()
        self.q_qd = ca.vertcat(self.q, self.qd)

        # parameters, then the terrain's (after them, as the Python models declare them)
        for name, spec in _mapping(d.get("parameters"), self.at("parameters"),
                                   "parameters").items():
            path = self.at(f"parameters.{name}")
            _name_ok(name, path, self.taken)
            if isinstance(spec, (int, float)) and not isinstance(spec, bool):
                spec = {"default": spec}
            spec = _check_keys(spec, PARAMETER_KEYS, path, "default, unit, meaning, source, "
                               "positive")
            if "default" not in spec:
                raise SpecError(f"{path}.default", "is required (the parameter's value)")
            default = spec["default"]
            if isinstance(default, bool) or not isinstance(default, (int, float)) \
                    or not math.isfinite(default):
                raise SpecError(f"{path}.default", "must be a finite number", default)
            positive = spec.get("positive", False)
            if not isinstance(positive, bool):
                raise SpecError(f"{path}.positive", "must be true or false", positive)
            if positive and default <= 0:
                raise SpecError(f"{path}.default", "must be > 0 (positive: true)", default)
            unit = _text(spec.get("unit"), f"{path}.unit")
            source = _text(spec.get("source"), f"{path}.source") or \
                "assumed: not stated in the model file"
            p = b.parameter(name, float(default), unit, _text(spec.get("meaning"),
                            f"{path}.meaning"), source, positive)
            dim = dims.parse_unit(unit)
            self.param_dims[name] = dim
            self.taken[name] = f"parameter {name}"
            self.symbols[name] = ex.scalar(p, dim)
        self.own_parameters = [p.name for p, _ in b.parameters]
        self._terrain_symbols: dict[str, ca.SX] = {}
        if entry.uses_terrain and terrain is not None:
            # as dde.models.common.terrain_height declares them for the Python models
            for name, value in terrain.parameters().items():
                s = b.parameter(TERRAIN_PREFIX + name, value, "", f"terrain {name}",
                                "terrain spec")
                self._terrain_symbols[name] = s
                self.symbols[TERRAIN_PREFIX + name] = ex.scalar(s, None)
                self.taken[TERRAIN_PREFIX + name] = "a terrain parameter"

        self.functions = dict(ex.FUNCTIONS)
        self.functions["ddt"] = ex.Function("ddt", (1, 1), self._ddt,
                                            "ddt(e): time derivative of e(q) along q̇")
        self._add_terrain_functions()

        self.dynamics = ex.Scope(self.symbols, self.functions)
        for name, text in _mapping(d.get("definitions"), self.at("definitions"),
                                   "names to expressions").items():
            path = self.at(f"definitions.{name}")
            _name_ok(name, path, self.taken)
            self.symbols[name] = self.parse(text, path)
            self.taken[name] = f"definition {name}"

        # named points, point masses
        self.point_values: dict[str, ex.Value] = {}
        for name, text in _mapping(d.get("points"), self.at("points"),
                                   "names to positions").items():
            path = self.at(f"points.{name}")
            _name_ok(name, path, self.taken)
            v = self._position(text, path)
            b.point(name, v.sx)
            self.point_values[name] = v
            self.symbols[name] = v
            self.taken[name] = f"point {name}"
        for name, spec in _mapping(d.get("masses"), self.at("masses"),
                                   "names to {mass, position}").items():
            path = self.at(f"masses.{name}")
            _name_ok(name, path, self.taken)
            spec = _check_keys(spec, MASS_KEYS, path, "mass, position")
            for k in MASS_KEYS:
                if k not in spec:
                    raise SpecError(f"{path}.{k}", "is required")
            mass = self.parse(spec["mass"], f"{path}.mass", "scalar")
            self.no_state(mass, f"{path}.mass", "a mass", spec["mass"])
            ex.check_dimension(mass, dims.MASS, f"{path}.mass", "a mass", spec["mass"])
            pos = self._position(spec["position"], f"{path}.position")
            b.point_mass(mass.sx, pos.sx, label=name)
            self.point_values[name] = pos
            self.symbols[name] = pos
            self.taken[name] = f"point mass {name}"

        # energies
        extra = ca.SX(0)  # the kinetic terms besides the point masses (quadratic by design)
        for key, want, what in (("kinetic", dims.ENERGY, "a kinetic energy term"),
                                ("potential", dims.ENERGY, "a potential energy term"),
                                ("dissipation", dims.POWER, "a dissipation term")):
            for path, text in self._terms(d.get(key), self.at(key)):
                v = self.parse(text, path, "scalar")
                ex.check_dimension(v, want, path, what, text)
                if key == "potential" and ca.depends_on(v.sx, self.qd):
                    raise SpecError(path, "the potential depends on velocities; put velocity "
                                    "terms in kinetic (or dissipation)", text)
                if key == "kinetic":
                    extra += v.sx
                getattr(b, key)(v.sx)
        if not extra.is_zero() and (
                ca.depends_on(ca.hessian(extra, self.qd)[0], self.qd) or self._nonzero(
                    ca.substitute(ca.gradient(extra, self.qd), self.qd,
                                  ca.DM.zeros(self.qd.shape)))):
            raise SpecError(self.at("kinetic"), "the kinetic energy must be a quadratic form "
                            "of the velocities, T = ½ q̇ᵀ M(q) q̇ (no term constant or linear "
                            "in q̇; dde's models are scleronomic)")

        # constraints
        for kind, default_unit in (("holonomic", "m"), ("nonholonomic", "m/s")):
            for name, spec in _mapping(d.get(kind), self.at(kind),
                                       "names to {expression, unit, meaning}").items():
                path = self.at(f"{kind}.{name}")
                if not isinstance(name, str) or not _NAME.match(name):
                    raise SpecError(path, "a constraint name holds letters, digits and _",
                                    name)
                if isinstance(spec, str):
                    spec = {"expression": spec}
                spec = _check_keys(spec, CONSTRAINT_KEYS, path, "expression, unit, meaning")
                if "expression" not in spec:
                    raise SpecError(f"{path}.expression", "is required")
                v = self.parse(spec["expression"], f"{path}.expression", "scalar")
                unit = _text(spec.get("unit"), f"{path}.unit")
                if not unit:  # the residual's own unit where it is known, else the default
                    unit = _residual_unit(v.dim, kind) or default_unit
                want = dims.parse_unit(unit)
                if want is None:
                    raise SpecError(f"{path}.unit", "not a unit dde knows (m, rad, m/s, "
                                    "rad/s, m², ...: the multiplier's unit follows from it)",
                                    unit)
                if v.dim not in (None, ex.ANY) and v.dim != want:
                    raise SpecError(f"{path}.unit", f"the residual's unit is "
                                    f"[{dims.format_dim(v.dim)}], not [{unit}] (the "
                                    f"multiplier's would be {multiplier_unit(kind, unit)})",
                                    unit)
                depends = ca.depends_on(v.sx, self.qd)
                if kind == "holonomic" and depends:
                    raise SpecError(f"{path}.expression", "a holonomic constraint H(q) = 0 "
                                    "depends on the coordinates only; this one has "
                                    "velocities: declare it under nonholonomic",
                                    spec["expression"])
                if kind == "nonholonomic" and not depends:
                    raise SpecError(f"{path}.expression", "a nonholonomic constraint "
                                    "N(q, q̇) = 0 depends on velocities; this one does not: "
                                    "declare it under holonomic", spec["expression"])
                getattr(b, kind)(name, v.sx, _text(spec.get("meaning"), f"{path}.meaning"),
                                 unit=unit)

        # inputs
        coords = b.coordinate_names
        self.input_symbols: dict[str, ex.Value] = {}
        for name, spec in _mapping(d.get("inputs"), self.at("inputs"),
                                   "names to {coordinate} or {power}").items():
            path = self.at(f"inputs.{name}")
            _name_ok(name, path, self.taken)
            spec = _check_keys(spec, INPUT_KEYS, path, "coordinate or power, unit, meaning")
            meaning = _text(spec.get("meaning"), f"{path}.meaning")
            unit = _text(spec.get("unit"), f"{path}.unit")
            if ("coordinate" in spec) == ("power" in spec):
                raise SpecError(path, "give one of coordinate (a generalized force on it) "
                                "or power (the input's virtual power)")
            if "coordinate" in spec:
                c = spec["coordinate"]
                if c not in coords:
                    close = difflib.get_close_matches(str(c), coords, n=1, cutoff=0.6)
                    raise SpecError(f"{path}.coordinate", "unknown coordinate"
                                    + (f"; did you mean {close[0]!r}?" if close else ""),
                                    c, coords)
                cdim = self.coord_dims[c]
                dim = None if cdim is None else dims.div(dims.ENERGY, cdim)
                if unit and dims.parse_unit(unit) is not None and dim is not None \
                        and dims.parse_unit(unit) != dim:
                    raise SpecError(f"{path}.unit", f"a generalized force on {c} has the unit "
                                    f"[{dims.format_dim(dim)}]", unit)
                b.input(c, name, unit, meaning)
            else:
                unit_dim = dims.parse_unit(unit) if unit else None
                tau = ca.SX.sym(name)
                scope = ex.Scope({**self.symbols, name: ex.scalar(
                    tau, unit_dim if unit_dim is not None else dims.DIMENSIONLESS)},
                    self.functions, "the virtual power")
                v = ex.parse(spec["power"], scope, f"{path}.power", entry.limits, "scalar")
                P = ca.SX(v.sx)
                if not ca.depends_on(P, tau):
                    raise SpecError(f"{path}.power", f"the virtual power must contain the "
                                    f"input {name!r} (P = {name} · rate)", spec["power"])
                rate = ca.gradient(P, tau)
                if ca.depends_on(rate, tau):
                    raise SpecError(f"{path}.power", f"the virtual power must be linear in "
                                    f"{name!r}", spec["power"])
                if ca.depends_on(ca.jacobian(rate, self.qd), self.qd):
                    raise SpecError(f"{path}.power", "the virtual power must be linear in the "
                                    "velocities (B(q) may not depend on q̇)", spec["power"])
                rest = ca.substitute(P, tau, 0)
                if not ca.SX(rest).is_zero() and self._nonzero(rest):
                    raise SpecError(f"{path}.power", f"the virtual power has terms without "
                                    f"{name!r}: P = {name} · rate only", spec["power"])
                if unit_dim is not None and v.dim not in (None, ex.ANY):
                    ex.check_dimension(v, dims.POWER, f"{path}.power", "the virtual power",
                                       spec["power"])
                elif not unit and v.dim not in (None, ex.ANY):
                    unit = dims.format_dim(dims.generalized_force(v.dim))
                    unit = "N·m" if unit == "J" else unit
                b.input_power(name, rate, unit, meaning)
            self.input_symbols[name] = ex.scalar(ca.SX.sym(name))
            self.taken[name] = f"input {name}"

        self.system: MechanicalSystem = b.build()
        self.p = self.system.p
        self._initial = self._initial_function(d.get("initial"))
        self._outputs: dict[str, Any] = {}

    # ---- helpers ------------------------------------------------------------------------
    def at(self, field_path: str) -> str:
        return at(self.where, field_path)

    def parse(self, text, path: str, expect: str | None = None,
              scope: ex.Scope | None = None) -> ex.Value:
        v = ex.parse(text, scope or self.dynamics, path, self.entry.limits, expect)
        if v.number is not None:
            v = ex.Value(ca.SX(v.number), 1, v.dim, v.number)
        return v

    def no_state(self, v: ex.Value, path: str, what: str, text) -> None:
        if ca.depends_on(v.sx, self.q_qd):
            raise SpecError(path, f"{what} must not depend on the coordinates or velocities",
                            text)

    def _position(self, text, path: str) -> ex.Value:
        v = self.parse(text, path, "vector")
        if v.size not in (2, 3):
            raise SpecError(path, f"a position has 2 or 3 components, got {v.size}", text)
        if ca.depends_on(v.sx, self.qd):
            raise SpecError(path, "a position depends on the coordinates only; this one has "
                            "velocities", text)
        ex.check_dimension(v, dims.LENGTH, path, "a position", text)
        return v

    def _terms(self, value, path: str):
        if value is None:
            return
        if isinstance(value, list):
            for i, v in enumerate(value):
                yield f"{path}[{i}]", v
        else:
            yield path, value

    def _nonzero(self, expr: ca.SX) -> bool:
        """``expr`` of (q, q̇, p) nonzero at a few random points (a structural nonzero may
        still vanish identically)."""
        expr = ca.SX(expr)
        if expr.is_zero():
            return False
        q, qd, p = self.b.symbols()
        f = ca.Function("rest", [q, qd, p], [expr])
        rng = np.random.default_rng(0)
        for _ in range(3):
            v = np.array(f(rng.normal(size=q.numel()), rng.normal(size=qd.numel()),
                           rng.uniform(0.5, 2.0, size=p.numel())), float)
            if np.any(np.isfinite(v) & (np.abs(v) > 1e-12)):
                return True
        return False

    def _ddt(self, args: list[ex.Value], col: int) -> ex.Value:
        (a,) = args
        sx = ca.SX(a.sx)
        if ca.depends_on(sx, self.qd):
            raise ex.ExprError(col, "ddt(e): e must depend on the coordinates only")
        dim = a.dim if a.dim in (None, ex.ANY) else dims.div(a.dim, dims.TIME)
        return ex.Value(self.b.time_derivative(sx), a.size, None if dim is ex.ANY else dim)

    # the terrain, as functions of (x, y): its numbers are model parameters terrain_<name>
    def _height(self, x, y) -> ca.SX:
        """f(x, y), one expression per argument pair (shared by terrain(x) and its slopes,
        as a Python model shares its f: the same rounding in their derivatives)."""
        if self.terrain is None:
            return ca.SX(0)
        key = (str(x), str(y))
        memo = self.__dict__.setdefault("_heights", {})
        if key not in memo:
            memo[key] = self.terrain.height(x, y, self._terrain_symbols)
        return memo[key]

    def _add_terrain_functions(self) -> None:
        def args2(name, args, col):
            for i, a in enumerate(args):
                if a.size != 1:
                    raise ex.ExprError(col, f"{name}: argument {i + 1} must be a scalar")
                if a.dim not in (None, ex.ANY, dims.LENGTH):
                    raise ex.ExprError(col, f"{name}: the terrain's arguments are x and y in "
                                       f"m, got [{dims.format_dim(a.dim)}]")
            x = args[0].sx if args[0].number is None else args[0].number
            y = (args[1].sx if args[1].number is None else args[1].number) \
                if len(args) > 1 else 0.0
            return x, y

        def slopes(x, y) -> tuple[ca.SX, ca.SX]:
            if self.terrain is None:
                return ca.SX(0), ca.SX(0)
            X, Y = ca.SX.sym("X"), ca.SX.sym("Y")
            h = self._height(X, Y)
            gx, gy = ca.substitute([ca.jacobian(h, X), ca.jacobian(h, Y)], [X, Y],
                                   [ca.SX(x), ca.SX(y)])
            if isinstance(x, ca.SX) and x.is_symbolic() and not (
                    isinstance(y, ca.SX) and ca.depends_on(y, x)):
                gx = ca.jacobian(self._height(x, y), x)  # as flexible_wheel_2d.py derives it
            return gx, gy

        def height(args, col):
            x, y = args2("terrain", args, col)
            return ex.scalar(ca.SX(self._height(x, y)), dims.LENGTH)

        def dx(args, col):
            return ex.scalar(ca.SX(slopes(*args2("terrain_dx", args, col))[0]),
                             dims.DIMENSIONLESS)

        def dy(args, col):
            return ex.scalar(ca.SX(slopes(*args2("terrain_dy", args, col))[1]),
                             dims.DIMENSIONLESS)

        def gradient(args, col):
            gx, gy = slopes(*args2("terrain_gradient", args, col))
            return ex.vector(ca.vertcat(gx, gy), dims.DIMENSIONLESS)

        def normal(args, col):
            gx, gy = slopes(*args2("terrain_normal", args, col))
            k = ca.sqrt(1 + gx**2 + gy**2)
            return ex.vector(ca.vertcat(-gx / k, -gy / k, 1 / k), dims.DIMENSIONLESS)

        for name, fn, doc in (
                ("terrain", height, "terrain(x, y): height f of the spec's terrain [m] "
                 "(terrain(x): y = 0)"),
                ("terrain_dx", dx, "terrain_dx(x, y): slope ∂f/∂x"),
                ("terrain_dy", dy, "terrain_dy(x, y): slope ∂f/∂y"),
                ("terrain_gradient", gradient, "terrain_gradient(x, y): [∂f/∂x, ∂f/∂y]"),
                ("terrain_normal", normal, "terrain_normal(x, y): unit upward normal "
                 "[−f_x, −f_y, 1]/√(1 + f_x² + f_y²)")):
            self.functions[name] = ex.Function(name, (1, 2), fn, doc)

    # ---- hooks --------------------------------------------------------------------------
    def _initial_function(self, spec) -> ca.Function | None:
        spec = _mapping(spec, self.at("initial"), "coordinates to expressions")
        if not spec:
            return None
        params = {n: self.symbols[n] for n in self.own_parameters}
        scope = ex.Scope(params, dict(ex.FUNCTIONS), "initial (parameters only)",
                         {n: "is not a parameter: initial values are expressions of the "
                          "parameters" for n in self.taken if n not in params})
        out, self.initial_names = [], []
        for name, text in spec.items():
            path = self.at(f"initial.{name}")
            if name not in self.coord_dims:
                coords = list(self.coord_dims)
                close = difflib.get_close_matches(str(name), coords, n=1, cutoff=0.6)
                raise SpecError(path, "unknown coordinate" + (
                    f"; did you mean {close[0]!r}?" if close else ""), name, coords)
            v = self.parse(text, path, "scalar", scope)
            ex.check_dimension(v, self.coord_dims[name], path, f"the initial {name}", text)
            out.append(ca.SX(v.sx))
            self.initial_names.append(name)
        return ca.Function("initial", [self.system.p], [ca.vertcat(*out)])

    def _p(self, params: dict) -> np.ndarray:
        defaults = self.system.parameter_defaults()
        return np.array([float(params.get(n, defaults[n])) for n in self.system.parameter_names])

    def initial(self, params: dict) -> dict:
        if self._initial is None:
            return {}
        values = np.array(self._initial(self._p(params)), float).ravel()
        return dict(zip(self.initial_names, values.tolist(), strict=True))

    def output_scope(self) -> ex.Scope:
        t = ca.SX.sym("t")
        symbols = {**self.symbols, **self.input_symbols, "t": ex.scalar(t, dims.TIME)}
        return ex.Scope(symbols, self.functions)

    def _series(self, exprs: list[ca.SX], traj, params: dict) -> list[np.ndarray]:
        """Each expression of (q, q̇, p, inputs, t) along ``traj`` (one value per sample)."""
        scope = self._scope_cache()
        names = self.system.coordinate_names
        inputs = list(self.input_symbols)
        f = ca.Function("series", [self.q, self.qd, self.system.p,
                                   ca.vertcat(*[self.input_symbols[i].sx for i in inputs])
                                   if inputs else ca.SX(0, 1),
                                   scope.symbols["t"].sx], exprs)
        n = len(traj.t)
        Q = np.stack([traj.column(c) for c in names]) if n else np.zeros((len(names), 0))
        QD = np.stack([traj.column(f"{c}_dot") for c in names]) if n else Q
        U = np.stack([traj.column(i) for i in inputs]) if inputs else np.zeros((0, n))
        P = np.repeat(self._p(params)[:, None], n, axis=1)
        out = f.map(n)(Q, QD, P, U, np.asarray(traj.t)[None, :])
        out = out if isinstance(out, (list, tuple)) else [out]
        return [np.array(o, float) for o in out]

    def _scope_cache(self) -> ex.Scope:
        if "scope" not in self._outputs:
            self._outputs["scope"] = self.output_scope()
        return self._outputs["scope"]

    def metrics(self, traj, params: dict) -> dict:
        spec = _mapping(self.entry.data.get("metrics"), self.at("metrics"),
                        "names to {expression, reduce}")
        if "metrics" not in self._outputs:
            parsed = []
            for name, item in spec.items():
                path = self.at(f"metrics.{name}")
                if isinstance(item, (str, int, float)) and not isinstance(item, bool):
                    item = {"expression": item}
                item = _check_keys(item, METRIC_KEYS, path, "expression, reduce")
                reduce = item.get("reduce", "final")
                if reduce not in REDUCTIONS:
                    raise SpecError(f"{path}.reduce", "unknown reduction", reduce, REDUCTIONS)
                if "expression" not in item:
                    raise SpecError(f"{path}.expression", "is required")
                v = ex.parse(item["expression"], self._scope_cache(), f"{path}.expression",
                             self.entry.limits, "scalar")
                parsed.append((name, reduce, ca.SX(v.sx)))
            self._outputs["metrics"] = parsed
        parsed = self._outputs["metrics"]
        if not parsed or not len(traj.t):
            return {}
        series = self._series([e for *_, e in parsed], traj, params)
        out = {}
        t = np.asarray(traj.t, float)
        for (name, reduce, _), s in zip(parsed, series, strict=True):
            out[name] = reduce_series(s.ravel(), t, reduce)
        return out

    def scene(self, traj, params: dict, terrain=None):
        from dde.models.scene import Arrows, Points, Ring, Scene, Segments

        spec = _check_keys(self.entry.data.get("scene"), SCENE_KEYS, self.at("scene"),
                           "plane, spheres, segments, disks, arrows, path, terrain")
        plane = spec.get("plane", "xz")
        if plane not in ("xz", "xy"):
            raise SpecError(self.at("scene.plane"), "how 2-vectors are drawn", plane,
                            ["xz", "xy"])
        items: list[tuple[str, str, dict]] = []  # (kind, name, spec)
        exprs: list[ca.SX] = []
        scope = self._scope_cache()

        def vec(text, path, size3=True) -> int:
            v = ex.parse(text, scope, path, self.entry.limits)
            sx = ca.SX(v.sx)
            if size3:
                if v.size == 2:
                    sx = ca.vertcat(sx[0], 0, sx[1]) if plane == "xz" else \
                        ca.vertcat(sx[0], sx[1], 0)
                elif v.size != 3:
                    raise SpecError(path, f"a point has 2 or 3 components, got {v.size}", text)
            elif v.size != 1:
                raise SpecError(path, "must be a scalar", text)
            exprs.append(sx)
            return len(exprs) - 1

        for kind, keys in (("spheres", SPHERE_KEYS), ("segments", SEGMENT_KEYS),
                           ("disks", DISK_KEYS), ("arrows", ARROW_KEYS)):
            for name, item in _mapping(spec.get(kind), self.at(f"scene.{kind}"),
                                       "names to shapes").items():
                path = self.at(f"scene.{kind}.{name}")
                item = _check_keys(item, keys, path, ", ".join(keys))
                required = {"spheres": ("at",), "segments": ("from", "to"),
                            "disks": ("center", "radius"), "arrows": ("from", "vector")}[kind]
                for k in required:
                    if k not in item:
                        raise SpecError(f"{path}.{k}", "is required")
                slots = {}
                for k in keys:
                    if k in item and k not in ("rim_points",) and not (
                            kind == "spheres" and k == "radius"):
                        slots[k] = vec(item[k], f"{path}.{k}", k not in ("radius", "angle"))
                items.append((kind, name, {**item, "_slots": slots}))
        path_slot = vec(spec["path"], self.at("scene.path")) if "path" in spec else None
        series = self._series(exprs, traj, params) if exprs else []

        def get(i):  # (n, 3) or (n,)
            a = series[i]
            return a.T if a.shape[0] == 3 else a.ravel()

        out = Scene(t=traj.t)
        for kind, name, item in items:
            s = item["_slots"]
            where = f"robot/{name}"
            if kind == "spheres":
                radius = item.get("radius", 0.05)
                if isinstance(radius, bool) or not isinstance(radius, (int, float)) \
                        or not radius > 0:
                    raise SpecError(self.at(f"scene.spheres.{name}.radius"),
                                    "must be a number > 0 (m)", radius)
                out.points.append(Points(where, get(s["at"])[:, None, :], float(radius)))
            elif kind == "segments":
                out.segments.append(Segments(where, np.stack(
                    [get(s["from"]), get(s["to"])], axis=1)[:, None, :, :]))
            elif kind == "arrows":
                out.arrows.append(Arrows(where, get(s["from"])[:, None, :],
                                         get(s["vector"])[:, None, :]))
            else:
                n = len(traj.t)
                axis = get(s["axis"]) if "axis" in s else np.tile([0.0, 1.0, 0.0], (n, 1))
                norm = np.linalg.norm(axis, axis=1, keepdims=True)
                axis = axis / np.where(norm > 0, norm, 1.0)
                rim = item.get("rim_points", 0)
                if isinstance(rim, bool) or not isinstance(rim, int) or not 0 <= rim <= 64:
                    raise SpecError(self.at(f"scene.disks.{name}.rim_points"),
                                    "must be an integer 0–64", rim)
                out.rings.append(Ring(where, get(s["center"]), axis, get(s["radius"]),
                                      get(s["angle"]) if "angle" in s else None, rim))
        if path_slot is not None:
            out.actual_path = get(path_slot)
        show = spec.get("terrain", True)
        if not isinstance(show, bool):
            raise SpecError(self.at("scene.terrain"), "must be true or false", show)
        if show and terrain is not None and self.entry.uses_terrain and len(traj.t):
            from dde.terrain import mesh

            xs = [float(np.min(out.actual_path[:, 0])), float(np.max(out.actual_path[:, 0]))] \
                if out.actual_path is not None else [-1.0, 1.0]
            ys = [float(np.min(out.actual_path[:, 1])), float(np.max(out.actual_path[:, 1]))] \
                if out.actual_path is not None else [-1.0, 1.0]
            out.terrain_mesh = mesh(terrain, (xs[0] - 2, xs[1] + 2),
                                    (min(ys[0], 0) - 1.0, max(ys[1], 0) + 1.0), (120, 20))
        return out


def _residual_unit(dim, kind: str) -> str | None:
    """The unit of a constraint's residual from its dimension: an angle's for a
    dimensionless one (rad, rad/s: its multiplier is a torque), else the dimension's."""
    if dim is None or dim is ex.ANY:
        return None
    if dim == dims.DIMENSIONLESS:
        return "rad"
    if dim == dims.div(dims.DIMENSIONLESS, dims.TIME):
        return "rad/s"
    return dims.format_dim(dim)


def reduce_series(s: np.ndarray, t: np.ndarray, reduce: str) -> float:
    """One summary number of a series ``s`` on the times ``t`` (see :data:`REDUCTIONS`)."""
    if reduce == "final":
        return float(s[-1])
    if reduce == "initial":
        return float(s[0])
    if reduce == "min":
        return float(s.min())
    if reduce == "max":
        return float(s.max())
    if reduce == "max_abs":
        return float(np.abs(s).max())
    if reduce == "mean":
        return float(s.mean())
    if reduce == "rms":
        return float(np.sqrt(np.mean(s**2)))
    if reduce == "integral":
        return float(np.trapezoid(s, t))
    return float(np.abs(s - s[0]).max())  # drift


# ---- dde's own model files ---------------------------------------------------------------
def shipped_files() -> list[Path]:
    return sorted(p for p in FILES.glob("*") if p.suffix in SUFFIXES and p.is_file())


def _shipped_entry(path: Path) -> DeclaredModel:
    entry = entry_from_file(path, origin=_shown(path))
    if entry.name != path.stem:
        raise SpecError(f"{_shown(path)}:name", "must be the file's name", entry.name,
                        [path.stem])
    return entry


def _register_shipped() -> None:
    """Register every file of :data:`FILES` under its file name, parsed when first used
    (reading them costs ~2 ms each, which a process running another model never pays)."""
    for path in shipped_files():
        MODELS.register_deferred(path.stem, lambda path=path: _shipped_entry(path), "dde")


_register_shipped()
MODELS.from_module = entry_from_package  # a plugin's entry point naming a package: its file

__all__ = ["DeclaredModel", "entry_from_data", "entry_from_file", "entry_from_package",
           "read_model_text", "shipped_files"]

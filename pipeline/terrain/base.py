"""The :class:`Terrain` protocol: a surface z = f(x, y) the engine can differentiate.

A terrain is a type (``type_name``), a flat dict of numeric ``parameters()`` and a
height formula written once for both CasADi and numpy. The engine turns every
parameter into a symbolic input of the compiled model, so a sweep over a parameter
never recompiles; ``structure()`` (the type tree without numbers) is the part of a
terrain that a compiled model depends on and serves as its cache key.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from dde.config import ComponentConfig, describe_config, validate_config
from dde.errors import SpecError, SpecErrors, raise_all
from dde.registry import Registry, import_package_modules, subclass_of
from dde.terrain._math import namespace


@dataclass(frozen=True)
class Field:
    """One spec key of a terrain type, for validation messages and ``describe_types``."""

    name: str
    default: Any
    unit: str
    description: str


class Terrain(ABC):
    """A terrain surface z = f(x, y).

    Subclasses set ``type_name`` (the spec ``type``), ``Config`` (the typed declaration
    of their spec section, :mod:`dde.config`, from which ``FIELDS`` is derived:
    spec keys with
    defaults and units), ``formula``, ``thesis`` (equation numbers, "-" if none) and implement
    :meth:`parameters`, :meth:`_height`, :meth:`_grad_np`, :meth:`_hess_np` and
    :meth:`to_spec`.

    ``requires_mx``: True if the symbolic height must be built on ``casadi.MX``
    (the heightmap, which calls a CasADi interpolant); False for closed-form terrains,
    which work on SX, MX, DM and numpy alike.
    """

    type_name: ClassVar[str]
    # the constructor resolves relative file paths (directly or through child terrains)
    needs_base_dir: ClassVar[bool] = False
    requires_mx: ClassVar[bool] = False
    formula: ClassVar[str] = ""
    thesis: ClassVar[str] = "-"
    Config: ClassVar[type[ComponentConfig]] = ComponentConfig
    FIELDS: ClassVar[tuple[Field, ...]] = ()  # derived from Config

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "Config" in cls.__dict__:
            cls.FIELDS = tuple(Field(f["name"], f["default"], f["unit"], f["description"])
                               for f in describe_config(cls.Config))

    @classmethod
    def configure(cls, spec_path: str, **values: Any) -> Any:
        """``values`` checked against :attr:`Config` (SpecError naming the field)."""
        return validate_config(cls.Config, values, spec_path, f"terrain type {cls.type_name!r}")

    # -- parameters ------------------------------------------------------------------
    @abstractmethod
    def parameters(self) -> dict[str, float]:
        """Numeric parameters as a flat ``{identifier: float}`` dict."""

    def resolve_parameters(self, p: Mapping[str, Any] | None) -> dict[str, Any]:
        """Complete ``p`` with the terrain's own values; reject unknown names.

        ``p`` maps parameter names to CasADi symbols/expressions or numbers; names not
        in ``p`` take the terrain's values. ``None`` means all own values.
        """
        own = self.parameters()
        if p is None:
            return own
        unknown = sorted(set(p) - set(own))
        if unknown:
            raise KeyError(
                f"unknown parameter(s) {unknown} for terrain {self.type_name!r}; "
                f"valid: {sorted(own)}"
            )
        return {**own, **p}

    # -- height ----------------------------------------------------------------------
    def height(self, x: Any, y: Any, p: Mapping[str, Any] | None = None) -> Any:
        """Height f(x, y).

        ``x``, ``y``: CasADi SX/MX/DM or numpy arrays/floats (broadcast together);
        ``p``: parameter name → symbol or number (missing names take own values).
        Returns a CasADi expression if any input is a CasADi object, else numpy.
        """
        q = self.resolve_parameters(p)
        return self._height(x, y, q, namespace(x, y, q))

    @abstractmethod
    def _height(self, x: Any, y: Any, p: dict[str, Any], m: Any) -> Any:
        """Height with a complete parameter dict ``p`` in math namespace ``m``."""

    @abstractmethod
    def _grad_np(self, x: Any, y: Any, p: dict[str, Any]) -> tuple[Any, Any]:
        """Closed-form (f_x, f_y) for numpy inputs and numeric ``p``."""

    @abstractmethod
    def _hess_np(self, x: Any, y: Any, p: dict[str, Any]) -> tuple[Any, Any, Any]:
        """Closed-form (f_xx, f_xy, f_yy) for numpy inputs and numeric ``p``."""

    def level_parameters(self) -> dict[str, float] | None:
        """Parameter values that level this terrain to flat ground of the same structure
        (a bump field with every height 0), or None if the type cannot be levelled.
        Planners use it to calibrate on flat ground with the experiment's compiled model."""
        return None

    # -- identity ----------------------------------------------------------------------
    def structure(self) -> dict:
        """The type tree without numeric values (a compile-cache key)."""
        return {"type": self.type_name}

    @abstractmethod
    def to_spec(self) -> dict:
        """A spec dict that :func:`terrain_from_spec` turns back into this terrain."""

    @classmethod
    def spec_keys(cls) -> list[str]:
        """Valid spec keys besides ``type``."""
        return [f.name for f in cls.FIELDS]

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.to_spec().items() if k != "type")
        return f"{type(self).__name__}({args})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Terrain):
            return NotImplemented
        return self.structure() == other.structure() and self.to_spec() == other.to_spec()

    def __hash__(self) -> int:
        return hash(repr(self.to_spec()))


# --------------------------------------------------------------------------- the registry
def _discover() -> None:
    import_package_modules("dde.terrain", skip=("base", "geometry"))


TERRAINS: Registry[type[Terrain]] = Registry("terrain type", group="dde.terrains",
                                             discover=_discover,
                                             check=subclass_of(Terrain, "a Terrain class"))


def register_terrain(cls: type[Terrain]) -> type[Terrain]:
    """Add a terrain type under its ``type_name`` (dde's terrain modules and plugins)."""
    TERRAINS.register(cls.type_name, cls)
    return cls


def terrain_from_spec(
    spec: Mapping[str, Any] | None, path: str = "terrain", base_dir: Any = None
) -> Terrain:
    """Build a terrain from its spec dict, validating every field.

    ``None`` or ``{}`` is flat ground at z = 0. Errors are :class:`SpecError` naming the
    field (``terrain.type``, ``terrain.sigma``, ``terrain.terms[1].width``, ...).
    ``base_dir`` resolves relative heightmap file paths (default: the working directory).
    """
    if spec is None:
        return TERRAINS.get("flat")()
    if not isinstance(spec, Mapping):
        raise SpecError(path, "must be a mapping with a 'type' key", value=spec)
    if len(spec) == 0:
        return TERRAINS.get("flat")()
    valid_types = TERRAINS.names()
    if "type" not in spec:
        raise SpecError(f"{path}.type", "is required", valid=valid_types)
    kind = spec["type"]
    if not isinstance(kind, str) or kind not in TERRAINS:
        raise SpecError(f"{path}.type", f"unknown terrain type{TERRAINS.suggest(kind)}",
                        value=kind, valid=valid_types)
    cls = TERRAINS.get(kind)
    allowed = cls.spec_keys()
    errors: list[SpecError] = []  # every error of the section, in its order (one pass)
    meant: set[str] = set()  # the keys misspelt ones stand for: not reported again
    for key in spec:
        if key == "type":
            continue
        if key not in allowed:
            import difflib

            close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            meant.update(f"{path}.{c}" for c in close)
            errors.append(SpecError(f"{path}.{key}", f"unknown key for terrain type "
                                    f"{kind!r}{hint}", valid=["type", *allowed]))
    kwargs = {k: v for k, v in spec.items() if k != "type" and k in allowed}
    try:
        if cls.needs_base_dir:
            terrain = cls(**kwargs, spec_path=path, base_dir=base_dir)
        else:
            terrain = cls(**kwargs, spec_path=path)
    except SpecError as exc:
        found = exc.errors if isinstance(exc, SpecErrors) else [exc]
        errors += [e for e in found if not (errors and e.path in meant)]
        if not errors:
            raise
    if errors:
        order = {f"{path}.{k}": i for i, k in enumerate(spec)}
        errors.sort(key=lambda e: min((i for k, i in order.items()
                                       if (e.path or "") == k
                                       or (e.path or "").startswith((k + ".", k + "["))),
                                      default=len(order)))
        raise_all(errors)
    return terrain


def describe_types() -> list[dict]:
    """The catalogue of terrain types for ``dde list terrains``.

    Each entry: ``name``; ``description`` (first sentence of the docstring, e.g.
    "Gaussian bump."); ``summary`` (the docstring's first paragraph: parameters,
    defaults, units, equation); ``formula``; ``equation`` (the thesis equation numbers,
    "-" if the type is not in the thesis); ``requires_mx``; ``parameters`` (list of
    ``name``, ``default``, ``unit``, ``description``).
    """
    out = []
    for name, cls in TERRAINS.items():
        summary = " ".join((cls.__doc__ or "").strip().split("\n\n")[0].split())
        out.append(
            {
                "name": name,
                "description": summary.split(". ")[0].rstrip(".") + ".",
                "summary": summary,
                "formula": cls.formula,
                "equation": cls.thesis,
                "requires_mx": bool(cls.requires_mx),
                "parameters": [
                    {
                        "name": f.name,
                        "default": f.default,
                        "unit": f.unit,
                        "description": f.description,
                    }
                    for f in cls.FIELDS
                ],
            }
        )
    return out

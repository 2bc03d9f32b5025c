"""The controller protocol and the controller registry.

A controller is a law u = κ(t, x; p_c) evaluated inside the right-hand side (a CasADi
expression, compiled with the model, never a Python callback). Its numbers are
parameters ``p_c`` so that one compiled closed loop serves every value.

Controllers are registered by name in :data:`CONTROLLERS`: dde's own are the modules of
``pipeline/controllers/``, other packages add theirs through the ``dde.controllers``
entry point group. A controller whose numbers are computed at build time by simulating
the model (Dubins timing, bump-correction design) is built by its planner in
:mod:`dde.planners`; the law itself lives here.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import casadi as ca

from dde.config import ComponentConfig, describe_config, validate_config
from dde.errors import SpecError
from dde.registry import Registry, import_package_modules, subclass_of


def _number(spec: dict, key: str, path: str, default: float | None = None) -> float:
    value = spec.get(key, default)
    if value is None:
        raise SpecError(f"{path}.{key}", "is required")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SpecError(f"{path}.{key}", "must be a number", value)
    if value != value or abs(value) == float("inf"):
        raise SpecError(f"{path}.{key}", "must be finite", value)
    return float(value)


class Controller(ABC):
    """A law u = κ(t, x; p_c) with its numbers as parameters ``p_c``."""

    type_name: str = ""
    equations: str = ""
    keys: tuple[str, ...] = ("type",)  # the spec keys of this controller type (from Config)
    Config: type[ComponentConfig] = ComponentConfig  # the typed declaration of the section

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        if "Config" in cls.__dict__:
            cls.keys = ("type", *cls.Config.keys())

    @classmethod
    def describe(cls) -> list[dict]:
        """The section's keys with defaults, units and descriptions (``dde list``)."""
        return describe_config(cls.Config)

    @abstractmethod
    def parameters(self) -> dict[str, float]: ...

    @abstractmethod
    def expression(self, t: ca.SX, fos, p) -> ca.SX:
        """Inputs as an expression of t and the state ``fos.x``; ``p(name)`` gives a parameter."""

    @classmethod
    def check_section(cls, spec: dict, path: str, names: ModelNames) -> list[SpecError]:
        """Every error of the section that the model's names reveal (inputs, states,
        coordinates), cheaply: nothing derived, formulated or designed (``dde validate``
        without ``--deep``). The constructor checks the same again."""
        return []

    def reference(self, t: ca.SX, fos, p) -> dict[str, ca.SX]:
        """Desired signals to store under /reference (name → expression of t)."""
        return {}

    def structure(self) -> str:
        """Cache key of the compiled closed loop: everything but parameter values.

        Controllers that embed data in the expression (gain tables, nominal
        trajectories) must add a hash of that data.
        """
        return f"{type(self).__name__}:{sorted(self.parameters())}:{self._shape()}"

    def _shape(self) -> str:
        return ""

    def max_step(self, values: dict | None = None) -> float:
        """Largest integrator step that cannot jump over a feature of the law (0: none),
        for the parameter ``values`` of the run (default: :meth:`parameters`).

        After a long quiet phase BDF steps grow to tens of seconds and a set-point
        step of width w that follows is stepped over unseen (measured: a Sfeir RSR
        run integrated in one piece landed 6.8 m off its goal instead of 0.016 m).
        The experiment caps the solver's step at this value.
        """
        return 0.0


@dataclass(frozen=True)
class ModelNames:
    """The names a controller section refers to, known before formulating."""

    states: list[str]
    inputs: list[str]
    coordinates: list[str]


def _discover() -> None:
    import_package_modules("dde.controllers", skip=("base",))


CONTROLLERS: Registry[type[Controller]] = Registry(
    "controller", group="dde.controllers", discover=_discover,
    check=subclass_of(Controller, "a Controller class"))


def register_controller(cls: type[Controller], keys: set[str] | None = None) -> type[Controller]:
    """Add a controller type (modules of pipeline/controllers/ and plugins call this).

    ``cls(spec, fos, path, context)`` builds the law from its spec section; ``keys``
    (default ``cls.keys``) are the keys that section may have besides ``type``.
    """
    if keys is not None:
        cls.keys = tuple(sorted(set(keys) | {"type"}))
    CONTROLLERS.register(cls.type_name, cls)
    return cls


def controller_keys(kind: str) -> set[str]:
    return set(CONTROLLERS.get(kind).keys) | {"type"}


def controller_type(spec, path: str = "controller") -> str:
    """The registered type of a controller section (SpecError naming the valid ones)."""
    if not isinstance(spec, dict):
        raise SpecError(path, "must be a mapping", spec)
    kind = spec.get("type", "constant")
    if not isinstance(kind, str) or kind not in CONTROLLERS:
        raise SpecError(f"{path}.type", f"unknown controller{CONTROLLERS.suggest(kind)}", kind,
                        CONTROLLERS.names())
    cls = CONTROLLERS.get(kind)
    if cls.Config is ComponentConfig:  # a plugin without a typed declaration: keys only
        for key in spec:
            if key not in controller_keys(kind):
                raise SpecError(f"{path}.{key}", f"unknown key for a {kind} controller", key,
                                sorted(controller_keys(kind)))
    else:
        validate_config(cls.Config, {k: v for k, v in spec.items() if k != "type"}, path,
                        f"a {kind} controller")
    return kind


def controller_from_spec(
    spec: dict | None, fos, path: str = "controller", context: dict | None = None
) -> Controller:
    """Build the law of a controller section (the types without a build-time planner)."""
    spec = spec or {"type": "constant"}
    kind = controller_type(spec, path)
    return CONTROLLERS.get(kind)(spec, fos, path, context or {})

"""The planner registry: controller type → ``design(spec, fos, path, context)``."""

from __future__ import annotations

from collections.abc import Callable

from dde.controllers.base import CONTROLLERS, Controller, controller_type
from dde.registry import Registry, import_package_modules, with_attributes

Planner = Callable[..., Controller]  # design(spec, fos, path, context) -> Controller


def _discover() -> None:
    import_package_modules("dde.planners", skip=("registry",))


PLANNERS: Registry[Planner] = Registry("planner", group="dde.planners", discover=_discover,
                                       check=with_attributes("a planner", "__call__"))


def register_planner(kind: str, design: Planner) -> Planner:
    """Build controllers of type ``kind`` with ``design`` (it validates the section,
    simulates what it needs and returns the law)."""
    return PLANNERS.register(kind, design)


def design_controller(spec: dict | None, fos, path: str = "controller",
                      context: dict | None = None) -> Controller:
    """The controller of a spec section: planned at build time where its type has a
    planner, else built directly from its law."""
    spec = spec or {"type": "constant"}
    kind = controller_type(spec, path)  # validated once, here
    if kind in PLANNERS:
        return PLANNERS.get(kind)(spec, fos, path, context or {})
    return CONTROLLERS.get(kind)(spec, fos, path, context or {})

"""Control laws, one module per controller type (``constant``, ``pd``, ``lqr``,
``sfeir_dubins``, ``rough_dubins``, ``bump_correction``), registered by name in
:data:`CONTROLLERS`; other packages add theirs through the ``dde.controllers`` entry
point group. Laws only: the build-time designs that simulate the model are in
:mod:`dde.planners`.
"""

from dde.controllers.base import (
    CONTROLLERS,
    Controller,
    controller_from_spec,
    controller_type,
    register_controller,
)

__all__ = ["CONTROLLERS", "Controller", "controller_from_spec", "controller_type",
           "register_controller"]

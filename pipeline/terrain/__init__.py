"""Terrains z = f(x, y) for the Lagrangian engine, and the contact geometry on them.

Public API
----------
- :class:`Terrain` — the protocol: ``type_name``, ``parameters()``, ``height(x, y, p)``,
  ``structure()``, ``to_spec()``, ``requires_mx``.
- Types (the registry ``TERRAINS``; plugins add theirs through the ``dde.terrains``
  entry point group): ``flat``, ``gaussian``, ``step``, ``sinusoid``, ``sum``,
  ``heightmap``.
- :func:`terrain_from_spec` (validation with :class:`~dde.errors.SpecError`),
  :func:`describe_types` (for ``dde list terrains``).
- Geometry: :func:`gradient`, :func:`hessian`, :func:`contact_angle` (4.20),
  :func:`contact_angle_2d` (4.1), :func:`wheel_plane_angles` (δ, η of 5.2),
  :func:`contact_frame`, :func:`mesh`, :func:`symbolic_parameters`,
  :func:`parameter_values`.

Every parameter in ``parameters()`` is meant to become a symbolic input of the compiled
model: build ``p, pvec, names = symbolic_parameters(terrain)`` and pass ``p`` to
``height``/``gradient``/... ; feed ``parameter_values(terrain)`` (or another terrain of the
same ``structure()``) at run time.

Numeric results of the geometry functions put the component axis first (gradient
``(2, ...)``, Hessian ``(2, 2, ...)``, frame vectors ``(3, ...)``), so ``g[0]`` is f_x on
both the CasADi and the numpy path.
"""

from dde.terrain.analytic import FlatTerrain, GaussianTerrain, SinusoidTerrain, StepTerrain
from dde.terrain.base import (
    TERRAINS,
    Field,
    Terrain,
    describe_types,
    register_terrain,
    terrain_from_spec,
)
from dde.terrain.composite import SumTerrain
from dde.terrain.geometry import (
    contact_angle,
    contact_angle_2d,
    contact_frame,
    gradient,
    hessian,
    mesh,
    parameter_values,
    symbolic_parameters,
    wheel_plane_angles,
)
from dde.terrain.heightmap import HeightmapTerrain

__all__ = [
    "TERRAINS",
    "Field",
    "FlatTerrain",
    "GaussianTerrain",
    "HeightmapTerrain",
    "SinusoidTerrain",
    "StepTerrain",
    "SumTerrain",
    "Terrain",
    "contact_angle",
    "contact_angle_2d",
    "contact_frame",
    "describe_types",
    "gradient",
    "hessian",
    "mesh",
    "register_terrain",
    "parameter_values",
    "symbolic_parameters",
    "terrain_from_spec",
    "wheel_plane_angles",
]

"""The terrain type registry, spec validation and the type catalogue."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pipeline.errors import SpecError
from pipeline.terrain.analytic import FlatTerrain, GaussianTerrain, SinusoidTerrain, StepTerrain
from pipeline.terrain.base import Terrain
from pipeline.terrain.composite import SumTerrain
from pipeline.terrain.heightmap import HeightmapTerrain

TERRAIN_TYPES: dict[str, type[Terrain]] = {
    cls.type_name: cls
    for cls in (
        FlatTerrain,
        GaussianTerrain,
        StepTerrain,
        SinusoidTerrain,
        SumTerrain,
        HeightmapTerrain,
    )
}

# types whose constructor resolves relative paths (directly or through children)
_NEEDS_BASE_DIR = {"sum", "heightmap"}


def terrain_from_spec(
    spec: Mapping[str, Any] | None, path: str = "terrain", base_dir: Any = None
) -> Terrain:
    """Build a terrain from its spec dict, validating every field.

    ``None`` or ``{}`` is flat ground at z = 0. Errors are :class:`SpecError` naming the
    field (``terrain.type``, ``terrain.sigma``, ``terrain.terms[1].width``, ...).
    ``base_dir`` resolves relative heightmap file paths (default: the working directory).
    """
    if spec is None:
        return FlatTerrain()
    if not isinstance(spec, Mapping):
        raise SpecError(path, "must be a mapping with a 'type' key", value=spec)
    if len(spec) == 0:
        return FlatTerrain()
    valid_types = sorted(TERRAIN_TYPES)
    if "type" not in spec:
        raise SpecError(f"{path}.type", "is required", valid=valid_types)
    kind = spec["type"]
    if not isinstance(kind, str) or kind not in TERRAIN_TYPES:
        raise SpecError(f"{path}.type", "unknown terrain type", value=kind, valid=valid_types)
    cls = TERRAIN_TYPES[kind]
    allowed = cls.spec_keys()
    for key in spec:
        if key == "type":
            continue
        if key not in allowed:
            raise SpecError(
                f"{path}.{key}", f"unknown key for terrain type {kind!r}", valid=["type", *allowed]
            )
    kwargs = {k: v for k, v in spec.items() if k != "type"}
    if kind in _NEEDS_BASE_DIR:
        return cls(**kwargs, spec_path=path, base_dir=base_dir)
    return cls(**kwargs, spec_path=path)


def describe_types() -> list[dict]:
    """The catalogue of terrain types for ``dde list terrains``.

    Each entry: ``name``; ``description`` (first sentence of the docstring, e.g.
    "Gaussian bump."); ``summary`` (the docstring's first paragraph: parameters,
    defaults, units, equation); ``formula``; ``equation`` (the thesis equation numbers,
    "-" if the type is not in the thesis); ``requires_mx``; ``parameters`` (list of
    ``name``, ``default``, ``unit``, ``description``).
    """
    out = []
    for name, cls in TERRAIN_TYPES.items():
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

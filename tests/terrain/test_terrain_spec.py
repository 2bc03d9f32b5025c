"""Spec validation: every bad input raises a SpecError naming the field."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dde.errors import SpecError
from dde.terrain import FlatTerrain, GaussianTerrain, terrain_from_spec

from .cases import GAUSS, STEP, heightmap_spec

HM = {
    "type": "heightmap",
    "values": np.zeros((5, 5)).tolist(),
    "x_extent": [0, 1],
    "y_extent": [0, 1],
}

BAD = [
    # (spec, field path, text that must appear in the message)
    ({"type": "bogus"}, "terrain.type", "gaussian"),
    ({"type": 3}, "terrain.type", "heightmap"),
    ({"center": [0, 0]}, "terrain.type", "required"),
    ({"type": "gaussian", "sigmaa": 1.0}, "terrain.sigmaa", "sigma"),
    ({"type": "flat", "height": 1.0}, "terrain.height", "z0"),
    ({"type": "gaussian", "sigma": 0.0}, "terrain.sigma", "positive"),
    ({"type": "gaussian", "sigma": -1.0}, "terrain.sigma", "positive"),
    ({"type": "gaussian", "sigma": [1.0, 0.0]}, "terrain.sigma[1]", "positive"),
    ({"type": "gaussian", "sigma": [1.0, 2.0, 3.0]}, "terrain.sigma", "two"),
    ({"type": "gaussian", "sigma": "wide"}, "terrain.sigma", "positive"),
    ({"type": "gaussian", "sigma": math.nan}, "terrain.sigma", "finite"),
    ({"type": "gaussian", "amplitude": math.inf}, "terrain.amplitude", "finite"),
    ({"type": "gaussian", "amplitude": "1"}, "terrain.amplitude", "number"),
    ({"type": "gaussian", "amplitude": True}, "terrain.amplitude", "number"),
    ({"type": "gaussian", "center": [10.0]}, "terrain.center", "two"),
    ({"type": "gaussian", "center": 10.0}, "terrain.center", "two"),
    ({"type": "gaussian", "center": [10.0, None]}, "terrain.center[1]", "number"),
    ({"type": "step", "width": 0.0}, "terrain.width", "positive"),
    ({"type": "step", "width": -2}, "terrain.width", "positive"),
    ({"type": "step", "direction": [0, 0]}, "terrain.direction", "non-zero"),
    ({"type": "step", "z1": math.nan}, "terrain.z1", "finite"),
    ({"type": "sinusoid", "wavelength": 0}, "terrain.wavelength", "positive"),
    ({"type": "sinusoid", "phase": [1, 2]}, "terrain.phase", "number"),
    ({"type": "flat", "z0": None}, "terrain.z0", "number"),
    ({"type": "sum", "terms": []}, "terrain.terms", "empty"),
    ({"type": "sum", "terms": GAUSS}, "terrain.terms", "list"),
    ({"type": "sum"}, "terrain.terms", "empty"),
    ({"type": "sum", "terms": [GAUSS, {**STEP, "width": 0}]}, "terrain.terms[1].width", "positive"),
    ({"type": "sum", "terms": [{"type": "nope"}]}, "terrain.terms[0].type", "unknown"),
    ({"type": "sum", "terms": ["gaussian"]}, "terrain.terms[0]", "mapping"),
    ({"type": "heightmap", "x_extent": [0, 1], "y_extent": [0, 1]}, "terrain.file", "exactly one"),
    ({**HM, "values": None, "file": "does/not/exist.npy"}, "terrain.file", "not found"),
    ({**HM, "values": None, "file": "map.png"}, "terrain.file", ".npy"),
    ({**HM, "values": None, "file": 42}, "terrain.file", "path"),
    ({**HM, "file": "x.npy"}, "terrain.file", "exactly one"),
    ({**HM, "values": [[1, 2], [3, 4]]}, "terrain.values", "at least 4"),
    ({**HM, "values": [1, 2, 3, 4, 5]}, "terrain.values", "2D"),
    (
        {**HM, "values": [[1, 2, 3, 4, 5]] * 4 + [[1, 2, math.nan, 4, 5]]},
        "terrain.values",
        "non-finite",
    ),
    ({**HM, "values": [["a"] * 5] * 5}, "terrain.values", "numbers"),
    ({**HM, "x_extent": None}, "terrain.x_extent", "required"),
    ({**HM, "x_extent": [1, 0]}, "terrain.x_extent", "increasing"),
    ({**HM, "y_extent": [0]}, "terrain.y_extent", "two"),
    ({**HM, "indexing": "yx"}, "terrain.indexing", "ij"),
    ({**HM, "scale": math.nan}, "terrain.scale", "finite"),
]


@pytest.mark.parametrize(("spec", "field", "text"), BAD, ids=[b[1] + ":" + b[2] for b in BAD])
def test_bad_spec_names_the_field(spec, field, text):
    with pytest.raises(SpecError) as info:
        terrain_from_spec(spec)
    err = info.value
    assert err.path == field
    assert str(err).startswith(field + ":")
    assert text in str(err)


def test_unknown_key_lists_valid_keys():
    with pytest.raises(SpecError) as info:
        terrain_from_spec({"type": "gaussian", "centre": [0, 0]})
    assert info.value.path == "terrain.centre"
    assert set(info.value.valid) == {"type", "center", "amplitude", "sigma"}


def test_unknown_type_lists_valid_types():
    with pytest.raises(SpecError) as info:
        terrain_from_spec({"type": "Gaussian"})
    assert info.value.valid == sorted(["flat", "gaussian", "step", "sinusoid", "sum", "heightmap",
                                       "random_bumps"])
    assert info.value.value == "Gaussian"


def test_spec_must_be_a_mapping():
    with pytest.raises(SpecError) as info:
        terrain_from_spec(["gaussian"])
    assert info.value.path == "terrain"


def test_error_paths_follow_the_caller_prefix():
    with pytest.raises(SpecError) as info:
        terrain_from_spec({"type": "gaussian", "sigma": [1, -1]}, path="experiment.terrain")
    assert info.value.path == "experiment.terrain.sigma[1]"


def test_constructors_validate_too():
    with pytest.raises(SpecError) as info:
        GaussianTerrain(sigma=0.0)
    assert info.value.path == "terrain.sigma"


def test_defaults_and_scalar_sigma():
    assert terrain_from_spec(None) == FlatTerrain()
    assert terrain_from_spec({}) == FlatTerrain()
    g = terrain_from_spec({"type": "gaussian", "sigma": 2})
    assert g.sigma == (2.0, 2.0)
    assert terrain_from_spec({"type": "gaussian", "sigma": np.array([1.0, 3.0])}).sigma == (1, 3)
    assert terrain_from_spec({"type": "step", "direction": [0, 5]}).direction == (0.0, 1.0)


def test_heightmap_relative_file_resolves_against_base_dir(tmp_path):
    np.save(tmp_path / "m.npy", np.zeros((4, 6)))
    spec = {"type": "heightmap", "file": "m.npy", "x_extent": [0, 3], "y_extent": [0, 5]}
    with pytest.raises(SpecError) as info:
        terrain_from_spec(spec, base_dir=tmp_path / "elsewhere")
    assert info.value.path == "terrain.file"
    t = terrain_from_spec(spec, base_dir=tmp_path)
    assert t.grid.shape == (4, 6)


def test_heightmap_unreadable_file(tmp_path):
    (tmp_path / "bad.csv").write_text("1,2,x\n")
    spec = {**heightmap_spec(), "values": None, "file": str(tmp_path / "bad.csv")}
    with pytest.raises(SpecError) as info:
        terrain_from_spec(spec)
    assert info.value.path == "terrain.file"

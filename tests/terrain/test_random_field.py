"""The seeded random bump field (random_bumps): reproducible, one structure for every
seed, the sum of the Gaussian bumps it draws, levelled to flat ground."""

from __future__ import annotations

import numpy as np
import pytest

from dde.errors import SpecError
from dde.terrain import GaussianTerrain, terrain_from_spec

SPEC = {"type": "random_bumps", "count": 5, "x": [0.0, 10.0], "y": [-2.0, 2.0],
        "amplitude": [0.05, 0.2], "sigma": [0.8, 1.5]}


def test_a_seed_is_one_field_and_another_seed_another_with_the_same_structure():
    a, b, c = (terrain_from_spec({**SPEC, "seed": s}) for s in (1, 1, 2))
    assert np.array_equal(a.bumps, b.bumps) and not np.array_equal(a.bumps, c.bumps)
    assert a.structure() == c.structure() == {"type": "random_bumps", "count": 5}
    assert list(a.parameters()) == list(c.parameters())  # same symbolic inputs
    assert terrain_from_spec(a.to_spec()) == a
    # the draws lie in the stated ranges
    lo, hi = np.array([0, -2, 0.05, 0.8, 0.8]), np.array([10, 2, 0.2, 1.5, 1.5])
    assert np.all((a.bumps >= lo) & (a.bumps <= hi))


def test_height_is_the_sum_of_its_drawn_gaussian_bumps_and_levels_to_zero():
    t = terrain_from_spec({**SPEC, "seed": 7})
    x, y = np.linspace(-1, 11, 13), np.linspace(-2, 2, 13)
    expected = sum(GaussianTerrain(center=(b[0], b[1]), amplitude=b[2], sigma=(b[3], b[4]))
                   .height(x, y) for b in t.bumps)
    np.testing.assert_allclose(t.height(x, y), expected, rtol=0, atol=1e-15)
    level = t.level_parameters()
    assert np.all(t.height(x, y, level) == 0.0)
    assert set(level) == set(t.parameters())


@pytest.mark.parametrize("change, field", [({"seed": -1}, "terrain.seed"),
                                           ({"count": 0}, "terrain.count"),
                                           ({"sigma": [0.0, 1.0]}, "terrain.sigma"),
                                           ({"x": [3.0, 1.0]}, "terrain.x")])
def test_bad_fields_are_named(change, field):
    with pytest.raises(SpecError) as info:
        terrain_from_spec({**SPEC, **change})
    assert info.value.path.startswith(field)

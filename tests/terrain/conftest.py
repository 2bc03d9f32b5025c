"""Fixtures for the terrain tests."""

from __future__ import annotations

import pytest

from dde.terrain import terrain_from_spec

from .cases import SAMPLE_SPECS


@pytest.fixture(params=sorted(SAMPLE_SPECS))
def sample(request):
    """(name, terrain) for every terrain type."""
    return request.param, terrain_from_spec(SAMPLE_SPECS[request.param])

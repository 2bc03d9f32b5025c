"""Fixtures of the optimization tests."""

from __future__ import annotations

import pytest

from tests.optimize.point_masses import point_mass_model


@pytest.fixture
def double_integrator():
    """The point-mass double integrator, registered for the test (model
    ``double_integrator``)."""
    with point_mass_model("double_integrator"):
        yield

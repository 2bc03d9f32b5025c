"""Rolling disk (2.25–2.28, corrected constraint): exact circle at constant rates."""

import numpy as np
import pytest

from tests.helpers import run, spec


@pytest.mark.parametrize("method", ["lambda_dot", "baumgarte", "differentiated"])
def test_constant_spin_and_turn_follow_exact_circle(method):
    omega, spin, r = 0.4, 2.0, 1.0
    form = {"method": method}
    tr = run(spec("rolling_disk", 30.0, 0.01, formulation=form,
                  initial={"qdot": {"theta": omega, "phi": spin, "x": r * spin}},
                  solver={"rtol": 1e-10, "atol": 1e-12}))[0]
    x, y, th = tr.column("x"), tr.column("y"), tr.column("theta")
    R = r * spin / omega
    # start at the origin heading +x, turning left: centre (0, R)
    np.testing.assert_allclose(np.hypot(x, y - R), R, atol=1e-6)
    np.testing.assert_allclose(th, omega * tr.t, atol=1e-8)
    assert np.max(np.abs(tr.residuals_nonholonomic)) < 1e-6


def test_printed_constraint_would_roll_sideways():
    """Erratum 2.28: with the corrected constraint the velocity is along the heading."""
    init = {"q": {"theta": 0.7}, "qdot": {"phi": 1.0}}
    tr = run(spec("rolling_disk", 2.0, 0.01, initial=init))[0]
    th = tr.column("theta")[-1]
    v = np.array([tr.column("x_dot")[-1], tr.column("y_dot")[-1]])
    np.testing.assert_allclose(v / np.linalg.norm(v), [np.cos(th), np.sin(th)], atol=1e-8)


def test_consistent_initialization_projects_velocities():
    tr = run(spec("rolling_disk", 0.1, 0.01, initial={"qdot": {"x": 1.0, "y": 0.5, "phi": 0.0}}))[0]
    assert np.max(np.abs(tr.residuals_nonholonomic[0])) < 1e-12

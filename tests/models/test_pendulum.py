"""Pendulum model (2.22–2.24): rest state and the constraint force."""

import numpy as np

from tests.helpers import run, spec


def test_hanging_pendulum_stays_at_rest_with_tension_mg():
    tr = run(spec("pendulum", 5.0, 0.1, initial={"q": {"x": 0.0, "y": -1.0}},
                  formulation={"method": "baumgarte"}))[0]
    np.testing.assert_allclose(tr.column("y"), -1.0, atol=1e-10)
    # constraint force λ ∂H/∂y = λ (2y) balances the weight m g (upward)
    lam = tr.multipliers[:, 0]
    np.testing.assert_allclose(lam * 2 * -1.0, 9.81, rtol=1e-9)


def test_initial_position_is_projected_onto_the_rod():
    tr = run(spec("pendulum", 0.1, 0.01, initial={"q": {"x": 0.5, "y": -0.5}}))[0]
    x0, y0 = tr.state[0, 0], tr.state[0, 1]
    assert abs(x0**2 + y0**2 - 1.0) < 1e-12
    assert np.isclose(x0, -y0)  # least-norm projection keeps the direction

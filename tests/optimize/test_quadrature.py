"""Simpson's rule of the replay's integrals (dde.optimize.quadrature): scipy's rule to
round-off on irregular nodes of either parity, exact for quadratics."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import simpson as scipy_simpson

from dde.optimize.quadrature import simpson


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6, 9, 10, 41, 56])
def test_agrees_with_scipy_on_irregular_nodes(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        x = np.cumsum(rng.uniform(0.05, 1.0, n))
        y = rng.standard_normal(n)
        ref = scipy_simpson(y, x=x)
        assert simpson(y, x) == pytest.approx(ref, rel=1e-14, abs=1e-14 * np.abs(y).sum())


@pytest.mark.parametrize("n", [3, 4, 7, 8])
def test_exact_for_a_parabola_on_any_nodes(n):
    x = np.cumsum(np.random.default_rng(7).uniform(0.1, 2.0, n))
    a, b = x[0], x[-1]
    exact = (b - a) + (b ** 2 - a ** 2) - 0.7 / 3 * (b ** 3 - a ** 3)
    assert simpson(1 + 2 * x - 0.7 * x ** 2, x) == pytest.approx(exact, rel=1e-13)


def test_two_nodes_are_the_trapezoid_and_one_is_nothing():
    assert simpson([1.0, 3.0], [0.0, 2.0]) == 4.0
    assert simpson([5.0], [1.0]) == 0.0


def test_a_dde_optimize_replay_does_not_import_scipy_integrate():
    """The reason the rule is here: the replay's integrals need nothing from scipy."""
    import subprocess
    import sys

    code = ("import sys\nimport dde.optimize.replay\n"
            "print(sorted(m for m in ('scipy.integrate', 'scipy.special') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]", out.stdout

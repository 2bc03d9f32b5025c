"""Integrators (pipeline/simulate/integrators.py): chunks of any length."""

from __future__ import annotations

import numpy as np

from dde.run.assemble import build
from dde.simulate import simulate


def _gear_pendulum(t_end: float) -> dict:
    """The pendulum in the gear formulation (an implicit DAE: scikit-sundae's IDA)."""
    return {"name": "gear", "model": {"name": "pendulum"}, "formulation": {"method": "gear"},
            "initial": {"q": {"x": 0.29552020666133955, "y": -0.955336489125606}},
            "controller": {"type": "constant", "inputs": {"tau_x": 0.05}},
            "horizon": {"t_end": t_end, "dt": 0.05},
            "solver": {"method": "idas", "rtol": 1e-8, "atol": 1e-10}}


def test_ida_chunks_of_a_single_interval_are_integrated():
    """0.3 s = 6 output intervals in 8 chunks: chunks of one interval, which
    scikit-sundae once read as "save every step" and failed ("Reached specified
    tstop"). The samples agree with a longer run's at the same times (to the
    integrator's tolerance; the pendulum stays on its circle)."""
    short = simulate(build(_gear_pendulum(0.3)).experiment)
    long = simulate(build(_gear_pendulum(1.0)).experiment)
    assert short.complete and len(short.t) == 7
    np.testing.assert_allclose(short.t, long.t[:7], atol=1e-12)
    np.testing.assert_allclose(short.state[:, :4], long.state[:7, :4], atol=1e-6)
    x, y = short.column("x"), short.column("y")
    np.testing.assert_allclose(np.hypot(x, y), 1.0, atol=1e-6)

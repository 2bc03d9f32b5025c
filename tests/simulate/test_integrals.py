"""Integral metrics as quadratures carried by the integrator (issue 30 item 3): efforts
∫ u² dt and tracking integrals ∫ (x − x_d)² dt integrated by CVODES outside its error
test, so the states are those of the run without them, bit for bit, on both tiers."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from dde.io.summary import summary_row
from dde.run.assemble import build
from dde.simulate import simulate
from tests.helpers import spec, wheel_pd_controller

WHEEL = spec("flexible_wheel_2d", t_end=2.0, dt=0.05, controller=wheel_pd_controller(),
             solver={"compile": "never"})


def _without_integrands(exp):
    """The same experiment on a copy of its closed loop with no integral metrics."""
    import dataclasses

    loop = copy.copy(exp.loop)
    loop.integrands, loop._cache = {}, {}
    return dataclasses.replace(exp, loop=loop)


@pytest.mark.parametrize("compile_mode", ["never", "always"])
def test_quadratures_leave_the_states_bit_identical(compile_mode, request):
    from dde.simulate.compiled import compiler_available

    if compile_mode == "always":
        request.getfixturevalue("compiling")
    if compile_mode == "always" and not compiler_available():
        pytest.skip("no gcc")
    raw = copy.deepcopy(WHEEL)
    raw["solver"]["compile"] = compile_mode
    exp = build(raw).experiment
    with_q = simulate(exp)
    without = simulate(_without_integrands(exp))
    assert "integrals" in with_q.stats and "integrals" not in without.stats
    assert np.array_equal(with_q.state, without.state)
    assert with_q.stats["nsteps"] == without.stats["nsteps"]


def test_the_effort_is_the_integral_not_a_sum_on_the_output_grid():
    """On a coarse output grid the trapezoid sum is off; the quadrature equals a fine
    grid's integral."""
    exp = build(WHEEL).experiment
    coarse = simulate(exp)
    fine_raw = copy.deepcopy(WHEEL)
    fine_raw["horizon"]["dt"] = 0.0005
    fine = simulate(build(fine_raw).experiment)
    exact = np.trapezoid(fine.inputs[:, 0] ** 2, fine.t)
    q = coarse.quadrature("effort_tau_theta")
    assert q == pytest.approx(exact, rel=1e-5)
    trap = np.trapezoid(coarse.inputs[:, 0] ** 2, coarse.t)
    assert abs(trap - exact) > 10 * abs(q - exact)
    row = summary_row("w", coarse, "h")
    assert row["effort_tau_theta"] == q
    err = fine.column("theta") - fine.reference["theta_desired"]
    rms = np.sqrt(np.trapezoid(err**2, fine.t) / fine.t[-1])
    assert row["rms_err_theta"] == pytest.approx(rms, rel=1e-4)


def test_a_run_without_quadratures_falls_back_to_the_trapezoid_rule():
    raw = copy.deepcopy(WHEEL)
    raw["solver"] = {"method": "rk45"}
    traj = simulate(build(raw).experiment)
    assert traj.quadrature("effort_tau_theta") is None
    assert traj.integral("effort_tau_theta", traj.inputs[:, 0] ** 2) == pytest.approx(
        np.trapezoid(traj.inputs[:, 0] ** 2, traj.t))

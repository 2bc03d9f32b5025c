"""simulate(): output grid and disturbance times (pipeline/simulate/run.py, experiment.py)."""

from __future__ import annotations

import numpy as np
import pytest

from dde.run.assemble import build
from dde.simulate import simulate
from dde.simulate.run import _segments


def _disk(t_end: float = 0.6, dt: float = 0.01, disturbances=()) -> dict:
    return {"name": "dist", "model": {"name": "rolling_disk"},
            "formulation": {"method": "baumgarte", "gamma": 5.0},
            "initial": {"qdot": {"x": 1.0, "theta": 0.4, "phi": 1.0}},
            "disturbances": [{"t": t, "state": "theta_dot", "impulse": 1.0}
                             for t in disturbances],
            "horizon": {"t_end": t_end, "dt": dt}}


def _jumps(traj) -> np.ndarray:
    """Times at which theta_dot jumps by about the impulse (1.0) between two samples."""
    d = np.diff(traj.column("theta_dot"))
    return traj.t[1:][np.abs(d - 1.0) < 1e-3]


@pytest.mark.parametrize("t", [0.35, 0.350001, 0.350004, 0.123456789, 0.6])
def test_every_disturbance_is_applied_once_at_its_time(t):
    traj = simulate(build(_disk(disturbances=[t])).experiment)
    assert traj.complete
    assert _jumps(traj).tolist() == [t]  # exactly once, at exactly its time


def test_a_disturbance_at_t0_acts_on_the_initial_state():
    base = simulate(build(_disk()).experiment)
    hit = simulate(build(_disk(disturbances=[0.0])).experiment)
    assert hit.column("theta_dot")[0] == pytest.approx(base.column("theta_dot")[0] + 1.0)
    assert hit.t[0] == 0.0 and len(hit.t) == len(base.t)


def test_two_close_disturbances_both_count():
    traj = simulate(build(_disk(disturbances=[0.2, 0.2 + 3e-7])).experiment)
    assert traj.column("theta_dot")[-1] == pytest.approx(
        simulate(build(_disk()).experiment).column("theta_dot")[-1] + 2.0, abs=1e-6)


def test_a_long_horizon_disturbance_on_the_grid_is_not_lost():
    # 33333.34 is 7e-12 away from its grid time 1666667 * 0.02
    pieces = _segments(np.linspace(0.0, 50000.0, 2_500_001), [33333.34])
    ends = [(float(g[-1]), cut) for g, cut in pieces if cut is not None]
    assert ends == [(33333.34, 33333.34)]


@pytest.mark.parametrize(("t_end", "dt"), [(1.0, 0.15), (8.0, 0.01), (0.6, 0.25), (2.0, 0.3)])
def test_the_output_grid_ends_at_t_end_and_never_passes_it(t_end, dt):
    grid = build(_disk(t_end=t_end, dt=dt)).experiment.grid()
    assert grid[0] == 0.0 and grid[-1] == t_end and np.all(np.diff(grid) > 0)
    assert np.all(np.diff(grid)[:-1] == pytest.approx(dt))


def _coasting_wheel(dt: float) -> dict:
    """The 2D wheel rolling freely at 2 m/s onto a steep bump, Baumgarte γ = 1: the
    nonholonomic residual rises past 0.01 on the bump and decays afterwards."""
    r0 = 1.0 - 9.81 / 100.0
    return {"name": "coast", "model": {"name": "flexible_wheel_2d"},
            "terrain": {"type": "gaussian", "center": [60.0, 0.0], "amplitude": 0.2,
                        "sigma": [0.4, 0.4]},
            "formulation": {"method": "baumgarte", "gamma": 1.0},
            "initial": {"q": {"r": r0}, "qdot": {"x": 2.0, "theta": 2.0 / r0}},
            "horizon": {"t_end": 40.0, "dt": dt}}


def test_the_residual_limit_holds_between_coarse_output_samples():
    fine = simulate(build(_coasting_wheel(0.01)).experiment)
    coarse = simulate(build(_coasting_wheel(5.0)).experiment)
    assert not fine.complete and not coarse.complete
    assert coarse.failure["residual"] == "nonholonomic[0]"
    # caught within one monitor step (1 / (4 γ) = 0.25 s) of the fine-grid stop
    assert abs(coarse.failure["t"] - fine.failure["t"]) <= 0.25
    assert coarse.t[-1] == coarse.failure["t"]  # the offending sample is kept, last
    assert set(coarse.t[:-1]) <= set(np.arange(0.0, 40.0 + 1e-9, 5.0))  # outputs only


def test_monitor_samples_are_not_outputs():
    spec = _coasting_wheel(5.0)
    spec["solver"] = {"max_residual": 10.0}
    traj = simulate(build(spec).experiment)
    assert traj.complete and traj.t.tolist() == [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0,
                                                 40.0]


def test_a_non_finite_output_with_a_finite_state_stops_the_run_before_it(monkeypatch):
    """The state is checked as it is integrated; outputs that overflow on their own
    (E = m g y at m = 1.8e308 kg: test_numerics.py::test_bug_fuzz_infinite_energy_*)
    end the run at the first such sample: a failure naming them, the samples before it
    kept unchanged (an energy of inf from sample 3 on, injected here)."""
    import dde.simulate.run as run_mod

    clean = simulate(build(_disk()).experiment)
    real = run_mod.evaluate_outputs

    def overflowing(exp, t, X, p):
        traj = real(exp, t, X, p)
        traj.energy[3:] = np.inf
        return traj

    monkeypatch.setattr(run_mod, "evaluate_outputs", overflowing)
    traj = simulate(build(_disk()).experiment)
    assert clean.complete and clean.first_non_finite() is None
    assert not traj.complete and traj.failure["stage"] == "outputs"
    assert traj.failure["t"] == clean.t[3] and traj.failure["non_finite"] == {"energy": np.inf}
    assert "non-finite output at t = 0.03 (energy)" in traj.failure["message"]
    assert "then" not in traj.failure  # the integrator itself succeeded
    np.testing.assert_array_equal(traj.t, clean.t[:3])
    np.testing.assert_array_equal(traj.state, clean.state[:3])  # bit-identical before it
    assert traj.first_non_finite() is None

"""The step budget (issue 34): sized from the run, and a diagnosis that tells a run that
advanced steadily (it only needs a larger budget, and is told how large) from one that
is stuck (stiff or discontinuous). docs/reliability.md, "Step budget"."""

from __future__ import annotations

import glob
import math
from types import SimpleNamespace

import pytest

from dde.run.assemble import build, resolve
from dde.simulate import simulate
from dde.simulate.integrators import SolverOptions, StepPace, step_budget_diagnosis
from dde.simulate.run import CHUNK_SAMPLES
from dde.spec import load_spec
from dde.spec.limits import STEPS_FLOOR, STEPS_PER_SAMPLE, LimitsSection, step_budget

# the quick-start pendulum of issue 34: released horizontally, rtol 1e-10
QUICK = {"name": "quick-pendulum", "model": {"name": "pendulum"},
         "initial": {"q": {"x": 1.0, "y": 0.0}},
         "horizon": {"t_end": 20.0, "dt": 0.01},
         "solver": {"method": "cvodes_bdf", "rtol": 1e-10, "atol": 1e-12}}


def _horizon(t_end, dt):
    return SimpleNamespace(t_end=t_end, dt=dt)


def test_the_budget_is_sized_from_the_run_unless_the_spec_sets_it():
    limits = LimitsSection()
    assert limits.steps is None
    assert step_budget(limits, _horizon(5.0, 0.005)) == STEPS_FLOOR  # a thesis run
    assert step_budget(limits, _horizon(1000.0, 0.01)) == STEPS_PER_SAMPLE * 1e5
    assert step_budget(limits, _horizon(20000.0, 0.01)) == STEPS_PER_SAMPLE * 2e6
    assert step_budget(LimitsSection(steps=300), _horizon(1000.0, 0.01)) == 300
    assert step_budget(LimitsSection(steps=1e300), _horizon(1.0, 0.1)) == 2**62


def _pace(t_end: float, steps: list[float], fails: int | None = None) -> StepPace:
    pace = StepPace(t_end)
    t = 0.0
    for h in steps:
        t += h
        pace.step(t, fails)
    return pace


def test_a_steady_run_is_told_how_many_steps_the_horizon_needs():
    """The issue's example: 237954 steps of 2.63 ms to t = 625 s of 1000 s."""
    h = 625.0 / 237954
    pace = _pace(1000.0, [h] * 237954)
    why, extra = step_budget_diagnosis(SolverOptions("cvodes_bdf"), 237954, pace.t, None,
                                       pace=pace, fastest=5.0)
    assert extra["diagnosis"] == "steady"
    assert "advanced steadily at 0.00263 s per step to t = 625 s of 1000 s" in why
    assert "needs about 3.8e5 steps: raise limits.steps to 4e5" in why
    assert "stiff" not in why and extra["suggested_limit"] == 4e5


@pytest.mark.parametrize("method", ["rk45", "cvodes_bdf"])
def test_collapsing_steps_are_stuck(method):
    pace = _pace(10.0, [1e-2] * 900 + [1e-7] * 2000)
    why, extra = step_budget_diagnosis(SolverOptions(method), 2900, pace.t, None, pace=pace)
    assert extra["diagnosis"] == "stuck" and "collapsed" in why
    assert "stiff or discontinuous" in why and "limits.steps" in why
    assert ("explicit" in why) == (method == "rk45")


def test_an_error_test_failure_streak_is_stuck():
    pace = _pace(10.0, [1e-3] * 2000, fails=2)
    why, extra = step_budget_diagnosis(SolverOptions("rk45"), 2000, pace.t, None, pace=pace)
    assert extra["diagnosis"] == "stuck" and "error-test failures" in why


def test_steps_as_short_as_the_fastest_mode_are_stuck():
    """Steadily tiny steps (a stiff system under an explicit method): steady in pace,
    but the mode at |lambda| = 1e6/s, not the motion, sets them."""
    pace = _pace(5.0, [2e-6] * 1000)
    why, extra = step_budget_diagnosis(SolverOptions("rk45"), 1000, pace.t, None, pace=pace,
                                       fastest=1e6)
    assert extra["diagnosis"] == "stuck" and "fastest linearized mode" in why
    assert "cvodes_bdf" in why


def test_a_steady_run_over_its_budget_completes_with_the_budget_it_is_told():
    """End to end: the quick-start pendulum with a budget of 2000 steps stops steady,
    and the budget its diagnosis names integrates the whole horizon."""
    raw = {**QUICK, "limits": {"steps": 2000}}
    traj = simulate(build(raw).experiment)
    assert not traj.complete
    failure = traj.failure
    assert failure["diagnosis"] == "steady", failure["message"]
    assert "advanced steadily" in failure["message"]
    told = failure["suggested_limit"]
    done = simulate(build({**QUICK, "limits": {"steps": told}}).experiment)
    assert done.complete and done.stats["nsteps"] <= told


def test_the_default_budget_covers_a_long_steady_run():
    """The issue's failing case (t_end 1000, default limits) by its numbers: 100 s take
    under 4e4 steps, the default budget of 1000 s is 1e7 (the run itself: make bench)."""
    traj = simulate(build({**QUICK, "horizon": {"t_end": 100.0, "dt": 0.01}}).experiment)
    assert traj.complete
    assert 10 * traj.stats["nsteps"] * 10 < step_budget(LimitsSection(),
                                                         _horizon(1000.0, 0.01))


def test_no_thesis_run_is_chunked_by_the_memory_cap():
    """CHUNK_SAMPLES bounds a chunk's samples (outputs and residual checks) of a long run;
    every thesis experiment has fewer in all, so its chunks (and bits) are unchanged."""
    paths = sorted(p for p in glob.glob("experiments/**/*.yaml", recursive=True)
                   if "/_" not in p and "/sweeps/" not in p and "optimal" not in p)
    assert len(paths) > 50
    for path in paths:
        b = resolve(load_spec(path))
        s, gains = b.spec, b.resolved["formulation"]
        rate = max([v for k, v in gains.items() if k != "method" and v > 0] or [0.0])
        monitor = 1 / (4 * rate) if rate else 0.0
        per = math.ceil(s.horizon.dt / monitor) if 0 < monitor < s.horizon.dt else 1
        assert s.horizon.t_end / s.horizon.dt * per < CHUNK_SAMPLES, path


def test_a_stuck_run_ends_after_a_tenth_of_its_budget():
    """The 2D wheel with k = 1e12 under rk45 (steps of ~1.4e-6 s, set by its 7e5/s mode):
    at that pace 5 s need ~3.6e6 steps, so with a budget of 20000 it ends after 2000,
    stuck, instead of spending the rest."""
    raw = {"name": "stiff", "model": {"name": "flexible_wheel_2d", "params": {"k": 1e12}},
           "terrain": {"type": "flat"}, "initial": {"q": {"x": 0.0, "theta": 0.0}},
           "horizon": {"t_end": 5.0, "dt": 0.005}, "solver": {"method": "rk45"},
           "limits": {"steps": 20000}}
    traj = simulate(build(raw).experiment)
    failure = traj.failure
    assert not traj.complete and failure["diagnosis"] == "stuck"
    assert failure["ended_early"] and failure["steps"] == 2000
    assert "step budget would not reach the end: 2000 of limits.steps = 20000" in \
        failure["message"]
    assert "fastest linearized mode" in failure["message"]
    assert "cvodes_bdf" in failure["message"]

"""Feedback laws: the step cap a scheduled set-point imposes on the integrator."""

from __future__ import annotations

import pytest

from dde.run.assemble import build


def _wheel(desired: dict, max_step: float = 0.0) -> dict:
    return {"name": "cap", "model": {"name": "flexible_wheel_2d"}, "terrain": {"type": "flat"},
            "formulation": {"method": "baumgarte", "gamma": 1.0},
            "controller": {"type": "pd", "laws": {"tau_theta": {
                "coordinate": "theta", "kp": 100.0, "kd": 20.0, "desired": desired}}},
            "horizon": {"t_end": 2.0, "dt": 0.1}, "solver": {"max_step": max_step}}


SCHEDULE = {"type": "schedule", "times": [1.0, 1.5], "values": [1.0, 0.0], "transition": 0.2}


def test_a_schedule_caps_the_step_at_half_its_transition():
    assert build(_wheel(SCHEDULE)).experiment.solver.max_step == pytest.approx(0.1)


def test_the_tighter_of_spec_and_law_wins():
    assert build(_wheel(SCHEDULE, max_step=0.05)).experiment.solver.max_step == 0.05
    assert build(_wheel(SCHEDULE, max_step=0.5)).experiment.solver.max_step == pytest.approx(0.1)


def test_smooth_laws_leave_the_step_free():
    ramp = {"type": "ramp", "slope": 0.5}
    assert build(_wheel(ramp)).experiment.solver.max_step == 0.0
    assert build(_wheel(ramp, max_step=0.3)).experiment.solver.max_step == 0.3

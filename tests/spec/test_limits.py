"""Resource budgets computed from the spec alone (dde.spec.limits)."""

from __future__ import annotations

import math

import pytest

from dde.errors import SpecError
from dde.run.assemble import resolve
from dde.spec.limits import monitor_samples

WHEEL = {"name": "budget", "model": {"name": "flexible_wheel_2d", "params": {
    "m": 1.0, "r0": 1.0, "k": 100.0, "g": 9.81, "mu": 10.0}},
    "horizon": {"t_end": 0.05, "dt": 0.005}}


def test_monitor_samples_follow_the_largest_gain():
    assert monitor_samples(1.0, 0.01, 0.0) == pytest.approx(101.0)
    assert monitor_samples(1.0, 0.01, 5.0) == pytest.approx(101.0)  # outputs are denser
    assert monitor_samples(1.0, 0.01, 1000.0) == pytest.approx(4001.0)  # 1/(4 rate) apart


def test_a_gain_near_the_float_maximum_is_over_budget_not_a_division_by_zero():
    """Found by the fuzzer: 4 * 1e308 overflows to inf and 1/inf spacing was 0."""
    assert math.isinf(monitor_samples(0.05, 0.005, 1e308))
    raw = {**WHEEL, "formulation": {"method": "lambda_dot", "gamma": 1e308}}
    with pytest.raises(SpecError, match="formulation.gamma.*limits.monitor_samples"):
        resolve(raw)

"""``dde.figures.base.input_effort``: the tables' ∫ u² dt is the run's own quadrature
(summary ``effort_<input>``), up to a time before the run's end less the tail."""

from __future__ import annotations

import numpy as np
import pytest

from dde.figures.base import input_effort
from dde.io.summary import write_csv


class _Trajectory:
    def __init__(self, t, u):
        self.t, self._u = t, u

    def column(self, name):
        assert name == "u"
        return self._u


def _run(tmp_path, quad):
    folder = tmp_path / "run"
    folder.mkdir()
    write_csv(folder / "summary.csv", [{"name": "run", "effort_u": quad}])
    return folder


def test_the_whole_run_is_the_quadrature_not_the_grid_sum(tmp_path):
    # u jumps at t = 1 (an optimum's mesh point): the grid sum smears the jump over a step
    t = np.linspace(0.0, 2.0, 5)
    u = np.where(t < 1.0, 0.0, 1.0)
    _run(tmp_path, 1.0)  # the exact ∫ u² dt = 1
    assert np.trapezoid(u**2, t) == pytest.approx(1.25)  # 25 % high on this grid
    assert input_effort(tmp_path, "run", _Trajectory(t, u), "u") == 1.0


def test_up_to_a_time_is_the_quadrature_less_the_tail(tmp_path):
    t = np.linspace(0.0, 2.0, 2001)
    _run(tmp_path, 8.0 / 3.0)  # ∫_0^2 t² dt
    got = input_effort(tmp_path, "run", _Trajectory(t, t.copy()), "u", t_end=1.2345)
    assert got == pytest.approx(1.2345**3 / 3.0, rel=1e-6)


def test_without_a_quadrature_the_trapezoid_up_to_the_time(tmp_path):
    t = np.linspace(0.0, 2.0, 2001)
    (tmp_path / "run").mkdir()
    got = input_effort(tmp_path, "run", _Trajectory(t, t.copy()), "u", t_end=1.0)
    assert got == pytest.approx(1.0 / 3.0, rel=1e-6)

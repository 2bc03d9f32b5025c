"""``optimize.window`` (pipeline/optimize/problem.py) and the ``table`` controller's
``outside: base``: an optimization over part of the horizon, replayed over all of it.

Oracle: a double integrator (m = 1) coasting at 1 m/s from x = 0 (no force: the
``constant`` base law). Over the window [1, 3] s the minimum-effort force brings it to
rest at x = 1.5 m: from (x, v) = (1, 1) at t = 1, τ = c0 + c1 (t − 1) with
c0 D²/2 + c1 D³/6 = X − x_a − v_a D and c0 D + c1 D²/2 = −v_a (D = 2 s), J = ∫τ² dt.
Outside the window the base law (no force) acts again: the replay coasts to x = 2 m at
t = 1 and rests at 1.5 m until T = 4 s. A table held at its first/last value (the
default ``outside: hold``) would push the mass before and after the window.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from dde.control.collocation import evaluate_table
from dde.controllers.table import read_table
from dde.errors import SpecError
from dde.io.hdf5 import read_trajectory
from dde.optimize.api import optimize as optimize_spec
from tests.optimize.point_masses import double_integrator_spec

T, START, END, X_END = 4.0, 1.0, 3.0, 1.5


def _spec(**optimize) -> dict:
    opt = {"scheme": "legendre", "degree": 3, "intervals": 6,
           "window": {"start": START, "end": END},
           "inputs": {"tau_x": {"shape": "polynomial", "degree": 1}},
           "objective": {"effort": {"tau_x": 1.0}}, "terminal": {"x": X_END, "x_dot": 0.0},
           "guess": "initial"}
    opt.update(optimize)
    opt = {k: v for k, v in opt.items() if v is not None}
    return double_integrator_spec("di-window", opt, t_end=T,
                                  initial={"q": {"x": 0.0}, "qdot": {"x": 1.0}})


def _analytic() -> tuple[float, float, float]:
    """(c0, c1, J) of the minimum-effort force over the window."""
    D, xa, va = END - START, START * 1.0, 1.0
    c0, c1 = np.linalg.solve([[D**2 / 2, D**3 / 6], [D, D**2 / 2]], [X_END - xa - va * D, -va])
    J = c0**2 * D + c0 * c1 * D**2 + c1**2 * D**3 / 3
    return float(c0), float(c1), float(J)


def test_window_optimum_is_the_analytic_one_and_the_replay_keeps_it(double_integrator,
                                                                     tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = optimize_spec(_spec(), out=tmp_path / "w")
    c0, c1, J = _analytic()
    assert res.info["success"]
    assert res.info["objective"] == pytest.approx(J, abs=1e-8)
    assert (res.info["window_start"], res.info["window_end"]) == (START, END)
    breaks, coef = read_table(tmp_path / "w" / "inputs.csv")
    assert breaks[0] == pytest.approx(START) and breaks[-1] == pytest.approx(END)
    t = np.linspace(START, END, 101)
    assert np.max(np.abs(evaluate_table(breaks, coef["tau_x"], t) - (c0 + c1 * (t - START)))) \
        < 1e-8
    replay = yaml.safe_load((tmp_path / "w" / "replay.yaml").read_text())
    assert replay["horizon"]["t_end"] == T and replay["controller"]["outside"] == "base"
    tr, _ = read_trajectory(tmp_path / "w" / "replay" / "trajectory.h5")
    x, v, f = tr.column("x"), tr.column("x_dot"), tr.column("tau_x")
    before, after = tr.t < START - 1e-9, tr.t > END + 1e-9
    assert np.max(np.abs(x[before] - tr.t[before])) < 1e-9  # coasting, no force
    assert np.all(f[before] == 0) and np.all(f[after] == 0)
    assert np.max(np.abs(x[after] - X_END)) < 1e-7 and np.max(np.abs(v[after])) < 1e-7
    assert res.info["replay_terminal_error_max"] < 1e-7
    assert res.info["replay_horizon_terminal_error_max"] < 1e-7
    assert res.info["replay_effort"] == pytest.approx(J, rel=1e-3)


def test_a_held_table_would_not_coast(double_integrator, tmp_path, monkeypatch):
    """The same table replayed with ``outside: hold``: the first force acts from t = 0 and
    the last one after the window; the mass misses the target (what ``base`` prevents)."""
    monkeypatch.chdir(tmp_path)
    optimize_spec(_spec(), out=tmp_path / "w")
    from dde.run.job import JobOptions, prepare, run_one

    replay = yaml.safe_load((tmp_path / "w" / "replay.yaml").read_text())
    replay["controller"]["outside"] = "hold"
    replay["name"] = "held"
    tr = run_one(prepare(replay, JobOptions(False, tmp_path / "w")), out=tmp_path / "held",
                 force=True).trajectory
    assert abs(tr.column("x")[-1] - X_END) > 0.1


def test_continuous_signals_join_the_base_law_at_the_window_ends(double_integrator, tmp_path,
                                                                 monkeypatch):
    """continuous: true: the force is 0 (the base law's) at both window ends; the optimum
    then costs more than the analytic one and converges to it as the mesh is refined."""
    monkeypatch.chdir(tmp_path)
    sig = {"tau_x": {"shape": "polynomial", "degree": 1, "continuous": True}}
    _, _, J = _analytic()
    costs = []
    for n in (4, 16):
        res = optimize_spec(_spec(inputs=sig, intervals=n), out=tmp_path / f"c{n}")
        breaks, coef = read_table(tmp_path / f"c{n}" / "inputs.csv")
        ends = evaluate_table(breaks, coef["tau_x"], [START, END - 1e-12])
        assert np.max(np.abs(ends)) < 1e-9
        assert res.info["replay_horizon_terminal_error_max"] < 1e-7
        costs.append(res.info["objective"])
    assert costs[0] > costs[1] > J
    assert costs[1] - J < 0.25 * (costs[0] - J)


def test_effort_on_a_set_point_decision(double_integrator, tmp_path, monkeypatch):
    """effort: {x_desired: w} is ∫ w x_d² dt of the decision (not of the force): the
    optimizer's objective is that integral of its own table, and the replay's recorded
    set-point gives the same number."""
    monkeypatch.chdir(tmp_path)
    spec = _spec(inputs={"x_desired": {"shape": "polynomial", "degree": 1,
                                       "continuous": True}},
                 objective={"effort": {"x_desired": 2.0}}, intervals=20, window=None,
                 terminal={"x": 1.0, "x_dot": 0.0})
    spec["initial"] = {"q": {"x": 0.0}}
    spec["horizon"]["t_end"] = 2.0
    spec["controller"] = {"type": "pd", "laws": {"tau_x": {"kp": 100.0, "kd": 20.0,
                                                           "feedforward": 0.0}}}
    res = optimize_spec(spec, out=tmp_path / "e")
    breaks, coef = read_table(tmp_path / "e" / "inputs.csv")
    t = np.linspace(0.0, 2.0, 20001)
    integral = 2.0 * np.trapezoid(evaluate_table(breaks, coef["x_desired"], t) ** 2, t)
    assert res.info["objective"] == pytest.approx(integral, rel=1e-6)
    assert res.info["replay_effort"] == pytest.approx(integral, rel=1e-3)
    # not the force's effort: ∫ τ² of the replay is another number
    tr, _ = read_trajectory(tmp_path / "e" / "replay" / "trajectory.h5")
    force = np.trapezoid(tr.column("tau_x") ** 2, tr.t)
    assert abs(force - integral / 2.0) > 0.1 * integral


@pytest.mark.parametrize(("window", "field"), [
    ({"start": 1.0, "end": 5.0}, "optimize.window.end"),
    ({"start": 3.0, "end": 2.0}, "optimize.window.end"),
    ({"start": 4.0}, "optimize.window.start"),
    ({"start": -1.0, "end": 2.0}, "optimize.window.start"),
])
def test_bad_windows_name_the_field(double_integrator, tmp_path, window, field):
    with pytest.raises(SpecError) as err:
        optimize_spec(_spec(window=window), out=tmp_path / "bad")
    assert err.value.path == field
    assert not (tmp_path / "bad").exists()


def test_a_window_needs_a_fixed_final_time(double_integrator, tmp_path):
    with pytest.raises(SpecError) as err:
        optimize_spec(_spec(objective={"time": 1.0},
                            final_time={"free": True, "lower": 1.0, "upper": 4.0}),
                      out=tmp_path / "bad")
    assert err.value.path == "optimize.window"

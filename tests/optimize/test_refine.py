"""Mesh refinement by the replay (optimize.refine), minimum time in one NLP with the
bisection as fallback, warm starts from another optimum (guess: {optimum: ...}) and the
replay's effort by quadrature per mesh interval, on point masses with known answers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dde.controllers.table import read_table
from dde.errors import SpecError
from dde.optimize.api import optimize as optimize_spec
from dde.optimize.refine import split_mesh, split_plan
from tests.optimize.point_masses import double_integrator_spec

T = 2.0
RINGING = {"type": "pd", "laws": {"tau_x": {"kp": 400.0, "kd": 4.0, "feedforward": 0.0}}}
SETPOINT = {"x_desired": {"shape": "polynomial", "degree": 1, "continuous": True}}


def _spec(controller: dict | None = None, **optimize) -> dict:
    opt = {"scheme": "radau", "degree": 3, "intervals": 4,
           "inputs": {"tau_x": {"shape": "polynomial", "degree": 1}},
           "objective": {"effort": {"tau_x": 1.0}}, "terminal": {"x": 1.0, "x_dot": 0.0},
           "guess": "initial"}
    opt.update(optimize)
    return double_integrator_spec("di-refine", opt, t_end=T,
                                  **({"controller": controller} if controller is not None else {}))


def test_split_plan_takes_the_largest_shares_first():
    contrib = np.array([[1e-6], [5e-3], [2e-4], [-2e-4]])
    plan = split_plan(contrib, 1e-3, 0.5)
    assert list(plan) == [1] and plan[1] >= 2  # the rest (4e-4) is within 0.5 · 1e-3
    assert list(split_plan(contrib, 1e-4, 0.5)) == [1, 2, 3]
    mesh, groups = split_mesh(np.linspace(0, 1, 5), {1: 3})
    assert np.allclose(mesh, [0, 0.25, 1 / 3, 5 / 12, 0.5, 0.75, 1.0])
    assert groups.tolist() == [0, 1, 1, 1, 2, 3]


def test_a_ringing_loop_is_refined_until_its_replay_meets_the_tolerance(
        double_integrator, tmp_path, monkeypatch):
    """x_desired of a lightly damped pd loop (ω = 20 rad/s, ζ = 0.1) on four 0.5 s
    intervals: the plain optimum's replay misses the rest state by more than 1 m/s. The
    refinement splits the intervals whose defects reach the targets, keeping the four
    set-point polynomials, until the replay ends within 1e-6: no terminal shift."""
    monkeypatch.chdir(tmp_path)
    base = _spec(RINGING, inputs=SETPOINT, objective={"effort": {"x_desired": 1.0}})
    plain = optimize_spec(base, out=tmp_path / "plain")
    assert plain.info["replay_terminal_error_max"] > 1.0
    res = optimize_spec({**base, "optimize": {**base["optimize"],
                                              "refine": {"tolerance": 1e-6, "rounds": 6}}},
                        out=tmp_path / "refined")
    rounds = res.info["refine"]
    assert rounds[0]["replay_miss_max"] == pytest.approx(
        plain.info["replay_terminal_error_max"], rel=1e-9)
    assert rounds[0]["predicted_miss"] and rounds[0]["split"]
    assert rounds[-1]["accepted"] and rounds[-1]["chosen"]
    assert res.info["replay_terminal_error_max"] <= 1e-6
    assert res.info["optimizer_terminal_error_max"] <= 1e-8  # the targets are the goal's
    assert res.info["intervals"] > 4 and "correction" not in res.info
    # still four set-point polynomials: the table's rows of one group are one line
    breaks, coef = read_table(tmp_path / "refined" / "inputs.csv")
    slope = coef["x_desired"][:, 1] / np.diff(breaks)
    assert len(np.unique(np.round(slope, 8))) <= 4


def test_minimum_time_is_one_nlp_from_the_fixed_time_optimum(double_integrator, tmp_path,
                                                             monkeypatch):
    """|τ| ≤ 1, x: 0 → 1 at rest: T* = 2 s (bang-bang); horizon 2.5 s is the fixed-T
    warm start, then T is a decision of one NLP."""
    monkeypatch.chdir(tmp_path)
    spec = _spec(intervals=10, inputs={"tau_x": {"shape": "constant", "lower": -1.0,
                                                 "upper": 1.0}},
                 objective={"time": 1.0}, final_time={"free": True, "lower": 0.5,
                                                      "upper": 5.0})
    spec["horizon"]["t_end"] = 2.5
    res = optimize_spec(spec, out=tmp_path / "t")
    search = res.info["search"]
    assert search["method"] == "direct" and search["warm_start"]["t_final"] == 2.5
    assert search["warm_start"]["success"] and search["direct"]["success"]
    assert "bisection" not in res.info
    assert res.info["t_final"] == pytest.approx(2.0, abs=1e-6)
    assert res.info["replay_terminal_error_max"] < 1e-6


def test_the_bisection_runs_only_when_the_free_time_nlp_fails(double_integrator, tmp_path,
                                                              monkeypatch):
    """T ≤ 1.5 s cannot move 1 m with |τ| ≤ 1 (T* = 2 s): the free-T NLP fails, and the
    bisection over fixed-T problems from the horizon's optimum (2.5 s) finds 2 s within
    its bracket; optimize.json says so."""
    monkeypatch.chdir(tmp_path)
    spec = _spec(intervals=10, inputs={"tau_x": {"shape": "constant", "lower": -1.0,
                                                 "upper": 1.0}},
                 objective={"time": 1.0, "effort": {"tau_x": 1e-3}},
                 final_time={"free": True, "lower": 0.5, "upper": 1.5, "tolerance": 0.05},
                 ipopt={"max_iter": 100})
    spec["horizon"]["t_end"] = 2.5
    res = optimize_spec(spec, out=tmp_path / "b")
    search = res.info["search"]
    assert search["method"] == "bisection" and search["fallback_from"] == "direct"
    assert not search["direct"]["success"]
    lo, hi = res.info["bisection_bracket"]
    assert lo < 2.0 <= hi + 1e-9 and hi - lo <= 0.05
    assert res.info["bisection"][0]["t_final"] == 2.5  # the warm start, not solved again
    assert json.loads((tmp_path / "b" / "optimize.json").read_text())["search"]["method"] \
        == "bisection"


def test_a_previous_optimum_is_the_guess_and_its_absence_is_said(double_integrator,
                                                                  tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    first = optimize_spec(_spec(), out=tmp_path / "first")
    again = optimize_spec(_spec(guess={"optimum": str(tmp_path / "first")}),
                          out=tmp_path / "again")
    assert again.info["guess"].startswith("optimum ")
    assert again.info["iterations"] <= first.info["iterations"]
    assert again.info["objective"] == pytest.approx(first.info["objective"], rel=1e-9)
    none = optimize_spec(_spec(guess={"optimum": str(tmp_path / "nowhere")}),
                         out=tmp_path / "none")
    assert none.info["guess"].startswith("controller (no optimum at")
    assert none.info["objective"] == pytest.approx(first.info["objective"], rel=1e-9)
    with pytest.raises(SpecError) as err:
        optimize_spec(_spec(guess={"optimum": ""}), out=tmp_path / "bad")
    assert err.value.path == "optimize.guess"


def test_the_replay_effort_is_integrated_interval_by_interval(double_integrator, tmp_path,
                                                              monkeypatch):
    """min ∫τ² rest to rest with a piecewise-constant force: τ jumps at every mesh point.
    The quadrature per mesh interval gives Σ c_k² h_k, the optimizer's objective, to
    1e-10; Simpson's rule on the output grid across the jumps is off by more than 1e-4."""
    from scipy.integrate import simpson

    from dde.run.api import load_result

    monkeypatch.chdir(tmp_path)
    res = optimize_spec(_spec(intervals=5, inputs={"tau_x": {"shape": "constant"}}),
                        out=tmp_path / "e")
    assert res.info["replay_effort_method"] == "Simpson per mesh interval"
    breaks, coef = read_table(tmp_path / "e" / "inputs.csv")
    exact = float(np.sum(coef["tau_x"][:, 0] ** 2 * np.diff(breaks)))
    assert res.info["objective"] == pytest.approx(exact, rel=1e-12)
    assert res.info["replay_effort"] == pytest.approx(exact, rel=1e-10)
    tr = load_result(tmp_path / "e" / "replay").trajectory()
    grid = simpson(tr.column("tau_x") ** 2, x=tr.t)
    assert abs(grid - exact) > 1e-4 * exact

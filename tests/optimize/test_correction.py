"""Terminal targets corrected by the replay (pipeline/optimize/correction.py): a
known bias is removed in one round, a ringing loop that the mesh cannot resolve reaches
its goal within Broyden's 2n rounds, and bad sections name the field."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from dde.control import collocation
from dde.errors import SpecError
from dde.optimize.api import optimize as optimize_spec
from dde.optimize.correction import ReplayCheck, correct_by_replay
from dde.optimize.problem import build_problem
from dde.optimize.solve import mesh_breaks
from dde.run.job import prepare
from tests.optimize.point_masses import double_integrator_spec

T = 2.0


def _spec(controller: dict | None = None, **optimize) -> dict:
    opt = {"scheme": "radau", "degree": 3, "intervals": 4,
           "inputs": {"tau_x": {"shape": "polynomial", "degree": 1}},
           "objective": {"effort": {"tau_x": 1.0}}, "terminal": {"x": 1.0, "x_dot": 0.0},
           "guess": "initial"}
    opt.update(optimize)
    return double_integrator_spec("di-correction", opt, t_end=T,
                                  **({"controller": controller} if controller is not None else {}))


def _problem(raw: dict):
    """(the validated optimize: section, the collocation problem) of a spec."""
    p = prepare(raw).payload
    return p.cfg, build_problem(p.built, p.cfg).problem


def test_a_constant_bias_is_removed_in_one_round(double_integrator):
    """A replay that always ends b away from the optimizer's end state: the first
    shifted NLP is given the targets goal − b, and its 'replay' meets the goal."""
    cfg, problem = _problem(_spec())
    mesh = mesh_breaks(cfg)
    sol = collocation.solve(problem, mesh, cfg.degree, cfg.scheme, ipopt={"print_level": 0})
    bias = np.array([2e-3, -5e-4])

    def biased_replay(s):
        return ReplayCheck(s.states[-1, :2] + bias, s.states.min(0), s.states.max(0))

    best, history = correct_by_replay(problem, mesh, cfg.degree, cfg.scheme, sol,
                                      biased_replay, 1e-9, 4, {"print_level": 0})
    assert len(history) == 2
    assert history[0]["replay_miss"] == pytest.approx(bias.tolist(), abs=1e-12)
    assert history[1]["target"] == pytest.approx((np.array([1.0, 0.0]) - bias).tolist(),
                                                 abs=1e-15)
    assert history[1]["replay_miss_max"] < 1e-9 and history[1]["chosen"]
    assert best.states[-1, :2] == pytest.approx([1.0 - 2e-3, 5e-4], abs=1e-9)


def test_a_bound_the_replay_passes_is_tightened_by_its_excursion(double_integrator):
    """|ẋ| ≤ 0.7 m/s is active on the rest-to-rest transfer (its free peak: 0.75 m/s); a
    'replay' that peaks 0.01 m/s above the optimizer's states passes it, so the NLP is
    given 0.7 − 1.1·0.01 and the next replay stays inside."""
    cfg, problem = _problem(_spec(bounds={"x_dot": [-0.7, 0.7]}))
    mesh = mesh_breaks(cfg)
    sol = collocation.solve(problem, mesh, cfg.degree, cfg.scheme, ipopt={"print_level": 0})
    def peak(s):  # the bound holds at the collocation points
        return s.coll_states.reshape(-1, 2).max(axis=0)

    assert peak(sol)[1] == pytest.approx(0.7, abs=1e-7)
    delta = np.array([0.0, 0.01])

    def overshooting_replay(s):
        return ReplayCheck(s.states[-1, :2], s.states.min(0), peak(s) + delta)

    best, history = correct_by_replay(problem, mesh, cfg.degree, cfg.scheme, sol,
                                      overshooting_replay, 1e-6, 4, {"print_level": 0})
    assert history[0]["replay_excursion_max"] == pytest.approx(0.01, abs=1e-7)
    assert not history[0]["accepted"]
    assert history[1]["bounds_tightened"] == {1: [-0.7, pytest.approx(0.7 - 0.011, abs=1e-7)]}
    assert history[1]["accepted"] and history[1]["chosen"]
    assert peak(best)[1] == pytest.approx(0.689, abs=1e-6)
    assert np.abs(best.states[-1, :2] - [1.0, 0.0]).max() < 1e-9  # targets untouched


def test_a_ringing_loop_reaches_its_goal_in_the_replay(double_integrator, tmp_path,
                                                       monkeypatch):
    """x_desired of a lightly damped pd loop (ω = 20 rad/s, ζ = 0.1) decided on four
    0.5 s intervals: the mesh cannot follow the ringing, and the plain optimum's replay
    misses the rest state by more than 1 m/s. The replay end is affine in the targets
    (linear dynamics, quadratic cost), so Broyden's method needs at most 2n = 4 rounds."""
    monkeypatch.chdir(tmp_path)
    loop = {"type": "pd", "laws": {"tau_x": {"kp": 400.0, "kd": 4.0, "feedforward": 0.0}}}
    inputs = {"x_desired": {"shape": "polynomial", "degree": 1, "continuous": True}}
    plain = optimize_spec(_spec(loop, inputs=inputs, objective={"effort": {"x_desired": 1.0}}),
                          out=tmp_path / "plain")
    assert plain.info["replay_terminal_error_max"] > 1.0
    res = optimize_spec(_spec(loop, inputs=inputs, objective={"effort": {"x_desired": 1.0}},
                              correction={"tolerance": 1e-8, "rounds": 6}),
                        out=tmp_path / "corrected")
    rounds = res.info["correction"]
    assert rounds[0]["replay_miss_max"] == pytest.approx(
        plain.info["replay_terminal_error_max"], rel=1e-9)
    assert len(rounds) <= 1 + 4
    assert res.info["replay_terminal_error_max"] <= 1e-8
    # the replay written to disk is the corrected one: at rest at 1 m
    with h5py.File(tmp_path / "corrected" / "replay" / "trajectory.h5") as f:
        names = [n.decode() if isinstance(n, bytes) else n for n in f["state_name"][:]]
        end = f["state"][-1]
    assert end[names.index("x")] == pytest.approx(1.0, abs=1e-8)
    assert end[names.index("x_dot")] == pytest.approx(0.0, abs=1e-8)
    # the optimizer ends where its shifted targets are, not at the goal
    assert res.info["optimizer_terminal_error_max"] > 0.1
    assert res.info["correction_target"] == pytest.approx(
        next(r["target"] for r in rounds if r["chosen"]))
    # rounds: 0 only checks the replay: the plain optimum, its miss recorded
    checked = optimize_spec(_spec(loop, inputs=inputs,
                                  objective={"effort": {"x_desired": 1.0}},
                                  correction={"rounds": 0}), out=tmp_path / "checked")
    assert len(checked.info["correction"]) == 1
    assert not checked.info["correction"][0]["accepted"]
    assert checked.info["replay_terminal_error_max"] == pytest.approx(
        plain.info["replay_terminal_error_max"], rel=1e-12)


def test_no_round_where_the_replay_already_meets_the_tolerance(double_integrator, tmp_path,
                                                               monkeypatch):
    """The double integrator's optimum is exact on any mesh (cubic x, linear τ): one
    replay, no second NLP."""
    monkeypatch.chdir(tmp_path)
    res = optimize_spec(_spec(correction={"tolerance": 1e-6}), out=tmp_path / "exact")
    assert len(res.info["correction"]) == 1
    assert res.info["correction_target"] == [1.0, 0.0]


@pytest.mark.parametrize(("section", "field"), [
    ({"correction": {"tolerance": 1e-3}, "terminal": {}}, "optimize.correction"),
    ({"correction": {"rounds": -1}}, "optimize.correction.rounds"),
    ({"correction": {"rounds": 1.5}}, "optimize.correction.rounds"),
    ({"correction": {"tolerance": -1.0}}, "optimize.correction.tolerance"),
])
def test_bad_correction_sections_name_the_field(double_integrator, tmp_path, section, field):
    with pytest.raises(SpecError) as err:
        optimize_spec(_spec(**section), out=tmp_path / "bad")
    assert err.value.path == field
    assert not (tmp_path / "bad").exists()

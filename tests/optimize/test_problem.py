"""``dde optimize`` (pipeline/optimize/problem.py): the analytic minimum-effort transfer of a
double integrator, the replay by ``dde run``, bad sections (exit 2), infeasible (exit 3)."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from dde.cli.main import app
from dde.control.collocation import evaluate_table
from dde.controllers.table import read_table
from dde.errors import SpecError
from dde.optimize.api import optimize as optimize_spec
from tests.optimize.point_masses import double_integrator_spec

T = 2.0


def _spec(**optimize) -> dict:
    opt = {"scheme": "legendre", "degree": 3, "intervals": 8,
           "inputs": {"tau_x": {"shape": "polynomial", "degree": 1}},
           "objective": {"effort": {"tau_x": 1.0}}, "terminal": {"x": 1.0, "x_dot": 0.0},
           "guess": "initial"}
    opt.update(optimize)
    return double_integrator_spec("di-rest-to-rest", opt, t_end=T)


def test_minimum_effort_transfer_is_the_analytic_optimum(double_integrator, tmp_path,
                                                          monkeypatch):
    """min ∫τ² with x: 0 → 1, ẋ: 0 → 0 in T: τ = 6/T² (1 − 2t/T), x = 3s² − 2s³, J = 12/T³."""
    monkeypatch.chdir(tmp_path)
    res = optimize_spec(_spec(), out=tmp_path / "opt")
    assert res.info["success"]
    assert res.info["objective"] == pytest.approx(12 / T**3, abs=1e-6)
    breaks, coef = read_table(tmp_path / "opt" / "inputs.csv")
    t = np.linspace(0, T, 201)
    force = evaluate_table(breaks, coef["tau_x"], t)
    assert np.max(np.abs(force - 6 / T**2 * (1 - 2 * t / T))) < 1e-6
    with h5py.File(tmp_path / "opt" / "optimization.h5") as f:
        assert f.attrs["status"] == "Solve_Succeeded" and f.attrs["complete"]
        tm, xm = f["mesh/t"][:], f["mesh/state"][:, 0]
        assert f.attrs["iterations"] >= 1 and f.attrs["constraint_violation"] < 1e-9
    s = tm / T
    assert np.max(np.abs(xm - (3 * s**2 - 2 * s**3))) < 1e-6
    # the replay by dde run (CVODES) reaches the same end and the same effort
    assert res.info["replay_terminal_error_max"] < 1e-6
    assert res.info["replay_effort"] == pytest.approx(12 / T**3, rel=1e-3)
    replay = yaml.safe_load((tmp_path / "opt" / "replay.yaml").read_text())
    assert replay["controller"]["type"] == "table" and "optimize" not in replay
    assert json.loads((tmp_path / "opt" / "optimize.json").read_text())["complete"]


def test_piecewise_constant_force_costs_more_and_still_arrives(double_integrator, tmp_path,
                                                               monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = optimize_spec(_spec(inputs={"tau_x": {"shape": "constant"}}), out=tmp_path / "c")
    assert res.info["objective"] > 12 / T**3 * (1 + 1e-3)  # the optimum is not constant
    assert res.info["replay_terminal_error_max"] < 1e-6


def test_free_final_time_under_a_force_bound(double_integrator, tmp_path, monkeypatch):
    """Minimum time with |τ| ≤ 1: bang-bang, T* = 2 (x: 0 → 1 at rest)."""
    monkeypatch.chdir(tmp_path)
    res = optimize_spec(_spec(intervals=10, inputs={"tau_x": {"shape": "constant", "lower": -1.0,
                                                               "upper": 1.0}},
                              objective={"time": 1.0},
                              final_time={"free": True, "lower": 0.5, "upper": 5.0}),
                        out=tmp_path / "t")
    assert res.info["t_final"] == pytest.approx(2.0, abs=1e-6)
    assert res.info["replay_terminal_error_max"] < 1e-6


@pytest.mark.parametrize(("section", "field"), [
    ({"degree": 0}, "optimize.degree"),
    ({"scheme": "gauss"}, "optimize.scheme"),
    ({"inputs": {"tau_y": {}}}, "optimize.inputs.tau_y"),
    ({"terminal": {"z": 1.0}}, "optimize.terminal.z"),
    ({"bounds": {"x": [1.0, 0.0]}}, "optimize.bounds.x"),
    ({"intervalz": 3}, "optimize.intervalz"),
    ({"objective": {"effort": {"tau_x": -1.0}}}, "optimize.objective.effort.tau_x"),
])
def test_bad_sections_name_the_field(double_integrator, tmp_path, section, field):
    with pytest.raises(SpecError) as err:
        optimize_spec(_spec(**section), out=tmp_path / "bad")
    assert err.value.path == field
    assert not (tmp_path / "bad").exists()


def test_cli_exit_codes(double_integrator, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_spec(degree="three")))
    r = CliRunner().invoke(app, ["optimize", str(bad)])
    assert r.exit_code == 2 and "optimize.degree" in r.output
    # |τ| ≤ 0.1 cannot move 1 m in 2 s from rest to rest (needs |τ| ≥ 1): infeasible
    infeasible = tmp_path / "infeasible.yaml"
    infeasible.write_text(yaml.safe_dump(_spec(inputs={"tau_x": {"shape": "constant",
                                                                 "lower": -0.1, "upper": 0.1}},
                                               ipopt={"max_iter": 200})))
    r = CliRunner().invoke(app, ["optimize", str(infeasible)])
    assert r.exit_code == 3, r.output
    assert "Infeasible" in r.output or "status" in r.output
    # the best iterate beside (never in place of) a result: <name>-failed/
    assert not (tmp_path / "results" / "di-rest-to-rest").exists()
    failed = tmp_path / "results" / "di-rest-to-rest-failed"
    with h5py.File(failed / "optimization.h5") as f:
        assert not f.attrs["complete"] and not f.attrs["success"]
        assert f.attrs["constraint_violation"] > 1e-3
    assert not (failed / "replay").exists()
    assert json.loads((failed / "run.json").read_text())["complete"] is False
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump(_spec()))
    r = CliRunner().invoke(app, ["optimize", str(good)])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(app, ["run", "results/di-rest-to-rest/replay.yaml", "--out", "again"])
    assert r.exit_code == 0, r.output


def test_the_kind_claims_the_spec_for_every_command_and_validate_knows_the_section(
        double_integrator, tmp_path, monkeypatch):
    """dde run of an optimize: spec solves it (the optimization kind claims it), a second
    run finds it up to date, dde optimize of the same spec too; dde validate checks the
    section; dde optimize of a spec without one is exit 2 naming the section."""
    from dde.run.job import prepare
    from dde.spec.kinds import kind_of

    monkeypatch.chdir(tmp_path)
    path = tmp_path / "di.yaml"
    path.write_text(yaml.safe_dump(_spec()))
    assert kind_of(yaml.safe_load(path.read_text())).name == "optimization"
    r = CliRunner().invoke(app, ["run", str(path)])
    assert r.exit_code == 0, r.output
    info = json.loads((tmp_path / "results" / "di-rest-to-rest" / "run.json").read_text())
    assert info["kind"] == "optimization" and info["complete"]
    assert info["spec_hash"] == prepare(_spec()).key
    for command in ("run", "optimize"):
        r = CliRunner().invoke(app, [command, str(path)])
        assert r.exit_code == 0 and "up to date" in r.output, r.output
    plain = tmp_path / "plain.yaml"
    plain.write_text(yaml.safe_dump({k: v for k, v in _spec().items() if k != "optimize"}))
    r = CliRunner().invoke(app, ["optimize", str(plain)])
    assert r.exit_code == 2 and "optimize" in r.output
    assert CliRunner().invoke(app, ["validate", str(path)]).exit_code == 0
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_spec(scheme="gauss")))
    r = CliRunner().invoke(app, ["validate", str(bad)])
    assert r.exit_code == 2 and "optimize.scheme" in r.output


def test_a_set_point_decision_keeps_the_feedback(double_integrator, tmp_path, monkeypatch):
    """d_desired-style decision: x_desired of a pd law (kp 100, kd 20) is optimized so that
    the mass arrives at 1 m at rest; the replay (pd around the table) arrives too."""
    monkeypatch.chdir(tmp_path)
    spec = _spec(inputs={"x_desired": {"shape": "polynomial", "degree": 1,
                                       "continuous": True}},
                 intervals=20)
    spec["controller"] = {"type": "pd", "laws": {"tau_x": {"kp": 100.0, "kd": 20.0,
                                                           "feedforward": 0.0}}}
    res = optimize_spec(spec, out=tmp_path / "sp")
    assert res.info["success"]
    # the closed loop is not polynomial: collocation error h^(2d-1), well inside 1e-3
    assert res.info["replay_terminal_error_max"] < 1e-4
    replay = yaml.safe_load((tmp_path / "sp" / "replay.yaml").read_text())
    assert replay["controller"]["base"]["laws"]["tau_x"]["kp"] == 100.0


def test_guess_from_a_finished_run(double_integrator, tmp_path, monkeypatch):
    """The replay of one optimum seeds a minimum-time problem (free T, |τ| ≤ 2): the
    guess is feasible at the fixed T, and the optimum is bang-bang, T* = √2 s."""
    monkeypatch.chdir(tmp_path)
    optimize_spec(_spec(), out=tmp_path / "first")
    spec = _spec(intervals=10, inputs={"tau_x": {"shape": "constant", "lower": -2.0,
                                                 "upper": 2.0}},
                 objective={"time": 1.0}, final_time={"free": True, "lower": 0.5, "upper": T},
                 guess={"run": str(tmp_path / "first" / "replay")})
    res = optimize_spec(spec, out=tmp_path / "second")
    assert res.info["t_final"] == pytest.approx(np.sqrt(2.0), abs=1e-6)
    assert res.info["replay_terminal_error_max"] < 1e-6
    missing = _spec(guess={"run": str(tmp_path / "nowhere")})
    with pytest.raises(SpecError) as err:
        optimize_spec(missing, out=tmp_path / "third")
    assert err.value.path == "optimize.guess.run"

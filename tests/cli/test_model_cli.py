"""``dde new model``, ``dde check model``, ``dde linearize``, and ``dde list models`` /
``dde equations`` on model files (pipeline/cli/model.py, docs/models-in-yaml.md), in-process
through typer's CliRunner in a temporary working directory."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.usefixtures("workdir")


def test_new_model_writes_a_template_that_passes_the_checker(dde, workdir):
    res = dde("new", "model", "robot")
    assert res.exit_code == 0, res.output
    path = workdir / "models" / "robot.yaml"
    text = path.read_text()
    assert "name: robot" in text and text.count("#") > 20  # commented
    assert dde("new", "model", "robot").exit_code == 2  # never overwritten silently
    assert dde("new", "model", "robot", "--force").exit_code == 0
    assert dde("new", "model", "9lives").exit_code == 2
    res = dde("check", "model", "models/robot.yaml", "-f", "lambda_dot", "-f", "gear")
    assert res.exit_code == 0, res.output
    assert "0 failed" in res.output
    # and it runs from a spec beside its folder
    (workdir / "robot-run.yaml").write_text(
        "name: robot-run\nmodel: {name: robot}\nhorizon: {t_end: 0.5}\n")
    res = dde("run", "robot-run.yaml", "--no-recording", "-q")
    assert res.exit_code == 0, res.output
    assert (workdir / "results" / "robot-run" / "trajectory.h5").is_file()


def test_check_model_states_its_assumptions(dde):
    res = dde("check", "model", "cart_pole", "-f", "differentiated")
    assert res.exit_code == 0, res.output
    assert "note model                  constraints: none" in res.output
    assert "differentiated/moving  energy balance" in res.output
    assert "0 failed" in res.output
    assert dde("check", "model", "cart_pol").exit_code == 2
    res = dde("check", "model", "pendulum_yaml", "-f", "nope")
    assert res.exit_code == 2 and "unknown formulation" in res.output


def _write_model(folder: Path, name: str, **changes) -> Path:
    data = yaml.safe_load((REPO / "pipeline/models/files/pendulum_yaml.yaml").read_text())
    data.update(name=name, **changes)
    (folder / "models").mkdir(exist_ok=True)
    path = folder / "models" / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True))
    return path


def test_check_model_exit_codes(dde, workdir):
    twice = {"rod": {"expression": "x^2 + y^2 - l^2", "unit": "m²"},
             "again": {"expression": "2*(x^2 + y^2 - l^2)", "unit": "m²"}}
    _write_model(workdir, "twice", holonomic=twice)
    res = dde("check", "model", "models/twice.yaml")
    assert res.exit_code == 3, res.output
    assert "rod, again are dependent" in res.output
    _write_model(workdir, "typo", potential="m*g*yy")
    res = dde("check", "model", "models/typo.yaml")
    assert res.exit_code == 2
    assert "models/typo.yaml:potential: column 5: unknown symbol 'yy'; did you mean 'y'?" \
        in res.output


def test_equations_and_list_of_a_model_file(dde, workdir):
    path = _write_model(workdir, "mine")
    res = dde("equations", str(path.relative_to(workdir)))
    assert res.exit_code == 0, res.output
    assert "mine: M(q) q̈" in res.output and "H rod:" in res.output
    res = dde("equations", "double_pendulum", "--latex")
    assert res.exit_code == 0 and "B_{11}" in res.output and "\\tau_{\\mathrm{elbow}}" in \
        res.output
    _write_model(workdir, "broken", kinetic="m*x_dot*sqrt(g*l)")  # J, but linear in ẋ
    res = dde("equations", "models/broken.yaml")
    assert res.exit_code == 2 and "kinetic energy must be a quadratic form" in res.output
    res = dde("list", "models")
    lines = res.output.splitlines()
    assert any(line.startswith("double_pendulum:") and
               "model file pipeline/models/files/double_pendulum.yaml" in line
               for line in lines)
    assert any(line.startswith("pendulum_yaml:") and "thesis 2.22" in line for line in lines)


def test_linearize_reports_modes_and_an_lqr_that_balances(dde, workdir):
    res = dde("linearize", "double_pendulum", "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert out["undamped_frequencies_rad_s"] == pytest.approx([2.397199397864,
                                                               5.787351298036], rel=1e-9)
    assert out["controllable_dimension"] == 4
    res = dde("linearize", "cart_pole", "--at", "theta=3.141592653589793", "--lqr",
              "--Q", "x=10", "--Q", "theta=100", "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert max(re for re, _ in out["closed_loop_eigenvalues"]) < 0
    controller = out["controller"]
    spec = {"name": "balance", "model": {"name": "cart_pole"},
            "initial": {"q": {"theta": 2.9}}, "controller": controller,
            "horizon": {"t_end": 8.0, "dt": 0.01}}
    (workdir / "balance.yaml").write_text(yaml.safe_dump(spec))
    res = dde("run", "balance.yaml", "--no-recording", "-q")
    assert res.exit_code == 0, res.output
    from dde.io.hdf5 import read_trajectory

    traj, _ = read_trajectory(workdir / "results" / "balance" / "trajectory.h5")
    assert traj.column("theta")[-1] == pytest.approx(3.141592653589793, abs=1e-4)
    assert abs(traj.column("x")[-1]) < 1e-3
    # hanging, undamped: the pole on a free cart, ω² = 6 g (m_c + m_p) / (l (4 m_c + m_p))
    out = json.loads(dde("linearize", "cart_pole", "-p", "mu=0", "--json").output)
    (w,) = out["undamped_frequencies_rad_s"]
    assert w == pytest.approx((6 * 9.81 * 1.1 / 4.1) ** 0.5, rel=1e-9)
    assert "undamped" not in dde("linearize", "cart_pole").output  # mu = 0.1 damps it
    res = dde("linearize", "cart_pole", "--at", "nope=1")
    assert res.exit_code == 2 and "initial.q.nope" in res.output


def test_lqr_equilibrium_that_no_input_holds_is_refused(dde, workdir):
    spec = {"name": "tilted", "model": {"name": "cart_pole"},
            "controller": {"type": "lqr", "equilibrium": {"q": {"theta": 1.0}}},
            "horizon": {"t_end": 1.0}}
    (workdir / "tilted.yaml").write_text(yaml.safe_dump(spec))
    res = dde("run", "tilted.yaml", "-q")
    assert res.exit_code == 2
    assert "controller.equilibrium: not an equilibrium" in res.output
    assert not (workdir / "results").exists()
    spec["controller"] = {"type": "lqr", "equilibrium": {"q": {"thetaa": 1.0}}}
    (workdir / "tilted.yaml").write_text(yaml.safe_dump(spec))
    res = dde("run", "tilted.yaml", "-q")
    assert res.exit_code == 2 and "controller.equilibrium.q.thetaa" in res.output

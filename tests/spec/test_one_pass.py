"""One-pass validation (issue 17 item 4): every error of a spec in one run, in file order,
each with its field path, the offending value, the valid choices once and a suggestion
for a misspelt key or name."""

from __future__ import annotations

import pytest
import yaml
from typer.testing import CliRunner

from dde.cli.main import app
from dde.errors import SpecError, SpecErrors
from dde.run.assemble import resolve

FIVE_SCHEMA_ERRORS = """\
name: five
model: {name: pendulum}
horizn: {t_end: 1.0}
solver: {method: rk4, rtol: -1}
outputs: {hdf5: "yes"}
formulation: {method: baumgarte, alpah: 3}
"""

FIVE_MODEL_ERRORS = """\
name: five-model
model: {name: pendulum, params: {mass: 1, l: -1}}
formulation: {method: baumgarte, gamma: 2}
initial: {q: {yy: 0.1}}
disturbances: [{t: 0.5, state: x_dto, impulse: 1}]
horizon: {t_end: 1.0}
"""


def _validate(tmp_path, text):
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    res = CliRunner().invoke(app, ["validate", str(path)])
    assert res.exit_code == 2
    return [line.split(": ", 1)[1] for line in res.stderr.splitlines()]


def test_five_schema_errors_give_five_messages_in_file_order(tmp_path):
    lines = _validate(tmp_path, FIVE_SCHEMA_ERRORS)
    assert [line.split(":")[0] for line in lines] == [
        "horizn", "solver.method", "solver.rtol", "outputs.hdf5", "formulation.alpah"]
    assert "did you mean 'horizon'?" in lines[0]
    assert "did you mean 'alpha'?" in lines[4]
    assert not any("horizon: " in line and "required" in line for line in lines)
    assert "(got 'rk4')" in lines[1] and "(got -1)" in lines[2] and "(got 'yes')" in lines[3]
    assert lines[1].count("cvodes_bdf") == 1  # the valid choices, once


def test_five_model_errors_give_five_messages_in_file_order(tmp_path):
    lines = _validate(tmp_path, FIVE_MODEL_ERRORS)
    assert [line.split(":")[0] for line in lines] == [
        "model.params.mass", "model.params.l", "formulation.gamma", "initial.q.yy",
        "disturbances[0].state"]
    assert "valid: m, g, l, c" in lines[0]
    assert "did you mean 'y'?" in lines[3] and "did you mean 'x_dot'?" in lines[4]
    assert "(got -1.0)" in lines[1] and "(got 2.0)" in lines[2]


def test_the_errors_are_one_exception_with_each_error_inside():
    with pytest.raises(SpecErrors) as info:
        resolve(yaml.safe_load(FIVE_MODEL_ERRORS))
    assert isinstance(info.value, SpecError) and len(info.value.errors) == 5
    assert info.value.path == "model.params.mass"  # the first one, for one-error callers


def test_a_single_error_stays_a_plain_spec_error():
    with pytest.raises(SpecError) as info:
        resolve({"name": "one", "model": {"name": "pendulum"}, "horizon": {"t_end": -1}})
    assert not isinstance(info.value, SpecErrors) and info.value.path == "horizon.t_end"


FIVE_COMPONENT_ERRORS = """\
name: five-components
model: {name: flexible_wheel_2d}
terrain: {type: gaussian, amplitud: 0.1, sigma: -1, center: [0, 0, 0]}
controller: {type: constant, inputs: {tau_x: 1}, bogus: 2}
horizon: {t_end: 1.0}
"""


def test_terrain_and_controller_sections_report_every_error_in_one_pass(tmp_path):
    """The component sections (issue 22 e): each error of the terrain and the controller
    section, without --deep (nothing derived beyond the model, nothing designed)."""
    lines = _validate(tmp_path, FIVE_COMPONENT_ERRORS)
    assert [line.split(":")[0] for line in lines] == [
        "terrain.amplitud", "terrain.sigma", "terrain.center", "controller.inputs.tau_x",
        "controller.bogus"]
    assert "did you mean 'amplitude'?" in lines[0]
    assert "valid: tau_theta" in lines[3]


LQR_NAMES = """\
name: lqr-names
extends: {spec}
controller:
  Q: {{x1: 1.0, xx: 2.0, y1: -1.0}}
  R: {{tau_zz: 1.0}}
  exclude: [nope]
"""


def test_lqr_names_are_checked_without_designing(tmp_path, monkeypatch):
    """Q, R and exclude name states and inputs: `dde validate` (no --deep) reports each,
    and never linearizes or designs (the LQR design is not reached)."""
    from pathlib import Path

    import dde.controllers.lqr as lqr

    def no_design(*a, **k):
        raise AssertionError("designed the controller")

    monkeypatch.setattr(lqr.LQRTracking, "__init__", no_design)
    spec = Path(__file__).resolve().parents[2] / "experiments" / "fig-3.3-diffdrive-lqr.yaml"
    lines = _validate(tmp_path, LQR_NAMES.format(spec=spec))
    assert [line.split(":")[0] for line in lines] == [
        "controller.Q.y1", "controller.Q.xx", "controller.R.tau_zz", "controller.exclude"]
    assert "(got 'nope')" in lines[3] and "≥ 0 (got -1.0)" in lines[0]

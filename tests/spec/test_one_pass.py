"""One-pass validation (issue 17 item 4): every error of a spec in one run, in file order,
each with its field path, the offending value, the valid choices once and a suggestion
for a misspelt key or name."""

from __future__ import annotations

import pytest
import yaml
from typer.testing import CliRunner

from pipeline.cli.main import app
from pipeline.errors import SpecError, SpecErrors
from pipeline.run.assemble import resolve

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

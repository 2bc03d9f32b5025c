"""Runs that tell the truth (issue 30 item 1): closed-loop sanity warnings at design time
and after the run, ``outputs.expect`` and ``--strict`` (exit 3), the one-line summary of a
tracking run, and the formulation gains that act (item 3) in run.json."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from dde.cli.main import app
from dde.control.reference import REFERENCE_DOCS, REFERENCE_KEYS
from dde.run.assemble import build
from dde.run.sanity import design_warnings, expectation_results
from dde.spec import load_spec

ROOT = Path(__file__).resolve().parents[2]

# the spec: README's LQR snippet on a circle of radius 3, no initial: the vehicle
# starts at (0, 0), the circle's default phase puts the reference start at (0, -3)
CIRCLE = {"name": "circle-937", "model": {"name": "simplified_3d"},
          "controller": {"type": "lqr", "flavour": "frozen",
                         "reference": {"type": "circle", "center": [0, 0], "radius": 3,
                                       "speed": 1.5},
                         "Q": {"default": 1.0}, "R": {"default": 1.0},
                         "exclude": ["lambda_1", "lambda_2", "lambda_3"]},
          "horizon": {"t_end": 3.0, "dt": 0.01}, "outputs": {"rerun": False}}


def test_the_937_m_spec_is_warned_before_integrating_and_exit_3_with_expect(tmp_path):
    spec = tmp_path / "circle.yaml"
    spec.write_text(yaml.safe_dump({**CIRCLE, "outputs": {
        "rerun": False, "expect": {"max_cross_track_error": 0.1}}}))
    res = CliRunner().invoke(app, ["run", str(spec), "--out", str(tmp_path / "out"), "-q"])
    assert res.exit_code == 3, res.output
    err = res.stderr
    first = err.index("warning: circle-937: initial state 3 m from the reference start")
    assert first < err.index("expectations missed")  # printed before it integrated
    assert "set initial.q (x: 0, y: -3)" in err and "reference.phase" in err
    assert "the design also keeps phi" in err
    assert "max_cross_track_error = " in err and "(expected ≤ 0.1)" in err
    record = json.loads((tmp_path / "out" / "run.json").read_text())
    assert record["complete"] and record["warnings"][0]["code"] == "start_offset"
    assert record["expectations"]["missed"]
    md = (tmp_path / "out" / "summary.md").read_text()
    assert "## Warnings" in md and "## Expectations" in md and "MISSED" in md
    # up to date: the expectations are checked again (they are not part of spec_hash)
    again = CliRunner().invoke(app, ["run", str(spec), "--out", str(tmp_path / "out"), "-q"])
    assert again.exit_code == 3 and "expectations missed" in again.stderr


def test_strict_turns_warnings_into_exit_3_and_the_summary_line_shows_tracking(tmp_path):
    spec = tmp_path / "circle.yaml"
    spec.write_text(yaml.safe_dump({**CIRCLE, "horizon": {"t_end": 1.0, "dt": 0.01}}))
    out = tmp_path / "out"
    plain = CliRunner().invoke(app, ["run", str(spec), "--out", str(out)])
    assert plain.exit_code == 0, plain.output
    assert "endpoint error" in plain.stdout and "max cross-track" in plain.stdout
    assert "warning" in plain.stdout  # "1 warning (run.json, summary.md)"
    strict = CliRunner().invoke(app, ["run", str(spec), "--out", str(out), "--strict"])
    assert strict.exit_code == 3 and "warnings (--strict)" in strict.stderr


def test_on_the_reference_start_there_is_no_warning():
    raw = {**CIRCLE, "initial": {"q": {"x": 0.0, "y": -3.0}}}
    raw["controller"] = {**CIRCLE["controller"], "exclude": [
        "lambda_1", "lambda_2", "lambda_3", "phi"]}
    assert design_warnings(build(raw).experiment) == []


def test_a_phase_is_suggested_where_the_vehicle_is_off_centre():
    raw = {**CIRCLE, "initial": {"q": {"x": 3.0, "y": 0.0}}}
    (w,) = design_warnings(build(raw).experiment)
    assert "phase: 0 starts the circle at the vehicle's bearing" in w["message"]


@pytest.mark.parametrize("name", ["fig-5.14-simplified3d-line", "fig-5.19-simplified3d-circle",
                                  "fig-5.15-simplified3d-line-beta-keep-phi",
                                  "fig-3.3-diffdrive-lqr"])
def test_shipped_experiments_are_not_warned(name):
    """A sample of the 33 shipped lqr specs (all were checked: docs/output-format.md)."""
    raw = load_spec(ROOT / "experiments" / f"{name}.yaml", ["horizon.t_end=1.0"])
    raw.pop("disturbances", None)  # after the shortened horizon; they act later anyway
    assert design_warnings(build(raw, base_dir=ROOT / "experiments").experiment) == []


def test_expectations_bound_summary_columns():
    met, missed = expectation_results({"a": 1.0, "b": 5.0, "c": float("nan")},
                                      {"a": 2.0, "b": {"min": 1.0, "max": 4.0}, "c": 1.0,
                                       "dd": 1.0})
    assert met == ["a = 1 (expected ≤ 2)"]
    assert missed[0] == "b = 5 (expected ≥ 1 and ≤ 4)" and missed[1].startswith("c = nan")
    assert missed[2] == "dd: not in the summary"


def test_the_formulation_gains_that_act_are_recorded(tmp_path):
    """The pendulum's default γ = 5 acts in yun_sarkar, on the holonomic constraint."""
    spec = tmp_path / "p.yaml"
    spec.write_text(yaml.safe_dump({"name": "p", "model": {"name": "pendulum"},
                                    "formulation": {"method": "yun_sarkar"},
                                    "horizon": {"t_end": 0.1}, "outputs": {"rerun": False}}))
    assert CliRunner().invoke(app, ["run", str(spec), "--out", str(tmp_path / "o"),
                                    "-q"]).exit_code == 0
    gains = json.loads((tmp_path / "o" / "run.json").read_text())["formulation_gains"]
    assert gains["gamma"]["value"] == 5.0 and gains["gamma"]["from"].startswith("model default")
    assert "holonomic ones included" in gains["gamma"]["acts_on"]
    assert gains["sigma"]["from"].startswith("model default")
    listing = CliRunner().invoke(app, ["list", "formulations"]).stdout
    assert "else the model's default gain" in listing and "exactly Baumgarte's" in listing


def test_every_reference_key_is_documented():
    assert set(REFERENCE_DOCS) == set(REFERENCE_KEYS)
    for kind, keys in REFERENCE_KEYS.items():
        assert {k for k, *_ in REFERENCE_DOCS[kind]} == keys - {"type"}, kind
    listing = CliRunner().invoke(app, ["list", "controllers"]).stdout
    for key in ("phase", "direction", "hold", "blend", "point"):
        assert f" {key} = " in listing
    readme = (ROOT / "README.md").read_text()
    for key in ("`phase`", "`direction`", "`hold`", "`blend`", "`point`"):
        assert key in readme

"""Issue 33, sweeps: command-line grids parse numbers as YAML does (``1e-6``), and a
sweep's identity includes its axes (two sweeps of one spec over different axes leave two
tables; a named folder holding another sweep's table is refused, never overwritten)."""

from __future__ import annotations

import pytest
import yaml
from typer.testing import CliRunner

from dde.batch.sweep import plan_from_raw, plan_sweep, read_table
from dde.cli.main import app
from dde.spec.sweep import split_overrides
from tests.batch.test_sweep import write_spec


def test_command_line_numbers_parse_as_yaml_does():
    plain, axes, _ = split_overrides(["solver.rtol=1e-6,1e-8", "horizon.dt=range(1e-3,3e-3,1e-3)",
                                      "model.params.k=1_000,2e3"])
    assert plain == []
    assert axes["solver.rtol"] == [1e-6, 1e-8]
    assert all(isinstance(v, float) for v in axes["solver.rtol"])
    assert axes["horizon.dt"] == [0.001, 0.002]
    assert axes["model.params.k"] == [1000, 2000.0]


def test_sweep_rtol_on_the_command_line_runs_two_points_and_other_axes_get_their_own_table(
        tmp_path):
    spec = write_spec(tmp_path, None)
    runner = CliRunner()
    first = runner.invoke(app, ["sweep", str(spec), "-s", "solver.rtol=1e-6,1e-8",
                                "--results", str(tmp_path / "r"), "-q", "-j", "1"])
    assert first.exit_code == 0, first.output
    assert "2 points, 2 ran" in first.output
    second = runner.invoke(app, ["sweep", str(spec), "-s", "model.params.k=100,200",
                                 "--results", str(tmp_path / "r"), "-q", "-j", "1"])
    assert second.exit_code == 0, second.output
    tables = sorted((tmp_path / "r").glob("*/sweep.parquet"))
    assert len(tables) == 2, tables  # two sweeps over different axes: two tables
    by_axis = {}
    for t in tables:
        doc = yaml.safe_load((t.parent / "sweep.yaml").read_text())
        by_axis[tuple(doc["keys"])] = (t.parent, doc)
        assert t.parent.name.startswith("sweep-test-sweep+") and doc["variant"] is True
        assert t.parent.name == f"sweep-test-sweep+{doc['sweep_key'][:8]}"
    assert set(by_axis) == {("solver.rtol",), ("model.params.k",)}
    rtol = read_table(by_axis[("solver.rtol",)][0])
    assert rtol["solver.rtol"].tolist() == [1e-6, 1e-8]
    assert (rtol["status"] == "ok").all()
    # the same command again: the same folder, nothing to run (resumed, not duplicated)
    again = runner.invoke(app, ["sweep", str(spec), "-s", "solver.rtol=1e-6,1e-8",
                                "--results", str(tmp_path / "r"), "-q", "-j", "1"])
    assert again.exit_code == 0 and "0 ran, 2 up to date" in again.output, again.output
    assert len(list((tmp_path / "r").glob("*/sweep.parquet"))) == 2


def test_a_named_folder_holding_another_sweep_is_refused(tmp_path):
    spec = write_spec(tmp_path, None)
    a = plan_sweep(spec, ["model.params.k=100,200"], name="mine")
    b = plan_sweep(spec, ["model.params.k=100,300"], name="mine")
    assert a.folder_name == b.folder_name == "mine" and a.key != b.key
    runner = CliRunner()
    args = ["sweep", str(spec), "--name", "mine", "--results", str(tmp_path / "r"), "-q",
            "--dry-run"]
    assert runner.invoke(app, [*args, "-s", "model.params.k=100,200"]).exit_code == 0
    from dde.batch.store import open_store
    from dde.batch.sweep import _write_definition

    store = open_store(tmp_path / "r", "mine")
    store.prepare()
    _write_definition(a, store)  # as a finished sweep a leaves it
    from dde.batch.sweep import run_sweep
    from dde.errors import SpecError

    with pytest.raises(SpecError, match="holds the table of another sweep"):
        run_sweep(b, tmp_path / "r", jobs=1)
    doc = yaml.safe_load((tmp_path / "r" / "mine" / "sweep.yaml").read_text())
    assert doc["sweep_key"] == a.key  # untouched


def test_the_spec_own_sweep_keeps_its_folder_and_identity():
    from tests.batch.test_sweep import BASE

    raw = {**BASE, "sweep": {"name": "own", "parameters": {"model.params.k": [100, 200]}}}
    plan = plan_from_raw(raw)
    assert not plan.variant and plan.folder_name == "own"
    changed = plan_from_raw(raw, {"solver.rtol": [1e-6, 1e-8]})
    assert changed.variant and changed.folder_name == f"own+{changed.key[:8]}"
    assert plan_from_raw(raw).key == plan.key  # deterministic


def test_deprecated_recording_flags_still_work_with_a_note(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    spec = write_spec(tmp_path, None)
    res = CliRunner().invoke(app, ["run", str(spec), "--no-rerun", "-q"])
    assert res.exit_code == 0, res.output
    assert "--no-rerun is deprecated" in res.output and "--no-recording" in res.output
    assert not (tmp_path / "results" / "sweep-test" / "recording.rrd").exists()
    res = CliRunner().invoke(app, ["run", str(spec), "--no-recording", "--results",
                                   str(tmp_path / "elsewhere"), "-q"])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "elsewhere" / "sweep-test" / "run.json").is_file()
    dry = CliRunner().invoke(app, ["sweep", str(spec), "-s", "model.params.k=1,2", "--rerun",
                                   "--dry-run", "--out", str(tmp_path / "mysweep")])
    assert dry.exit_code == 0, dry.output
    assert "--rerun is deprecated" in dry.output and str(tmp_path / "mysweep") in dry.output

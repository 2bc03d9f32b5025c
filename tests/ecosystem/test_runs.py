"""Issue 33: ``dde runs`` lists the results under results/ (name, key, canonical or
override, overrides, status, key metrics, age) with filters; ``dde runs diff A B`` shows
the spec and metric differences of two runs. (Its speed over 1,000 results is the
benchmark ``python -m dde.bench.runs``, not a test.)"""

from __future__ import annotations

import json
import os
import time

import pytest
from typer.testing import CliRunner

from dde.cli.main import app
from dde.run.listing import parse_duration, scan, select

SHORT = {"horizon.t_end": 0.5}


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    """A canonical run, an override run, a failed run's folder, a sweep and debris."""
    import dde

    root = tmp_path_factory.mktemp("runs") / "results"
    spec = {"name": "wheel", "model": {"name": "flexible_wheel_2d"},
            "controller": {"type": "constant", "inputs": {"tau_theta": 1.0}},
            "horizon": {"t_end": 0.5, "dt": 0.01}, "outputs": {"rerun": False}}
    canonical = dde.run(spec, results=root)
    override = dde.run(spec, {"model.params.k": 150.0}, results=root)
    failed = root / "wheel+deadbeef-failed"
    failed.mkdir()
    record = json.loads((override.path / "run.json").read_text())
    (failed / "run.json").write_text(json.dumps({**record, "complete": False,
                                                 "spec_hash": "deadbeef00000000",
                                                 "failure": {"message": "diverged"}}))
    sweep = root / "wheel-sweep"
    (sweep / "runs").mkdir(parents=True)
    (sweep / "sweep.yaml").write_text("sweep_key: 0123456789abcdef\nspec_name: wheel\n"
                                      "keys: [model.params.k]\npoints: 2\n")
    (sweep / "sweep.csv").write_text("run,status\n0,ok\n1,failed\n")
    (root / ".wheel.tmp-1234").mkdir()  # a run being written: not listed
    (root / "figures").mkdir()  # not a run
    old = time.time() - 3 * 86400
    os.utime(canonical.path / "run.json", (old, old))
    return root, canonical, override


def test_scan_finds_every_result_with_its_origin_status_and_metrics(results):
    root, canonical, override = results
    entries = {e.folder: e for e in scan(root)}
    assert set(entries) == {"wheel", override.path.name, "wheel+deadbeef-failed",
                            "wheel-sweep"}
    c, o = entries["wheel"], entries[override.path.name]
    assert (c.origin, c.status, c.key, c.overrides) == ("canonical", "ok", canonical.spec_hash,
                                                        [])
    assert o.origin == "override" and o.overrides == ["model.params.k=150.0"]
    assert o.name == "wheel" and o.kind == "simulation"
    assert entries["wheel+deadbeef-failed"].status == "failed"
    assert entries["wheel-sweep"].kind == "sweep" and entries["wheel-sweep"].status == "failed"
    assert "max_abs_N" in c.metrics and not any(k.startswith(("time_", "final_"))
                                                for k in c.metrics)
    assert c.metrics["max_abs_N"] == canonical.summary["max_abs_N"]  # the same number
    assert "simulate_s" in c.timings  # timings apart from the metrics


def test_filters(results):
    root, _, override = results
    entries = scan(root)
    assert [e.folder for e in select(entries, origin="canonical")] == ["wheel"]
    assert [e.folder for e in select(entries, status="failed", kind="simulation")] == [
        "wheel+deadbeef-failed"]
    assert {e.folder for e in select(entries, name="wheel+*")} == {
        override.path.name, "wheel+deadbeef-failed"}
    recent = {e.folder for e in select(entries, since_s=parse_duration("1d"))}
    assert "wheel" not in recent and override.path.name in recent  # 3 days old
    assert parse_duration("90s") == 90 and parse_duration("2h") == 7200
    with pytest.raises(ValueError):
        parse_duration("soon")


def test_dde_runs_prints_one_line_per_run(results):
    root, canonical, override = results
    res = CliRunner().invoke(app, ["runs", "--results", str(root)])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    assert lines[0].split()[:8] == ["folder", "key", "kind", "origin", "overrides", "status",
                                    "metrics", "age"]
    row = next(ln for ln in lines if ln.startswith(override.path.name))
    assert override.spec_hash[:8] in row and "override" in row and "k=150.0" in row
    assert "max_abs_N=" in row
    assert next(ln for ln in lines if ln.startswith("wheel ")).rstrip().endswith("3d")
    assert lines[-1] == f"4 runs under {root}"
    js = CliRunner().invoke(app, ["runs", "--results", str(root), "--json", "--origin",
                                  "canonical"])
    (one,) = [json.loads(ln) for ln in js.output.splitlines()]
    assert one["key"] == canonical.spec_hash and one["age_s"] > 2 * 86400
    bad = CliRunner().invoke(app, ["runs", "--results", str(root), "--status", "great"])
    assert bad.exit_code == 2 and "--status" in bad.output


def test_dde_runs_diff_shows_spec_and_metric_differences(results):
    root, canonical, override = results
    res = CliRunner().invoke(app, ["runs", "diff", "wheel", override.spec_hash[:8],
                                   "--results", str(root)])
    assert res.exit_code == 0, res.output
    # the resolved specs: the override, and what follows from it (the static radius)
    assert "spec: 2 differences" in res.output
    assert "model.params.k: 100.0 -> 150.0" in res.output and "initial.q.r:" in res.output
    assert "r_static" in res.output  # a model metric that the stiffness changes
    js = json.loads(CliRunner().invoke(app, ["runs", "diff", str(canonical.path),
                                             str(override.path), "--json"]).output)
    assert js["spec"]["model.params.k"] == [100.0, 150.0]
    assert "r_static" in js["metrics"]
    same = CliRunner().invoke(app, ["runs", "diff", "wheel", "wheel", "--results", str(root)])
    assert "same key" in same.output and "spec: 0 differences" in same.output
    missing = CliRunner().invoke(app, ["runs", "diff", "wheel", "nothing", "--results",
                                       str(root)])
    assert missing.exit_code == 2 and "no such run" in missing.output

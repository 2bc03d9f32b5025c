"""Sweeps over ``optimize:`` specs (pipeline/optimize/point.py): one optimization per
point, flat point folders, the optimizer's statistics and the replay's numbers in the
sweep table, failures recorded, resuming; and the run identity of ``dde optimize -s``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from dde.batch.executors import execute_run
from dde.batch.store import open_store
from dde.batch.sweep import plan_from_raw, read_table, run_sweep, sweep_table
from dde.cli.main import app
from dde.optimize.api import optimize as optimize_spec
from tests.optimize.point_masses import double_integrator_spec, point_mass_model

T = 2.0


@pytest.fixture
def double_integrator():
    with point_mass_model("double_integrator_sweep"):
        yield


def _spec(**optimize) -> dict:
    opt = {"scheme": "legendre", "degree": 3, "intervals": 8,
           "inputs": {"tau_x": {"shape": "polynomial", "degree": 1}},
           "objective": {"effort": {"tau_x": 1.0}}, "terminal": {"x": 1.0, "x_dot": 0.0},
           "guess": "initial", "ipopt": {"max_iter": 40}}
    opt.update(optimize)
    return double_integrator_spec("di-sweep", opt, model="double_integrator_sweep", t_end=T)


def _run_in_process(plan, root: Path) -> dict:
    """What a pool worker does for each point (execute_run), here in this process (the
    test's model is registered here only); returns the outcomes by hash."""
    store = open_store(root, plan.name)
    store.prepare()
    out = {}
    for h, r in plan.unique().items():
        out[h] = execute_run(r.raw, store.run_location(h), h, plan.options(), False)
    return out


def test_a_sweep_of_optimizations_is_one_optimum_per_point(double_integrator, tmp_path,
                                                           monkeypatch):
    """x: 0 → a at rest in T with min ∫τ²: J = 12 a²/T³ at every point; an infeasible
    point (|τ| ≤ 0.1 cannot move 1 m in 2 s) is ``failed`` with IPOPT's status in its row,
    and the others are not affected."""
    monkeypatch.chdir(tmp_path)
    raw = _spec()
    raw["sweep"] = {"name": "di-opt", "parameters": {
        "optimize.terminal.x": [0.5, 1.0, 2.0],
        "optimize.inputs.tau_x.upper": [1.0e3, 0.1]}}
    plan = plan_from_raw(raw)
    assert len(plan.unique()) == 6
    outcomes = _run_in_process(plan, tmp_path)
    table = sweep_table(plan, outcomes, open_store(tmp_path, plan.name))
    for _, row in table.iterrows():
        a = row["optimize.terminal.x"]
        if row["optimize.inputs.tau_x.upper"] == 0.1:
            assert row["status"] == "failed" and row["ipopt_status"] != "Solve_Succeeded"
            assert row["folder"].endswith("-failed")
            continue
        assert row["status"] == "ok" and row["ipopt_status"] == "Solve_Succeeded"
        assert row["objective"] == pytest.approx(12 * a**2 / T**3, rel=1e-9)
        assert row["replay_effort"] == pytest.approx(12 * a**2 / T**3, rel=1e-3)
        assert row["replay_terminal_error_max"] < 1e-6
        assert row["ipopt_iterations"] >= 1 and row["constraint_violation"] < 1e-9
        assert row["final_x"] == pytest.approx(a, abs=1e-6)  # the replay's summary row
    # a point folder is the layout of dde optimize (its replay in replay/) and its
    # manifest lists every file: the sweep resumes from it
    store = open_store(tmp_path, plan.name)
    ok = [h for h, oc in outcomes.items() if oc["status"] == "ok"]
    assert len(ok) == 3
    for h in ok:
        folder = tmp_path / "di-opt" / "runs" / h
        assert [p.name for p in folder.iterdir() if p.is_dir()] == ["replay"]
        info = json.loads((folder / "run.json").read_text())
        assert info["spec_hash"] == h and info["complete"] and info["kind"] == "optimization"
        assert {"optimization.h5", "inputs.csv", "replay.yaml", "optimize.json",
                "summary.csv", "replay/trajectory.h5", "replay/run.json"} <= set(info["files"])
        assert store.missing(h) == []
        replay = yaml.safe_load((folder / "replay.yaml").read_text())
        assert replay["controller"]["file"] == "inputs.csv"  # beside it, wherever it is
    # a second pass finds every finished point up to date and solves nothing
    before = {h: (tmp_path / "di-opt" / "runs" / h / "run.json").stat().st_mtime_ns
              for h in ok}
    again = _run_in_process(plan, tmp_path)
    assert all(again[h]["status"] == "ok" for h in ok)
    assert before == {h: (tmp_path / "di-opt" / "runs" / h / "run.json").stat().st_mtime_ns
                      for h in ok}


def test_an_optimize_only_change_is_a_new_point(double_integrator):
    """The point's key covers the optimize: section (not only the experiment's spec_hash),
    and a bad value in it is exit 2 naming the field and the sweep point."""
    from dde.errors import SpecError

    raw = _spec()
    raw["sweep"] = {"parameters": {"optimize.intervals": [8, 16]}}
    plan = plan_from_raw(raw)
    assert len(plan.unique()) == 2
    raw["sweep"] = {"parameters": {"optimize.degree": [3, 0]}}
    with pytest.raises(SpecError) as err:
        plan_from_raw(raw)
    assert err.value.path == "optimize.degree" and "sweep run 1" in str(err.value)


def test_quick_raw_uses_the_sections_quick_keys_and_keeps_the_horizon():
    from dde.optimize.kind import KIND

    raw = {"horizon": {"t_end": 10.0}, "optimize": {"intervals": 50, "quick": {"intervals": 5}}}
    q = KIND.quick(raw)
    assert q["optimize"]["intervals"] == 5 and "quick" not in q["optimize"]
    assert q["horizon"]["t_end"] == 10.0 and raw["optimize"]["intervals"] == 50


PENDULUM = {
    "name": "pendulum-transfer", "model": {"name": "pendulum"},
    "formulation": {"method": "lambda_dot", "alpha": 5.0, "beta": 5.0},
    "horizon": {"t_end": 2.0, "dt": 0.01},
    "solver": {"method": "cvodes_bdf", "rtol": 1e-10, "atol": 1e-12},
    "outputs": {"rerun": False},
    "optimize": {"scheme": "radau", "degree": 3, "intervals": 12,
                 "inputs": {"tau_x": {"shape": "polynomial", "degree": 1, "continuous": True}},
                 "objective": {"effort": {"tau_x": 1.0}},
                 "terminal": {"x": 0.05, "x_dot": 0.0}, "guess": "initial"},
    "sweep": {"name": "pendulum-opt", "parameters": {"optimize.terminal.x": [0.025, 0.05]}},
}


@pytest.mark.parametrize("backend", [{"jobs": 1}, {"dask_local": 1}], ids=["pool", "dask"])
def test_pool_and_dask_sweeps_of_a_pendulum_transfer(tmp_path, backend):
    """Rest-to-rest swing of the pendulum (a registered model, so spawned workers know
    it) by x: 0 → a: in the small-angle regime the minimum effort is quadratic in a, so
    J(2a)/J(a) = 4 up to O(a²); every optimum is replayed within 1e-3 of its end state.
    Dask workers return the flat point folders (no shared file system assumed)."""
    plan = plan_from_raw(PENDULUM)
    res = run_sweep(plan, tmp_path, **backend)
    assert res.ok and res.ran == 2
    assert not res.recompiled  # each replay's own table loop is not a cache miss
    table = read_table(res.folder).sort_values("optimize.terminal.x")
    assert (table["ipopt_status"] == "Solve_Succeeded").all()
    j = table["objective"].to_numpy()
    assert j[1] / j[0] == pytest.approx(4.0, rel=2e-3)
    assert (table["replay_terminal_error_max"] < 1e-3).all()
    for h in table["spec_hash"]:
        assert (Path(res.folder) / "runs" / h / "optimization.h5").is_file()
    again = run_sweep(plan, tmp_path, **backend)
    assert again.ran == 0 and again.cached == 2


def test_dde_optimize_with_overrides_writes_its_own_folder(double_integrator, tmp_path,
                                                           monkeypatch):
    """Like dde run: -s goes to results/<name>+<8 hex of its key>/, the canonical
    results/<name>/ is left alone, and the same overrides find their result again."""
    monkeypatch.chdir(tmp_path)
    spec = tmp_path / "di.yaml"
    spec.write_text(yaml.safe_dump(_spec()))
    runner = CliRunner()
    r = runner.invoke(app, ["optimize", str(spec)])
    assert r.exit_code == 0, r.output
    canonical = tmp_path / "results" / "di-sweep"
    mark = (canonical / "optimize.json").read_text()
    r = runner.invoke(app, ["optimize", str(spec), "-s", "optimize.terminal.x=2.0"])
    assert r.exit_code == 0, r.output
    variants = sorted(p.name for p in (tmp_path / "results").iterdir()
                      if p.name.startswith("di-sweep+"))
    assert len(variants) == 1 and len(variants[0]) == len("di-sweep+") + 8
    info = json.loads((tmp_path / "results" / variants[0] / "optimize.json").read_text())
    assert variants[0].endswith(info["hash"][:8])
    assert info["objective"] == pytest.approx(12 * 4.0 / T**3, rel=1e-9)
    assert (canonical / "optimize.json").read_text() == mark  # untouched
    r = runner.invoke(app, ["optimize", str(spec), "-s", "optimize.terminal.x=2.0"])
    assert r.exit_code == 0 and "up to date" in r.output
    # the API: overrides without out go to their own folder, results honoured
    res = optimize_spec(_spec(), {"optimize.terminal.x": 1.0}, results=tmp_path / "elsewhere")
    assert res.folder.name == f"di-sweep+{res.info['hash'][:8]}"
    assert np.isclose(res.info["objective"], 12 / T**3)


def test_d_bound_figure_draws_from_the_sweep_table_only(tmp_path):
    import pandas as pd

    from dde.figures import REGISTRY

    rows = [{"run": i, "status": "ok", "optimize.bounds.d": json.dumps([-d, d]),
             "objective": 0.005 / d, "replay_effort": 0.005 / d, "ipopt_iterations": 50,
             "replay_position_error": 1e-3 * d}
            for i, d in enumerate((0.22, 0.2, 0.525552))]
    rows.append({"run": 3, "status": "failed", "optimize.bounds.d": json.dumps([-0.1, 0.1]),
                 "objective": 0.02, "replay_effort": np.nan, "ipopt_iterations": 300,
                 "replay_position_error": np.nan})
    folder = tmp_path / "ext-optimal-sfeir-d-bound"
    folder.mkdir()
    pd.DataFrame(rows).to_csv(folder / "sweep.csv", index=False)
    oc = REGISTRY["fig-ext-optimal-d-bound"].draw(tmp_path, tmp_path / "figures")
    png = tmp_path / "figures" / "fig-ext-optimal-d-bound.png"
    assert oc.files == [png] and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    texts = [c.quantity for c in oc.comparisons]
    assert texts[:3] == [f"optimum at d_max = {d:g} m" for d in (0.2, 0.22, 0.525552)]
    assert oc.comparisons[-1].reproduced == "3 of 4"

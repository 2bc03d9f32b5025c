"""The optimize: specs of dde reproduce, solved beside the experiment pool
(pipeline/run/reproduce_optimizations.py)."""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from pipeline.run import reproduce
from pipeline.run.optimize import run_optimization
from pipeline.run.reproduce_optimizations import SideOptimizations

# a minimum-effort swing of the pendulum to x = 0 in 1 s (IPOPT: a few iterations)
OPTIMIZE = {
    "name": "opt-pendulum", "model": {"name": "pendulum"},
    "formulation": {"method": "baumgarte", "alpha": 5.0, "beta": 5.0},
    "initial": {"q": {"x": 0.29552020666133955, "y": -0.955336489125606}},
    "controller": {"type": "constant", "inputs": {"tau_x": 0.0}},
    "horizon": {"t_end": 1.0, "dt": 0.05}, "outputs": {"rerun": False},
    "optimize": {"scheme": "radau", "degree": 3, "intervals": 10,
                 "inputs": {"tau_x": {"shape": "polynomial", "degree": 1, "continuous": True,
                                      "lower": -5.0, "upper": 5.0}},
                 "objective": {"effort": {"tau_x": 1.0}}, "terminal": {"x": 0.0},
                 "guess": "controller"},
}
RUN = {"name": "run-pendulum", "model": {"name": "pendulum"},
       "formulation": {"method": "baumgarte", "alpha": 5.0, "beta": 5.0},
       "initial": {"q": {"x": 0.29552020666133955, "y": -0.955336489125606}},
       "horizon": {"t_end": 0.5, "dt": 0.05}, "outputs": {"rerun": False}}


def _experiments(root: Path) -> None:
    (root / "experiments").mkdir()
    for spec in (OPTIMIZE, RUN):
        (root / "experiments" / f"{spec['name']}.yaml").write_text(yaml.safe_dump(spec))


def test_reproduce_solves_optimizations_beside_the_pool_as_dde_optimize_does(
        tmp_path, monkeypatch):
    """Both specs run; the optimum solved in the side process is the one an in-process
    solve gives, byte for byte (inputs.csv), and its replay reaches the target."""
    _experiments(tmp_path)
    monkeypatch.chdir(tmp_path)
    runs = {Path(p).stem: (status, msg) for p, status, msg in reproduce.run_all(1, False)}
    assert runs["opt-pendulum"][0] == "ran" and runs["run-pendulum"][0] == "ran", runs
    side = (tmp_path / "results" / "opt-pendulum" / "inputs.csv").read_bytes()
    info = json.loads((tmp_path / "results" / "opt-pendulum" / "optimize.json").read_text())
    assert info["success"] and abs(info["replay_terminal_error_max"]) < 1e-3
    # the same spec solved in this process, into another results root
    here = tmp_path / "here"
    _, status, _ = run_optimization(tmp_path / "experiments" / "opt-pendulum.yaml",
                                    False, here)
    assert status == "ran"
    assert (here / "opt-pendulum" / "inputs.csv").read_bytes() == side
    # up to date: a second reproduce solves nothing
    again = {Path(p).stem: s for p, s, _ in reproduce.run_all(1, False)}
    assert again == {"opt-pendulum": "skipped", "run-pendulum": "skipped"}


def test_a_side_process_that_dies_fails_each_of_its_specs(tmp_path, monkeypatch):
    _experiments(tmp_path)
    monkeypatch.chdir(tmp_path)
    side = SideOptimizations([Path("experiments/opt-pendulum.yaml")], False,
                             Path("results"), None)
    side.kill()
    (path, status, msg), = side.results()
    assert path.endswith("opt-pendulum.yaml") and status == "failed"
    assert "ended without a result" in msg and "exit code" in msg
    assert not (tmp_path / "results" / "opt-pendulum").exists()  # killed before it wrote

"""Tiered right-hand sides: the VM first, compiled C when the cost model says it pays,
built in the background, never waited for (``solver.compile: auto``)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dde.simulate import compiled
from tests.helpers import spec

REPO = Path(__file__).resolve().parents[2]
TORQUE = {"type": "constant", "inputs": {"tau_theta": 0.3}}
pytestmark = pytest.mark.usefixtures("compiling")  # the suite turns compilation off


def _wheel(t_end: float, **sections) -> dict:
    return spec("flexible_wheel_2d", t_end=t_end, dt=0.01, controller=TORQUE, **sections)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty compile cache of the test's own, nothing pinned, no candidates left."""
    monkeypatch.setenv("DDE_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(compiled, "_CANDIDATES", {})
    monkeypatch.setattr(compiled, "_LOADED", {})
    compiled.pin(None)
    yield tmp_path / "cache"
    compiled.pin(None)


def _fresh_run(raw: dict):
    """Build and simulate ``raw`` with this process's closed-loop caches emptied."""
    from dde.run import assemble
    from dde.simulate import simulate

    assemble._LOOPS.clear()
    return simulate(assemble.build(raw).experiment)


def test_auto_never_waits_for_gcc(cache, monkeypatch):
    def no_gcc(*a, **k):
        raise AssertionError("gcc ran on the critical path")

    spawned = []
    monkeypatch.setattr(compiled, "_build", no_gcc)
    monkeypatch.setattr(compiled, "_spawn_build", lambda key, f, jac: spawned.append(key))
    traj = _fresh_run(_wheel(2.0))
    assert traj.complete and traj.stats["rhs_tier"] == "vm"
    assert compiled._CANDIDATES, "the wheel's right-hand side is a build candidate"
    cand = next(iter(compiled._CANDIDATES.values()))
    assert cand["evals"] > 0  # the cost model saw the run's evaluations


def test_the_cost_model_decides_from_the_evaluations():
    c = {"n": 2000, "n_jac": 8000, "evals": 0, "jac_evals": 0}
    assert not compiled.worth_building(c)  # never evaluated: nothing to gain
    # 20 later runs × 1e6 evaluations × 2000 ops × 15 ns = 600 s saved > 4 s of gcc
    assert compiled.worth_building({**c, "evals": 1_000_000})
    # a short run: 20 × 2000 × 2000 × 15 ns = 1.2 s saved < 4 s of gcc
    assert not compiled.worth_building({**c, "evals": 2000})
    assert compiled.gcc_seconds(99_000) > 100 * compiled.gcc_seconds(5_600) / 20


def test_a_background_build_is_picked_up_by_the_next_run(cache, monkeypatch, tmp_path):
    monkeypatch.setattr(compiled, "EXPECTED_RUNS", 10**9)  # every candidate pays
    first = _fresh_run(_wheel(1.0))
    assert first.stats["rhs_tier"] == "vm"
    libs = list(cache.glob("dde_*.so"))
    pending = list(cache.glob("dde_*.pending"))
    assert libs or pending, "a build was started"
    for job in pending:  # wait for the detached builder (bounded by its own timeout)
        key = job.stem.removeprefix("dde_")
        subprocess.run([sys.executable, "-m", "dde.simulate.compile_job", key, "1"],
                       cwd=REPO, env={**os.environ}, timeout=600, check=False)
    assert list(cache.glob("dde_*.so"))
    path = tmp_path / "wheel.yaml"
    path.write_text(json.dumps({**_wheel(1.0), "name": "wheel"}))
    subprocess.run([sys.executable, "-c", "from dde.cli.main import main; main()", "run",
                    str(path), "--out", str(tmp_path / "out"), "--no-recording", "-q"],
                   cwd=REPO, env={**os.environ}, check=True, timeout=600)
    assert json.loads((tmp_path / "out" / "run.json").read_text())["rhs_tier"] == "compiled"


def test_a_pinned_sweep_uses_only_its_libraries(cache, monkeypatch):
    compiled.pin(frozenset())  # a sweep that started with an empty cache
    monkeypatch.setattr(compiled, "_build", lambda *a: pytest.fail("pinned: no build"))
    traj = _fresh_run(_wheel(0.5, solver={"compile": "auto"}))
    assert traj.stats["rhs_tier"] == "vm"
    assert compiled.build_worthwhile() == []  # a pinned process starts no builds


@pytest.mark.parametrize("model", ["flexible_wheel_2d", "simplified_3d"])
def test_vm_and_compiled_agree_to_round_off(model, cache):
    raw = spec(model, t_end=2.0, dt=0.01)
    if model == "flexible_wheel_2d":
        raw["controller"] = TORQUE
    else:
        raw["initial"] = {"qdot": {"x": 1.0, "phi": 5.0}}
    trajs = {}
    for mode in ("never", "always"):
        raw["solver"] = {**raw.get("solver", {}), "compile": mode}
        trajs[mode] = _fresh_run(raw)
    assert trajs["never"].stats["rhs_tier"] == "vm"
    assert trajs["always"].stats["rhs_tier"] == "compiled"
    a, b = trajs["never"].state, trajs["always"].state
    scale = np.maximum(np.abs(a).max(axis=0), 1.0)
    assert np.max(np.abs(a - b) / scale) <= 1e-12

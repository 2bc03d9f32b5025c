"""The results namespace has kinds and owners: a run replaces only its own result,
never a sweep, the reproduced figures, or another spec's complete result."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import yaml

WHEEL = {"model": {"name": "flexible_wheel_2d"}, "horizon": {"t_end": 0.2, "dt": 0.05},
         "outputs": {"rerun": False}}


def _tree(folder: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(folder.rglob("*")):
        h.update(str(p.relative_to(folder)).encode())
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()


def _spec(workdir: Path, name: str, **extra) -> Path:
    path = workdir / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"name": name, **WHEEL, **extra}))
    return path


def test_a_run_never_replaces_a_sweep(dde, workdir):
    victim = workdir / "results" / "victim-sweep"
    (victim / "runs").mkdir(parents=True)
    (victim / "sweep.yaml").write_text("sweep: {}\n")
    (victim / "sweep.csv").write_text("run,status\n0,ok\n")
    before = _tree(victim)
    res = dde("run", str(_spec(workdir, "victim-sweep")), "-q")
    assert res.exit_code == 2 and "holds a sweep" in res.stderr
    assert _tree(victim) == before


def test_a_run_never_replaces_the_reproduced_figures(dde, workdir):
    figures = workdir / "results" / "figures"
    figures.mkdir(parents=True)
    (figures / "fig-4.2.png").write_bytes(b"\x89PNG\r\n\x1a\nimage")
    before = _tree(figures)
    res = dde("run", str(_spec(workdir, "figures")), "-q")
    assert res.exit_code == 2 and "not a dde result" in res.stderr
    assert _tree(figures) == before


def test_a_run_replaces_only_its_own_result(dde, workdir):
    assert dde("run", str(_spec(workdir, "mine")), "-q").exit_code == 0
    other = workdir / "results" / "mine"
    info = json.loads((other / "run.json").read_text())
    (other / "run.json").write_text(json.dumps({**info, "name": "someone-else"}))
    before = _tree(other)
    res = dde("run", str(_spec(workdir, "mine")), "-q", "--force")
    assert res.exit_code == 2 and "someone-else" in res.stderr
    assert _tree(other) == before


def test_a_failed_run_never_writes_over_a_complete_result_named_like_its_partial(dde, workdir):
    assert dde("run", str(_spec(workdir, "vic-failed")), "-q").exit_code == 0
    victim = workdir / "results" / "vic-failed"
    before = _tree(victim)
    failing = _spec(workdir, "vic", solver={"max_residual": 1e-15},
                    initial={"qdot": {"theta": 5.0, "x": 5.0}, "consistent": False})
    res = dde("run", str(failing), "-q")
    assert res.exit_code == 3
    assert _tree(victim) == before


def test_a_deleted_or_edited_output_makes_the_result_stale(dde, workdir):
    spec = _spec(workdir, "stale")
    assert dde("run", str(spec), "-q").exit_code == 0
    h5 = workdir / "results" / "stale" / "trajectory.h5"
    assert "up to date" in dde("run", str(spec)).stdout
    h5.unlink()
    res = dde("run", str(spec))
    assert res.exit_code == 0 and "up to date" not in res.stdout and h5.is_file()
    with open(h5, "r+b") as f:  # a flipped byte
        f.seek(200)
        byte = f.read(1)
        f.seek(200)
        f.write(bytes([byte[0] ^ 1]))
    assert "up to date" not in dde("run", str(spec)).stdout


def test_an_edited_heightmap_changes_the_spec_hash(workdir):
    import numpy as np

    from dde.run.assemble import resolve

    grid = workdir / "ground.npy"
    raw = {"name": "hm", "model": {"name": "flexible_wheel_2d"},
           "terrain": {"type": "heightmap", "file": str(grid), "x_extent": [0, 10],
                       "y_extent": [-1, 1]},
           "horizon": {"t_end": 0.1}}
    np.save(grid, np.zeros((8, 8)))
    before = resolve(raw).spec_hash
    np.save(grid, np.full((8, 8), 0.01))
    assert resolve(raw).spec_hash != before


def test_numbers_are_never_rounded_into_another_meaning():
    import pytest as _pytest

    from dde.errors import SpecError
    from dde.run.assemble import resolve

    base = {"name": "n", "model": {"name": "pendulum"}, "horizon": {"t_end": 0.1}}
    with _pytest.raises(SpecError, match="at least 1e-09"):
        resolve({**base, "solver": {"max_step": 1e-14}})  # would read 0: unbounded
    assert resolve({**base, "solver": {"max_step": 1e-9}}).spec.solver.max_step == 1e-9
    law = {"coordinate": "x", "kp": 1.0, "desired": {
        "type": "schedule", "times": [0.5], "values": [1.0], "transition": 1e-300}}
    from dde.run.assemble import build

    with _pytest.raises(SpecError, match="transition"):
        build({**base, "controller": {"type": "pd", "laws": {"tau_x": law}}})

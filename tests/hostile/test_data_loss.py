"""The data-loss cases of the attack: a SIGINT at every phase of a run, name collisions
between result kinds, stale results (docs/reliability.md). Cheap: a 0.1 s pendulum."""

from __future__ import annotations

import hashlib
import json
import signal
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from dde.cli.main import app
from tests.hostile.corpus import PEND, WHEEL

NAME = PEND["name"]


def dde(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def tree(folder: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(folder.rglob("*")):
        h.update(str(p.relative_to(folder)).encode())
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()


def complete(folder: Path) -> bool:
    """A complete result: run.json lists every output with its checksum, all present."""
    info = json.loads((folder / "run.json").read_text())
    return info["complete"] and all(
        hashlib.sha256((folder / f).read_bytes()).hexdigest() == c
        for f, c in info["files"].items())


def _interrupt_then(original):
    """``original`` preceded by a real SIGINT to this process (its Python handler raises
    KeyboardInterrupt at once, as a Ctrl-C would)."""
    def hooked(*args, **kwargs):
        signal.raise_signal(signal.SIGINT)
        return original(*args, **kwargs)
    return hooked


PHASES = {  # phase -> (module, function) interrupted on entry
    "build": ("dde.run.assemble", "_assemble"),
    "integrate": ("dde.simulate.run", "integrate_segment"),
    # the HDF5 file is written while the run integrates (issue 34), its attributes last
    "stream-hdf5": ("dde.io.stream", "TrajectoryStream.append"),
    "write-hdf5": ("dde.io.stream", "publish_stream"),
    "write-recording": ("dde.io.recording", "write_recording"),
    "write-table": ("dde.run.single", "write_summary"),
    "publish": ("dde.io.store", "_renameat2"),
}


@pytest.mark.parametrize("phase", sorted(PHASES))
def test_sigint_at_every_phase_exits_130_and_keeps_a_complete_result(phase, tmp_path,
                                                                      monkeypatch):
    import importlib

    monkeypatch.chdir(tmp_path)
    spec = tmp_path / "s.yaml"
    spec.write_text(yaml.safe_dump({**PEND, "outputs": {"rerun": True}}))
    assert dde("run", spec, "-q").exit_code == 0
    results = tmp_path / "results"
    before = tree(results / NAME)
    module, name = PHASES[phase]
    owner = importlib.import_module(module)
    *path, name = name.split(".")
    for part in path:  # a method: TrajectoryStream.append
        owner = getattr(owner, part)
    monkeypatch.setattr(owner, name, _interrupt_then(getattr(owner, name)))
    if phase == "build":  # the experiment is assembled afresh (not from this process' cache)
        spec.write_text(yaml.safe_dump({**PEND, "outputs": {"rerun": True},
                                        "model": {"name": "pendulum", "params": {"m": 2.0}}}))
    res = dde("run", spec, "-q", "--force")
    assert res.exit_code == 130, (phase, res.exit_code, res.output[-500:])
    assert "interrupted" in res.stderr
    assert sorted(p.name for p in results.iterdir()) == [NAME], "debris left"
    assert tree(results / NAME) == before or complete(results / NAME)
    assert complete(results / NAME)


def _spec(root: Path, name: str, **extra) -> Path:
    path = root / f"{name}.yaml"
    path.write_text(yaml.safe_dump({**PEND, "name": name, **extra}))
    return path


@pytest.mark.parametrize("victim", ["sweep", "figures", "failed"])
def test_a_name_never_replaces_another_kind_of_result(victim, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    results = tmp_path / "results"
    if victim == "sweep":
        folder = results / "victim-sweep"
        (folder / "runs").mkdir(parents=True)
        (folder / "sweep.yaml").write_text("sweep: {}\n")
        (folder / "sweep.csv").write_text("run,status\n0,ok\n")
        attacker, words = _spec(tmp_path, "victim-sweep"), ["sweep"]
    elif victim == "figures":
        folder = results / "figures"
        folder.mkdir(parents=True)
        (folder / "fig-4.2.png").write_bytes(b"\x89PNG\r\n\x1a\nimage")
        attacker, words = _spec(tmp_path, "figures"), ["not a dde result"]
    else:
        assert dde("run", _spec(tmp_path, "vic-failed"), "-q").exit_code == 0
        folder = results / "vic-failed"
        # a failing run named vic: its partial would go to vic-failed/
        attacker = _spec(tmp_path, "vic", solver={"max_residual": 1e-300},
                         initial={"q": PEND["initial"]["q"], "qdot": {"x": 5.0},
                                  "consistent": False})
        words = []
    before = tree(folder)
    res = dde("run", attacker, "-q")
    assert res.exit_code in (2, 3), res.output
    assert all(w in res.stderr for w in words), res.stderr
    assert tree(folder) == before


def test_an_edited_heightmap_and_a_deleted_trajectory_rerun(tmp_path, monkeypatch):
    from dde.run.assemble import resolve
    from dde.spec import load_spec

    monkeypatch.chdir(tmp_path)
    np.save(tmp_path / "ground.npy", np.zeros((6, 6)))
    spec = tmp_path / "hm.yaml"
    spec.write_text(yaml.safe_dump({**WHEEL, "terrain": {
        "type": "heightmap", "file": "ground.npy", "x_extent": [0, 5], "y_extent": [-1, 1]}}))
    before = resolve(load_spec(spec)).spec_hash
    np.save(tmp_path / "ground.npy", np.full((6, 6), 0.01))
    assert resolve(load_spec(spec)).spec_hash != before

    pend = _spec(tmp_path, "stale")
    assert dde("run", pend, "-q").exit_code == 0
    (tmp_path / "results" / "stale" / "trajectory.h5").unlink()
    res = dde("run", pend)
    assert res.exit_code == 0 and "up to date" not in res.stdout
    assert (tmp_path / "results" / "stale" / "trajectory.h5").is_file()


def test_a_symlink_planted_at_the_sweep_lock_is_never_written_through(tmp_path):
    from dde.errors import SpecError
    from dde.io.store import FolderLock

    (tmp_path / "victim.txt").write_text("precious")
    (tmp_path / "sweep").mkdir()
    (tmp_path / "sweep" / ".lock").symlink_to(tmp_path / "victim.txt")
    with pytest.raises(SpecError), FolderLock(tmp_path / "sweep"):
        pass
    assert (tmp_path / "victim.txt").read_text() == "precious"


def test_raising_a_limit_never_changes_the_spec_hash(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    spec = _spec(tmp_path, "limits")
    a = dde("validate", spec).stdout
    b = dde("validate", spec, "-s", "limits.memory_mb=64000", "-s", "limits.steps=1e9").stdout
    assert "spec_hash" in a and a.split("spec_hash")[1] == b.split("spec_hash")[1]

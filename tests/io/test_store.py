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

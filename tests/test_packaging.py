"""The installed package runs the thesis experiments by name from any folder.

dde is built from a copy of the source tree and installed with ``pip install --no-deps
--target <tmp>/site`` (a fresh install beside the venv's dependencies, never into the
venv itself), then run with only that folder on PYTHONPATH from an empty folder
outside the repository: the specs must come from the package data
(``dde/_experiments``, copied by setup.py), not from the checkout.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

# under pytest-xdist one worker runs the whole module: its fixture pip-installs dde
# (~9 s) once
pytestmark = pytest.mark.xdist_group("pip-install-dde")

REPO = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-c", "from dde.cli import main; main()"]
GUARD = 600  # s: a hang guard for each subprocess, not a timing assertion
BUILD = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "pipeline", "experiments")


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(site, empty working folder): dde pip-installed from a copy of the sources."""
    tmp = tmp_path_factory.mktemp("packaging")
    src, site, work = tmp / "src", tmp / "site", tmp / "empty"
    src.mkdir()
    work.mkdir()
    for name in BUILD:
        item = REPO / name
        if item.is_dir():
            shutil.copytree(item, src / name, ignore=shutil.ignore_patterns(
                "__pycache__", "*.egg-info", "build", "_experiments"))
        else:
            shutil.copy(item, src / name)
    cmd = [sys.executable, "-m", "pip", "install", "--no-deps", "--no-input",
           "--disable-pip-version-check", "--target", str(site), str(src)]
    # --no-build-isolation needs setuptools and wheel in the venv; else pip builds in an
    # isolated environment (from the package index)
    out = subprocess.run([*cmd, "--no-build-isolation"], capture_output=True, text=True,
                         timeout=GUARD)
    if out.returncode != 0:
        shutil.rmtree(site, ignore_errors=True)
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=GUARD)
    assert out.returncode == 0, f"pip install failed:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    shutil.rmtree(src)  # nothing of the sources left but the installed package
    return site, work


def _dde(installed: tuple[Path, Path], *args: str) -> subprocess.CompletedProcess:
    site, work = installed
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DDE_DEBUG")}
    env.update(PYTHONPATH=str(site), OPENBLAS_NUM_THREADS="1")
    return subprocess.run([*CLI, *args], cwd=work, env=env, capture_output=True, text=True,
                          timeout=GUARD)


def test_the_package_carries_every_shipped_spec(installed):
    site, _ = installed
    shipped = sorted(p.relative_to(REPO / "experiments") for p in
                     (REPO / "experiments").rglob("*.yaml"))
    packaged = sorted(p.relative_to(site / "dde" / "_experiments") for p in
                      (site / "dde" / "_experiments").rglob("*.yaml"))
    assert packaged == shipped and len(shipped) > 60
    probe = _dde(installed, "list", "experiments")
    assert probe.returncode == 0, probe.stderr
    from dde.spec.thesis import experiments

    listed = [ln.split(":", 1)[0] for ln in probe.stdout.splitlines() if not ln.startswith(" ")]
    assert listed == [name for name, _ in experiments()]
    assert str(site / "dde" / "_experiments") in probe.stdout  # not the checkout's


def test_dde_run_thesis_name_from_an_empty_folder(installed):
    from dde.run.assemble import resolve
    from dde.spec import load_spec

    site, work = installed
    res = _dde(installed, "run", "thesis:fig-4.4-wheel2d-bump", "--no-recording", "-q")
    assert res.returncode == 0, res.stderr
    folder = work / "results" / "fig-4.4-wheel2d-bump"
    info = json.loads((folder / "run.json").read_text())
    assert info["complete"] is True and info["canonical"] is True
    # the very spec of the repository (same code, same spec: same spec_hash)
    assert info["spec_hash"] == resolve(load_spec(
        REPO / "experiments" / "fig-4.4-wheel2d-bump.yaml")).spec_hash
    assert info["provenance"]["git"] == {"commit": "not a git checkout"}
    assert info["provenance"]["invocation"]["spec"] == "thesis:fig-4.4-wheel2d-bump"
    with h5py.File(folder / "trajectory.h5") as f:
        names = [s.decode() if isinstance(s, bytes) else s for s in f["state"].attrs["names"]]
        x = f["state"][:, names.index("x")]
        assert x[-1] > 11.0  # the wheel rolled over the bump at x = 10 (4.18)
        assert abs(f["residuals/nonholonomic"][()]).max() < 1e-6  # and did not slip


def test_show_resolved_prints_a_spec_that_runs_on_its_own(installed):
    site, work = installed
    res = _dde(installed, "show", "--resolved", "thesis:fig-4.4-wheel2d-bump")
    assert res.returncode == 0, res.stderr
    import yaml

    spec = yaml.safe_load(res.stdout)
    assert "extends" not in spec  # fig-4.2's sections merged in
    assert spec["controller"]["type"] == "pd" and spec["terrain"]["type"] == "gaussian"
    (work / "copy.yaml").write_text(res.stdout)
    check = _dde(installed, "validate", "copy.yaml")
    assert check.returncode == 0, check.stderr
    h = res.stdout.splitlines()[1].removeprefix("# spec_hash ")
    assert f"spec_hash {h})" in check.stdout


def test_an_unknown_thesis_name_is_exit_2_with_a_suggestion(installed):
    res = _dde(installed, "run", "thesis:fig-4.4-wheel2d-bmp")
    assert res.returncode == 2
    assert "thesis:fig-4.4-wheel2d-bump" in res.stderr and "Traceback" not in res.stderr
    assert not (installed[1] / "results" / "fig-4.4-wheel2d-bmp").exists()


def test_the_package_carries_the_model_files_and_their_tools(installed):
    """pipeline/models/files/*.yaml (package data) are registered from the installed
    package; dde new model's template is there; dde check model runs from the wheel."""
    site, work = installed
    shipped = sorted(p.name for p in (REPO / "pipeline" / "models" / "files").glob("*.yaml"))
    packaged = sorted(p.name for p in (site / "dde" / "models" / "files").glob("*.yaml"))
    assert packaged == shipped and "double_pendulum.yaml" in packaged
    listed = _dde(installed, "list", "models")
    assert listed.returncode == 0, listed.stderr
    assert "model file dde/models/files/cart_pole.yaml" in listed.stdout  # the package's
    new = _dde(installed, "new", "model", "robot")
    assert new.returncode == 0, new.stderr
    check = _dde(installed, "check", "model", "models/robot.yaml", "-f", "lambda_dot")
    assert check.returncode == 0, check.stdout + check.stderr
    assert "0 failed" in check.stdout

"""The built wheel, alone in a fresh virtual environment, runs the thesis experiments by
name from any folder, and ``import dde`` is dde even beside a user's own ``pipeline.py``.

dde is built as a wheel from a copy of the source tree (``pip wheel --no-deps``), and
installed into a new virtual environment (``python -m venv --without-pip``, then ``pip
--python <venv> install --no-deps <wheel>``): its site-packages holds dde from the wheel
and nothing of the checkout. Its dependencies are this environment's, on the new
environment's path through a ``.pth`` line (a plain path: the editable install's finder
in it is not run, so ``dde`` can only come from the wheel): installing casadi, rerun-sdk,
scipy, ... again from the package index would cost minutes per run of the suite.
``DDE_TEST_WHEEL_FROM_INDEX=1`` installs the wheel with its dependencies from the index
instead (a real first install; minutes). Then, from empty folders outside the
repository, the specs come from the package data (``dde/_experiments``, copied by
setup.py), not from the checkout.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import h5py
import pytest

# under pytest-xdist one worker runs the whole module: its fixture builds and installs the
# wheel (~10-20 s) once
pytestmark = pytest.mark.xdist_group("pip-install-dde")

REPO = Path(__file__).resolve().parents[1]
GUARD = 900  # s: a hang guard for each subprocess, not a timing assertion
BUILD = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "LICENSE", "pipeline",
         "experiments")
FROM_INDEX = os.environ.get("DDE_TEST_WHEEL_FROM_INDEX") == "1"


def _pip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pip", "--no-input",
                           "--disable-pip-version-check", *args], capture_output=True,
                          text=True, timeout=GUARD)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """dde's wheel, built from a copy of the sources."""
    tmp = tmp_path_factory.mktemp("wheel")
    src, dist = tmp / "src", tmp / "dist"
    src.mkdir()
    for name in BUILD:
        item = REPO / name
        if item.is_dir():
            shutil.copytree(item, src / name, ignore=shutil.ignore_patterns(
                "__pycache__", "*.egg-info", "build", "_experiments"))
        else:
            shutil.copy(item, src / name)
    cmd = ["wheel", "--no-deps", "--wheel-dir", str(dist), str(src)]
    # --no-build-isolation needs setuptools >= 77 and wheel in this venv; else pip builds
    # in an isolated environment (from the package index)
    out = _pip(*cmd, "--no-build-isolation")
    if out.returncode != 0:
        out = _pip(*cmd)
    assert out.returncode == 0, f"pip wheel failed:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    (built,) = dist.glob("dde-*.whl")
    return built


@pytest.fixture(scope="module")
def installed(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(site-packages of a fresh venv holding only the wheel, an empty working folder)."""
    tmp = tmp_path_factory.mktemp("venv")
    venv, work = tmp / "venv", tmp / "empty"
    work.mkdir()
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True,
                   timeout=GUARD)
    python = venv / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig."
                                "get_paths()['purelib'])"], capture_output=True, text=True,
                               check=True).stdout.strip())
    args = ["--python", str(python), "install", "--no-input", str(wheel)]
    out = _pip(*(args if FROM_INDEX else [*args, "--no-deps", "--no-index"]))
    assert out.returncode == 0, f"pip install failed:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    if not FROM_INDEX:  # this environment's dependencies, as plain paths (no finders run)
        (site / "zz-dde-test-dependencies.pth").write_text(
            sysconfig.get_paths()["purelib"] + "\n")
    return site, work


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "DDE_DEBUG", "VIRTUAL_ENV")}
    env.update(OPENBLAS_NUM_THREADS="1")
    return env


def _dde(installed: tuple[Path, Path], *args: str, cwd: Path | None = None
         ) -> subprocess.CompletedProcess:
    site, work = installed
    exe = site.parents[2] / "bin" / "dde"  # the wheel's console script in the fresh venv
    return subprocess.run([str(exe), *args], cwd=cwd or work, env=_env(), capture_output=True,
                          text=True, timeout=GUARD)


def test_the_wheel_ships_the_license_and_its_metadata(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        (meta,) = [n for n in names if n.endswith(".dist-info/METADATA")]
        metadata = z.read(meta).decode()
        licenses = [n for n in names if "/licenses/" in n and n.endswith("LICENSE")]
        assert licenses, names[-10:]
        assert "BSD 3-Clause License" in z.read(licenses[0]).decode()
        assert not any(n.startswith("pipeline/") for n in names)  # the package is dde
    assert "License-Expression: BSD-3-Clause" in metadata
    assert "Author: the dde developers" in metadata
    assert "Classifier: Intended Audience :: Science/Research" in metadata


def test_import_dde_beside_a_users_own_pipeline_py(installed, tmp_path):
    """A user's ``pipeline.py`` (common in research code) shadows nothing of dde."""
    site, _ = installed
    (tmp_path / "pipeline.py").write_text('MINE = "the user pipeline"\n')
    python = site.parents[2] / "bin" / "python"
    probe = subprocess.run([str(python), "-c", "import dde, pipeline, dde.run.api; "
                            "print(dde.__file__); print(pipeline.MINE); "
                            "print(dde.__version__, callable(dde.run))"],
                           cwd=tmp_path, env=_env(), capture_output=True, text=True,
                           timeout=GUARD)
    assert probe.returncode == 0, probe.stderr
    where, mine, version = probe.stdout.splitlines()
    assert Path(where).is_relative_to(site) and mine == "the user pipeline"
    assert version.endswith("True")
    # the wheel's dependencies are all there (the metadata's, without extras)
    deps = subprocess.run([str(python), "-c", "import importlib.metadata as m, re; "
                           "reqs = [r for r in m.requires('dde') if 'extra ==' not in r]; "
                           "[m.version(re.split('[ ;<>=~!\\[]', r)[0]) for r in reqs]; "
                           "print(len(reqs))"], cwd=tmp_path, env=_env(), capture_output=True,
                          text=True, timeout=GUARD)
    assert deps.returncode == 0 and int(deps.stdout) >= 10, deps.stderr


def test_dde_run_fig_4_2_from_an_empty_folder(installed, tmp_path):
    res = _dde(installed, "run", "thesis:fig-4.2-wheel2d-flat", "-q", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    folder = tmp_path / "results" / "fig-4.2-wheel2d-flat"
    info = json.loads((folder / "run.json").read_text())
    assert info["complete"] is True and info["canonical"] is True
    assert {"trajectory.h5", "recording.rrd", "summary.csv"} <= {p.name for p in
                                                                 folder.iterdir()}
    assert info["provenance"]["invocation"]["spec"] == "thesis:fig-4.2-wheel2d-flat"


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

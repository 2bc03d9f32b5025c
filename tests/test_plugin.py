"""The example plugin of ``examples/plugin``: models added through the ``dde.models``
entry point group (a Python ModelEntry, ``cart_pole_py``, and a model file the package
ships, ``spring_pendulum``).

The plugin is installed with pip into a temporary ``--target`` folder (never into the
venv), so dde only sees ``cart_pole`` when that folder is on PYTHONPATH: the model
really comes from an installed distribution's entry point, not from dde's own
package. Each dde command runs in a fresh interpreter (entry points are read once
per process).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

# under pytest-xdist one worker runs the whole module: its fixture pip-installs the
# plugin (~8 s) once
pytestmark = pytest.mark.xdist_group("pip-install-plugin")

REPO = Path(__file__).resolve().parents[1]
PLUGIN = REPO / "examples" / "plugin"
SPEC = PLUGIN / "cart_pole.yaml"
CLI = [sys.executable, "-c", "from dde.cli import main; main()"]
GUARD = 600  # s: a hang guard for each subprocess, not a timing assertion


def _env(*paths: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DDE_DEBUG")}
    env["PYTHONPATH"] = os.pathsep.join(str(p) for p in (*paths, REPO))
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    return env


def _dde(*args: str, site: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], cwd=REPO, env=_env(*([site] if site else [])),
                          capture_output=True, text=True, timeout=GUARD)


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``pip install --no-deps --target <tmp>/site`` of a copy of examples/plugin (the
    copy keeps setuptools' build/ and *.egg-info out of the working tree)."""
    tmp = tmp_path_factory.mktemp("plugin")
    src, target = tmp / "src", tmp / "site"
    shutil.copytree(PLUGIN, src, ignore=shutil.ignore_patterns("build", "*.egg-info",
                                                               "__pycache__"))
    cmd = [sys.executable, "-m", "pip", "install", "--no-deps", "--no-input",
           "--disable-pip-version-check", "--target", str(target), str(src)]
    # --no-build-isolation needs a build backend in the venv (setuptools, and wheel for
    # setuptools < 70.1); without one, let pip build in an isolated environment
    out = subprocess.run([*cmd, "--no-build-isolation"], capture_output=True, text=True,
                         timeout=GUARD)
    if out.returncode != 0:
        shutil.rmtree(target, ignore_errors=True)
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=GUARD)
    assert out.returncode == 0, f"pip install failed:\n{out.stdout}\n{out.stderr}"
    assert (target / "dde_cartpole" / "model.py").is_file()
    return target


def _installed_in_venv() -> bool:
    from importlib.metadata import PackageNotFoundError, distribution

    try:
        distribution("dde-cartpole")
    except PackageNotFoundError:
        return False
    return True


def test_listed_only_when_installed(site: Path):
    with_plugin = _dde("list", "models", site=site)
    assert with_plugin.returncode == 0, with_plugin.stderr
    lines = with_plugin.stdout.splitlines()
    assert any(line.startswith("cart_pole_py:") for line in lines), with_plugin.stdout
    assert any(line.startswith("spring_pendulum:") and "plugin dde_cartpole" in line
               for line in lines), with_plugin.stdout  # the model file, through the group
    assert "pendulum:" in with_plugin.stdout  # dde's own models are still there
    assert "BROKEN" not in with_plugin.stdout
    for p in ("m_cart", "m_pole", "mu"):  # every parameter flagged as assumed
        assert any(p in line and "[assumed]" in line for line in lines), p

    if _installed_in_venv():
        pytest.skip("dde-cartpole is installed in the venv itself: cannot check its absence")
    without = _dde("list", "models")
    assert without.returncode == 0, without.stderr
    assert "cart_pole_py" not in without.stdout and "spring_pendulum" not in without.stdout
    assert "pendulum:" in without.stdout


def _run(site: Path, out: Path, *overrides: str):
    from dde.io.hdf5 import read_trajectory

    proc = _dde("run", str(SPEC), "--out", str(out), "--no-recording", "-q",
                *(a for o in overrides for a in ("-s", o)), site=site)
    assert proc.returncode == 0, f"{proc.stdout}\n{proc.stderr}"
    path = out / "trajectory.h5"
    assert path.is_file()
    traj, attrs = read_trajectory(path)
    assert traj.complete
    assert attrs["model"] == "cart_pole_py"
    # the runner stores these as JSON text (pipeline/run/single.py), not as json_attrs
    for key in ("parameters", "metrics"):
        if isinstance(attrs.get(key), str):
            attrs[key] = json.loads(attrs[key])
    return traj, attrs


def _momentum_x(traj, p: dict) -> np.ndarray:
    return ((p["m_cart"] + p["m_pole"]) * traj.column("x_dot")
            + 0.5 * p["m_pole"] * p["l"] * traj.column("theta_dot")
            * np.cos(traj.column("theta")))


def test_free_swing_conserves_energy_and_momentum(site: Path, tmp_path: Path):
    traj, attrs = _run(site, tmp_path / "out", "model.params.mu=0")
    p = attrs["parameters"]
    assert p["mu"] == 0.0
    assert np.all(traj.column("tau_x") == 0.0)
    scale = p["m_pole"] * p["g"] * p["l"]  # J: the pole's potential energy scale
    assert abs(traj.energy[0]) > 0.1 * scale  # the scale is the right size
    balance = traj.energy_balance()
    assert balance is not None
    assert np.max(np.abs(balance)) < 1e-6 * scale
    assert np.max(np.abs(traj.work_dissipated)) < 1e-12  # mu = 0: nothing dissipated
    # x is cyclic: p_x = dT/dx' is conserved (starts at 0: released at rest)
    px = _momentum_x(traj, p)
    v_scale = np.sqrt(p["g"] * p["l"])
    assert np.max(np.abs(px - px[0])) < 1e-6 * (p["m_cart"] + p["m_pole"]) * v_scale
    # it does swing, and stays a small swing about the hanging equilibrium
    theta = traj.column("theta")
    assert theta[0] == pytest.approx(0.2)
    assert theta.min() < -0.15 and np.max(np.abs(theta)) <= 0.2 + 1e-6
    # the cart moves against the pole (p_x = 0), so x is not constant
    assert np.ptp(traj.column("x")) > 1e-3
    assert attrs["metrics"]["momentum_x_drift"] < 1e-6


def test_damped_spec_as_written(site: Path, tmp_path: Path):
    """The spec as shipped (mu = 0.1): energy decreases, and exactly by the dissipated work."""
    traj, attrs = _run(site, tmp_path / "out")
    p = attrs["parameters"]
    assert p["mu"] == pytest.approx(0.1)
    scale = p["m_pole"] * p["g"] * p["l"]
    assert traj.energy[-1] < traj.energy[0] - 1e-6 * scale
    assert np.all(np.diff(traj.work_dissipated) >= -1e-12)
    assert np.max(np.abs(traj.energy_balance())) < 1e-6 * scale


def test_a_model_file_through_the_entry_point_group(site: Path, tmp_path: Path):
    """spring_pendulum (dde_cartpole/spring_pendulum.yaml): its equations print, and it
    runs from a spec that names it, conserving T + U undamped."""
    from dde.io.hdf5 import read_trajectory

    eq = _dde("equations", "spring_pendulum", site=site)
    assert eq.returncode == 0, eq.stderr
    assert "q = (r, theta)" in eq.stdout
    spec = tmp_path / "spring.yaml"
    spec.write_text("name: spring-swing\nmodel: {name: spring_pendulum}\n"
                    "initial: {q: {theta: 0.5}}\nhorizon: {t_end: 2.0, dt: 0.01}\n"
                    "solver: {rtol: 1.0e-10, atol: 1.0e-12, compile: never}\n")
    proc = _dde("run", str(spec), "--out", str(tmp_path / "out"), "--no-recording", "-q",
                site=site)
    assert proc.returncode == 0, f"{proc.stdout}\n{proc.stderr}"
    traj, attrs = read_trajectory(tmp_path / "out" / "trajectory.h5")
    assert attrs["model"] == "spring_pendulum" and traj.complete
    scale = 1.0 * 9.81 * 1.0
    assert np.ptp(traj.column("r")) > 1e-3  # the spring does stretch
    assert np.max(np.abs(traj.energy - traj.energy[0])) < 1e-7 * scale

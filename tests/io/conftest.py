"""Fixtures for the output writers: synthetic trajectories and scenes.

Rerun's usage analytics are switched off once per session, before any test
here creates a recording stream, so test runs (and CI) never phone home.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dde.simulate.trajectory import Trajectory
from tests.helpers import once_per_run


def _rerun_cli() -> str | None:
    """The ``rerun`` CLI of the SDK installed beside this interpreter (pinned version)."""
    beside = Path(sys.executable).with_name("rerun")
    if beside.exists():
        return str(beside)
    return shutil.which("rerun")


@pytest.fixture(scope="session", autouse=True)
def rerun_analytics_disabled(tmp_path_factory: pytest.TempPathFactory) -> None:
    # Rerun also stays silent when CI is set; FORCE_RERUN_ANALYTICS would override it.
    os.environ.pop("FORCE_RERUN_ANALYTICS", None)
    cli = _rerun_cli()
    if cli is None:
        return
    # once per test run: the pytest-xdist workers (make test) would otherwise rewrite
    # rerun's one config file in the home folder at the same moment
    with once_per_run(tmp_path_factory, "rerun-analytics-disabled") as first:
        if first:
            subprocess.run([cli, "analytics", "disable"], check=False, capture_output=True,
                           timeout=120)


@pytest.fixture(scope="session")
def rerun_cli() -> str:
    cli = _rerun_cli()
    if cli is None:
        pytest.skip("the rerun CLI is not installed")
    return cli


def _make_trajectory(n: int = 41, *, full: bool = True, seed: int = 0) -> Trajectory:
    """A synthetic trajectory. ``full`` fills every optional part; the data
    include values that only survive a bit-exact round trip (NaN, ±inf, -0.0,
    subnormals, values that are not round in decimal)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2.0, n)
    state = rng.standard_normal((n, 4))
    if n >= 4:
        state[1, 0] = np.nan
        state[2, 1] = -0.0
        state[3, 2] = np.inf
        state[3, 3] = 5e-324
    traj = Trajectory(
        t=t,
        state=state,
        state_names=["x", "theta", "x_dot", "theta_dot"],
        state_units=["m", "rad", "m/s", "rad/s"],
        inputs=rng.standard_normal((n, 2)),
        input_names=["tau", "u_r"],
        input_units=["N·m", "N"],
    )
    if full:
        traj.multipliers = rng.standard_normal((n, 2))
        traj.multiplier_names = ["lambda_1", "lambda_2"]
        traj.multiplier_units = ["N", "N/m"]
        traj.residuals_holonomic = 1e-12 * rng.standard_normal((n, 1))
        traj.holonomic_names = ["contact_z"]
        traj.holonomic_units = ["m²"]
        traj.residuals_nonholonomic = 1e-9 * rng.standard_normal((n, 2))
        traj.nonholonomic_names = ["roll_x", "roll_y"]
        traj.nonholonomic_units = ["m/s", "rad/s"]
        traj.energy = 3.0 + 1e-6 * rng.standard_normal(n)
        traj.reference = {"x_ref": t / 3.0, "path_ref": np.c_[np.cos(t), np.sin(t)]}
        traj.reference_units = {"x_ref": "m", "path_ref": "m"}
        traj.stats = {"nfev": 1234, "njev": 12, "steps": n, "order_hist": [0, 3, 5]}
        traj.complete = False
        traj.failure = {"t": 1.95, "reason": "step size collapse", "state": [1.0, 2.0]}
        traj.metadata = {"model": "rolling_disk", "parameters": {"m": 1.5, "r": 0.3}}
    return traj


def _make_attrs(created: str = "2026-01-02T03:04:05Z") -> dict:
    return {
        "spec": "model: rolling_disk\nhorizon: 2.0\nnote: 'ünïcode ✓'\n",
        "spec_hash": "9f86d081884c7d65",
        "dde_version": "0.1.0",
        "git_commit": "0123456789abcdef0123456789abcdef01234567",
        "model": "rolling_disk",
        "formulation": "lambda_dot",
        "created": created,
        "nsteps": 40,
        "nfev": 1234,
        "wall_s": 0.125,
        "solver": {"name": "idas", "rtol": 1e-8, "atol": [1e-10, 1e-9]},
        "warm_start": False,
    }


@pytest.fixture
def make_trajectory():
    """Factory: ``make_trajectory(n=41, full=True, seed=0) -> Trajectory``."""
    return _make_trajectory


@pytest.fixture
def make_attrs():
    """Factory: ``make_attrs(created=...) -> dict`` of runner attributes."""
    return _make_attrs

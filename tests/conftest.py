"""Shared fixtures for the spec / CLI / runner tests.

Every test that may write results runs in a temporary working directory holding
copies of the shipped experiment specs (``workdir``), so ``dde run`` writes into
``<tmp>/results`` and never into the repository's own ``results/`` folder.
``hang_guard`` turns a hang into a failure.
"""

from __future__ import annotations

import shutil
import signal
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dde.threads import single_threaded_blas
from tests.helpers import hang_guard as _hang_guard
from tests.helpers import reuse_click_commands

single_threaded_blas()  # as the dde command does (numpy is not loaded yet)
reuse_click_commands()  # one click command per app, not one per CliRunner.invoke

# A shell's background job (``make test &``, nohup) starts with SIGINT ignored and Python
# keeps it ignored: the interrupt tests would then test nothing (and fail). Restore
# Python's own handler, as in an interactive shell.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

REPO = Path(__file__).resolve().parents[1]
EXPERIMENTS = REPO / "experiments"


@pytest.fixture
def workdir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """tmp_path as the working directory, with every shipped spec copied into it."""
    for spec in EXPERIMENTS.glob("*.yaml"):
        shutil.copy(spec, tmp_path / spec.name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture
def dde():
    """``dde(*args) -> click Result``: the CLI invoked in-process (exceptions captured)."""
    from dde.cli.main import app

    runner = CliRunner()

    def invoke(*args):
        cwd = Path.cwd().resolve()
        # results/ is relative to the CWD: never run the CLI inside the repository
        assert cwd != REPO and REPO not in cwd.parents, f"dde invoked with CWD {cwd}"
        return runner.invoke(app, [str(a) for a in args])

    return invoke


@pytest.fixture(scope="session")
def hang_guard():
    """``with hang_guard(seconds[, error]):`` turns a hang into ``error`` (TimeoutError)
    by SIGALRM after ``seconds`` (a guard, not a timing assertion; main thread only).

    Session-scoped, so hypothesis' ``@given`` tests may take it as well.
    """
    return _hang_guard  # tests.helpers.hang_guard

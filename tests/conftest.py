"""Shared fixtures for the spec / CLI / runner tests.

Every test that may write results runs in a temporary working directory holding
copies of the shipped experiment specs (``workdir``), so ``dde run`` writes into
``<tmp>/results`` and never into the repository's own ``results/`` folder.
``hang_guard`` turns a hang into a failure.
"""

from __future__ import annotations

import os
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

# No background gcc builds (solver.compile: auto) while testing, in this process and in
# every dde process it starts: from a cold cache (a fresh clone, CI) the suite started
# ~26 detached gcc builds that cost more CPU than they saved (5 test folders: 191 s of
# CPU cold against 137 s warm and 121 s without). The tests of the compiled tier
# (tests/simulate/test_compiled.py) lift it; DDE_TEST_COMPILE=1 keeps compilation on.
if not os.environ.get("DDE_TEST_COMPILE"):
    os.environ["DDE_NO_COMPILE"] = "1"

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
def compiling(monkeypatch: pytest.MonkeyPatch) -> None:
    """Compilation on for this test and the dde processes it starts (the suite turns it
    off: DDE_NO_COMPILE above)."""
    monkeypatch.delenv("DDE_NO_COMPILE", raising=False)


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

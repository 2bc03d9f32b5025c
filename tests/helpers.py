"""Small helpers shared by tests: build and simulate a spec given as a dict."""

from __future__ import annotations

import contextlib
import copy
import fcntl
import os
import signal
from collections.abc import Iterator
from pathlib import Path

import pytest

from dde.run.assemble import build
from dde.simulate import simulate


def spec(model: str, t_end: float = 1.0, dt: float = 0.01, **sections) -> dict:
    out = {"name": f"test-{model}", "model": {"name": model}, "horizon": {"t_end": t_end, "dt": dt}}
    for k, v in sections.items():
        out[k] = copy.deepcopy(v)
    return out


def wheel_pd_controller() -> dict:
    """The PD law of thesis 4.16 as in Fig. 4.2: kp = 100, kd = 10, θ_d = 0.5 t."""
    return {"type": "pd", "laws": {"tau_theta": {
        "coordinate": "theta", "kp": 100.0, "kd": 10.0,
        "desired": {"type": "ramp", "slope": 0.5}}}}


def _registration(app) -> tuple:
    """What typer builds a click command from: every registered command, group and
    callback (by identity), recursively; a registration made later changes it."""
    def info(i):
        sub = getattr(i, "typer_instance", None)
        return (id(i), id(getattr(i, "callback", None)), _registration(sub) if sub else ())
    return (id(app), tuple(map(info, app.registered_commands)),
            tuple(map(info, app.registered_groups)),
            info(app.registered_callback) if app.registered_callback else ())


def reuse_click_commands() -> None:
    """typer's ``CliRunner.invoke(app, ...)`` rebuilds the click command from the app at
    every call (typer.main.get_command: the signatures of every command read again,
    18 ms for dde's app); the suite invokes the CLI in-process thousands of times. The
    command built for an app is kept while the app's registrations stay the same (a
    click command is reusable: each invocation makes its own context)."""
    import typer.main
    import typer.testing

    if not hasattr(typer.testing, "_get_command"):  # another typer: nothing to reuse
        return
    built: dict = {}

    def get_command(app):
        key = _registration(app)
        if key not in built:
            if len(built) >= 16:
                built.clear()
            built[key] = (app, typer.main.get_command(app))  # the app kept: its id stays its
        return built[key][1]

    typer.testing._get_command = get_command


def run(raw: dict):
    b = build(raw)
    return simulate(b.experiment), b


# `make test` runs the suite on 2 pytest-xdist workers (--dist loadgroup): the tests that
# keep several processes busy at once share one of two groups, so that within a group
# they run one after another, and the two groups run side by side on the two workers
# from the start, the single-process tests filling in around them (docs/testing.md):
# MANY_PROCESSES: local process pools and Dask LocalClusters (test_sweep, test_sweep_store);
# MANY_RUNS: real `dde` processes killed or run at once, and the external Dask cluster
# (test_signals, test_concurrency, test_sweep_remote)
MANY_PROCESSES = pytest.mark.xdist_group("many-processes")
MANY_RUNS = pytest.mark.xdist_group("many-runs")



@contextlib.contextmanager
def once_per_run(factory: pytest.TempPathFactory, name: str) -> Iterator[bool]:
    """``with once_per_run(tmp_path_factory, name) as first:`` yields True to exactly one
    process of a test run, and lets no other in until it is done: a lock and a marker
    in the temporary folder the pytest-xdist workers of one run share (the parent of
    each worker's basetemp; a serial run's own basetemp)."""
    base = factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            done = root / f"{name}.done"
            yield not done.exists()
            done.touch()
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def cpu_seconds(pid: int) -> float:
    """CPU time (user + system) that process ``pid`` has used so far, from /proc."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


CPU_MARGIN = 4.0  # budgets are CPU seconds, times this margin (never wall-clock)


@contextlib.contextmanager
def hang_guard(seconds: float, error: type[Exception] = TimeoutError):
    """``with hang_guard(seconds[, error]):`` turns a hang into ``error`` after
    ``seconds`` × CPU_MARGIN seconds of this process' CPU time (SIGPROF, ITIMER_PROF):
    a guard, not a timing assertion, and blind to other jobs loading the machine (a
    wall-clock limit failed on a loaded CI machine). Main thread only."""
    budget = seconds * CPU_MARGIN

    def _raise(signum, frame):
        raise error(f"did not finish within {budget:g} s of CPU time")

    old = signal.signal(signal.SIGPROF, _raise)
    signal.setitimer(signal.ITIMER_PROF, budget)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, old)


# the model files dde ships (pipeline/models/files/), for the tests that cover every model:
# a shipped spec with the model swapped, or a spec of their own
DIFF_DRIVE_FREE = {"name": "diff-drive-free", "model": {"name": "diff_drive_yaml"},
                   "controller": {"type": "constant",
                                  "inputs": {"tau_phi1": 0.1, "tau_phi2": 0.3}},
                   "horizon": {"t_end": 1.0}}
MODEL_FILES = {
    "pendulum_yaml": ("drift/pendulum-free-lambda_dot.yaml", {"model.name": "pendulum_yaml"}),
    "rolling_disk_yaml": ("drift/disk-free-baumgarte.yaml", {"model.name": "rolling_disk_yaml"}),
    "flexible_wheel_2d_yaml": ("fig-4.4-wheel2d-bump.yaml",
                               {"model.name": "flexible_wheel_2d_yaml"}),
    "diff_drive_yaml": DIFF_DRIVE_FREE,
    "cart_pole": {"name": "cart-pole-swing", "model": {"name": "cart_pole"},
                  "initial": {"q": {"theta": 0.5}}, "horizon": {"t_end": 1.0}},
    "double_pendulum": {"name": "double-pendulum-swing", "model": {"name": "double_pendulum"},
                        "initial": {"q": {"x1": 0.5, "y1": -0.8660254037844386}},
                        "horizon": {"t_end": 1.0}},
}


def spec_and_overrides(spec, overrides: dict) -> tuple:
    """(spec, overrides) of a SPECS value: a shipped spec's path, (path, overrides), or a
    spec dict."""
    if isinstance(spec, dict):
        return spec, overrides
    path, extra = (spec, {}) if isinstance(spec, str) else spec
    return _REPO / "experiments" / path, {**overrides, **extra}


_REPO = Path(__file__).resolve().parents[1]

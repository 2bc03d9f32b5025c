"""A SIGINT while CasADi integrates stops the run (exit 130) instead of being reported as
"rhs failed: KeyboardInterrupt" and retried chunk by chunk (issue 22: a heightmap run
went on for minutes). The moment of the signal is chosen by the child's CPU time, and
the guard against a run that goes on is RLIMIT_CPU: counts, never wall clock."""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from tests.helpers import cpu_seconds
from tests.hostile.corpus import WHEEL

CMD = [sys.executable, "-c", "from dde.cli import main; main()"]
SIGNAL_AT_CPU_S = 6.0  # past start-up, derivation and compilation: integrating
CPU_LIMIT_S = 40  # the full run needs ~100 s of CPU: a run that goes on is killed


@pytest.mark.skipif(not os.path.exists("/proc/self/stat"), reason="needs /proc")
def test_sigint_inside_casadi_stops_a_long_heightmap_run(tmp_path):
    x = np.linspace(0, 20, 200)
    X, Y = np.meshgrid(x, np.linspace(-2, 2, 40), indexing="ij")
    np.save(tmp_path / "hm.npy", 0.05 * np.sin(X) * np.cos(Y))
    spec = {**WHEEL, "name": "hm", "model": {"name": "flexible_wheel_2d",
                                             "params": {"k": 350.0}},
            "terrain": {"type": "heightmap", "file": str(tmp_path / "hm.npy"),
                        "x_extent": [0, 20], "y_extent": [-2, 2]},
            "controller": {"type": "pd", "laws": {"tau_theta": {
                "coordinate": "theta", "kp": 100.0, "kd": 10.0,
                "desired": {"type": "ramp", "slope": 2.0}}}},
            "horizon": {"t_end": 60.0, "dt": 0.01},
            "solver": {"rtol": 1e-10, "atol": 1e-12}}
    (tmp_path / "hm.yaml").write_text(yaml.safe_dump(spec))

    def limits():
        resource.setrlimit(resource.RLIMIT_CPU, (CPU_LIMIT_S, CPU_LIMIT_S))

    log = tmp_path / "log.txt"
    with open(log, "wb") as sink:
        proc = subprocess.Popen(CMD + ["run", "hm.yaml", "-q"], cwd=tmp_path, stdout=sink,
                                stderr=sink, preexec_fn=limits,
                                env={**os.environ, "DDE_DEBUG": ""})
        while proc.poll() is None and cpu_seconds(proc.pid) < SIGNAL_AT_CPU_S:
            time.sleep(0.05)  # polling only; what decides is the child's CPU time
        assert proc.poll() is None, log.read_text()
        proc.send_signal(signal.SIGINT)
        _, status, usage = os.wait4(proc.pid, 0)
    code = os.waitstatus_to_exitcode(status)
    out = log.read_text()
    assert code == 130, (code, out[-800:])
    assert "interrupted" in out
    assert usage.ru_utime + usage.ru_stime < SIGNAL_AT_CPU_S + 5  # stopped, not retried
    results = tmp_path / "results"
    assert not results.exists() or not any(results.iterdir())


def test_an_interrupt_reported_as_an_rhs_failure_is_an_interrupt(monkeypatch):
    """The branch itself: CasADi's RuntimeError naming KeyboardInterrupt is raised as one."""
    from dde.run.assemble import build
    from dde.simulate import integrators

    b = build({**WHEEL, "horizon": {"t_end": 0.1, "dt": 0.01}})
    exp = b.experiment

    class Interrupted:
        def __call__(self, **kwargs):
            raise RuntimeError("Error in Function::call for 'I' [IntegratorInternal]: "
                               "rhs failed: KeyboardInterrupt")

    monkeypatch.setattr(integrators.ca, "integrator", lambda *a, **k: Interrupted())
    exp.loop._cache.clear()
    from dde.simulate.run import simulate

    with pytest.raises(KeyboardInterrupt):
        simulate(exp)
    monkeypatch.undo()
    exp.loop._cache.clear()
    monkeypatch.setattr(integrators.ca, "integrator", lambda *a, **k: _Failing())
    traj = simulate(exp)  # an ordinary failure stays one: the run ends incomplete
    assert not traj.complete and "corrector" in traj.failure["message"]
    monkeypatch.undo()
    exp.loop._cache.clear()


class _Failing:
    def __call__(self, **kwargs):
        raise RuntimeError("CVODES: the corrector convergence failed repeatedly")

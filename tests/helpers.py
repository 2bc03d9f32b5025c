"""Small helpers shared by tests: build and simulate a spec given as a dict."""

from __future__ import annotations

import contextlib
import copy
import signal

from pipeline.run.assemble import build
from pipeline.simulate import simulate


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


def run(raw: dict):
    b = build(raw)
    return simulate(b.experiment), b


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

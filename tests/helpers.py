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


@contextlib.contextmanager
def hang_guard(seconds: float, error: type[Exception] = TimeoutError):
    """``with hang_guard(seconds[, error]):`` turns a hang into ``error`` by SIGALRM
    after ``seconds`` (a guard, not a timing assertion; main thread only)."""

    def _raise(signum, frame):
        raise error(f"did not finish within {seconds} s")

    old = signal.signal(signal.SIGALRM, _raise)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)

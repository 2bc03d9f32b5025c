"""Small helpers shared by tests: build and simulate a spec given as a dict."""

from __future__ import annotations

import copy

from pipeline.build import build
from pipeline.simulate import simulate


def spec(model: str, t_end: float = 1.0, dt: float = 0.01, **sections) -> dict:
    out = {"name": f"test-{model}", "model": {"name": model}, "horizon": {"t_end": t_end, "dt": dt}}
    for k, v in sections.items():
        out[k] = copy.deepcopy(v)
    return out


def run(raw: dict):
    b = build(raw)
    return simulate(b.experiment), b

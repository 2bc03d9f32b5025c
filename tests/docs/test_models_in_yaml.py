"""docs/models-in-yaml.md runs as printed: its model files declare the models they say
(the double pendulum block is the shipped file's equations; the skate moves as its
closed-form solution), and its specs resolve and run."""

from __future__ import annotations

import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml

from dde.mechanics import derive
from dde.models import MODELS
from dde.models.declared import entry_from_data
from dde.run.assemble import build, resolve
from dde.simulate import simulate

REPO = Path(__file__).resolve().parents[2]
PAGE = REPO / "docs" / "models-in-yaml.md"


def blocks() -> list[dict]:
    text = PAGE.read_text()
    return [yaml.safe_load(b) for b in re.findall(r"```yaml\n(.*?)```", text, re.S)]


def _block(name: str) -> dict:
    return next(b for b in blocks() if b.get("name") == name)


def test_the_page_is_linked_from_the_readme():
    assert "docs/models-in-yaml.md" in (REPO / "README.md").read_text()


def test_the_double_pendulum_block_is_the_shipped_model():
    doc = entry_from_data(_block("double_pendulum"), "docs").build(None)
    ship = MODELS["double_pendulum"].build(None)
    f = [ca.Function("f", [s.q, s.qd, s.p], [e.M, e.bias, ca.SX(e.Bu), e.A, e.H])
         for s, e in ((doc, derive(doc)), (ship, derive(ship)))]
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, qd, p = rng.normal(size=4), rng.normal(size=4), rng.uniform(0.5, 2, 5)
        for a, b in zip(f[0](q, qd, p), f[1](q, qd, p), strict=True):
            np.testing.assert_array_equal(np.array(a), np.array(b))


@pytest.mark.parametrize("method", ["baumgarte", "lambda_dot", "differentiated"])
def test_the_skate_moves_on_its_closed_form_circle(method):
    """Unforced, the skate keeps its speed v along the blade and its yaw rate ω: it runs
    on the circle x = (v/ω) sin θ, y = (v/ω)(1 − cos θ), θ = ω t."""
    v, w, t_end = 1.0, 0.7, 10.0
    raw = {"name": "skate-circle", "model": {"define": _block("skate")},
           "formulation": {"method": method},
           "initial": {"qdot": {"x": v, "theta": w}}, "horizon": {"t_end": t_end},
           # docs/models-in-yaml.md, "Accuracy": rtol 1e-12 for 1e-8 over 10 s
           # (measured ≤ 6.9e-10; at rtol 1e-10: 8e-9 to 1.6e-8)
           "solver": {"rtol": 1e-12, "atol": 1e-12, "compile": "never"}}
    tr = simulate(build(raw).experiment)
    assert tr.complete
    th = w * tr.t
    bound = 1e-7 if method == "differentiated" else 1e-8
    np.testing.assert_allclose(tr.column("theta"), th, atol=bound)
    np.testing.assert_allclose(tr.column("x"), v / w * np.sin(th), atol=bound)
    np.testing.assert_allclose(tr.column("y"), v / w * (1 - np.cos(th)), atol=bound)


def test_the_skate_pushed_forward_gains_the_work_of_the_push():
    raw = {"name": "skate-push", "model": {"define": _block("skate")},
           "initial": {"qdot": {"x": 1.0}}, "horizon": {"t_end": 2.0},
           "controller": {"type": "constant", "inputs": {"push": 0.5, "tau_theta": 0.0}},
           "solver": {"rtol": 1e-10, "atol": 1e-12, "compile": "never"}}
    tr = simulate(build(raw).experiment)
    # straight along x: F = m a, v = 1 + (0.5 / 2) t, and the work is ΔT
    np.testing.assert_allclose(tr.column("x_dot"), 1.0 + 0.25 * tr.t, atol=1e-9)
    np.testing.assert_allclose(tr.energy - tr.energy[0], tr.work_input, atol=1e-9)


def test_the_specs_resolve_and_the_lqr_balances():
    specs = [b for b in blocks() if "horizon" in b]
    assert len(specs) >= 2
    for raw in specs:
        resolve(raw)
    upright = next(b for b in specs if b["name"] == "double-pendulum-upright")
    tr = simulate(build({**upright, "solver": {"compile": "never"}}).experiment)
    assert tr.complete
    assert abs(tr.column("x2")[-1]) < 1e-4 and tr.column("y2")[-1] == pytest.approx(2.0)

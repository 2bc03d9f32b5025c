"""``objective.rate`` (∫ w ṙ² dt of a decision signal) and ``back_off`` (the NLP's margin
inside a state bound, the replay held to the bound) of ``dde optimize`` (issue 29: the
minimum-time problem's regularization), against an analytic oracle."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from dde.control.collocation import evaluate_table
from dde.controllers.table import read_table
from dde.errors import SpecError
from dde.optimize.api import optimize as optimize_spec
from tests.optimize.point_masses import double_integrator_spec

T = 2.0


def _spec(**optimize) -> dict:
    opt = {"scheme": "legendre", "degree": 3, "intervals": 64,
           "inputs": {"tau_x": {"shape": "polynomial", "degree": 1, "continuous": True}},
           "objective": {"rate": {"tau_x": 1.0}}, "terminal": {"x": 1.0, "x_dot": 0.0},
           "guess": "initial"}
    opt.update(optimize)
    return double_integrator_spec("di-min-rate", opt, t_end=T)


def _oracle(t):
    """min ∫ τ̇² dt, x: 0 → 1 and ẋ: 0 → 0 in T, τ(0) and τ(T) free: the Euler–Lagrange
    equation makes τ cubic with τ̇(0) = τ̇(T) = 0 (natural ends), so
    τ = 20/T² (1/4 − 3/2 s² + s³), s = t/T, and J* = 120/T⁵."""
    s = t / T
    return 20 / T**2 * (0.25 - 1.5 * s**2 + s**3)


def test_rate_objective_is_the_minimum_rate_transfer(double_integrator, tmp_path,
                                                     monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = optimize_spec(_spec(), out=tmp_path / "opt")
    assert res.info["success"]
    # a continuous piecewise-linear τ: J converges to the cubic's from above as h²
    # (measured: 64 intervals, 2.0e-4 relative)
    j_star = 120 / T**5
    assert j_star <= res.info["objective"] <= j_star * (1 + 1e-3)
    breaks, coef = read_table(tmp_path / "opt" / "inputs.csv")
    t = np.linspace(0, T, 401)
    force = evaluate_table(breaks, coef["tau_x"], t)
    assert np.max(np.abs(force - _oracle(t))) < 2e-2 * np.max(np.abs(_oracle(t)))
    assert res.info["replay_terminal_error_max"] < 1e-6


def test_back_off_keeps_the_nlp_inside_and_holds_the_replay_to_the_bound(
        double_integrator, tmp_path, monkeypatch):
    """The unconstrained optimum peaks at ẋ(T/2) = 1.5625/T = 0.78 m/s; with ẋ ≤ 0.75 and a
    0.05 back-off the NLP keeps ẋ ≤ 0.70 (active) at its collocation points, and the
    refinement judges the replay by the spec's 0.75 (accepted, nothing tightened
    beyond the back-off)."""
    monkeypatch.chdir(tmp_path)
    res = optimize_spec(_spec(bounds={"x_dot": [-10.0, 0.75]}, back_off={"x_dot": 0.05},
                              refine={"tolerance": 1e-6, "rounds": 1}),
                        out=tmp_path / "bo")
    assert res.info["success"]
    with h5py.File(tmp_path / "bo" / "optimization.h5") as f:
        names = json.loads(f["mesh/state"].attrs["names"])
        t = f["collocation/t"][:].ravel()
        st = f["collocation/state"][:].reshape(len(t), -1)
    v = st[:, names.index("x_dot")]
    assert 0.70 - 1e-4 < np.max(v) <= 0.70 + 1e-8
    rec = res.info["refine"]
    assert len(rec) == 1 and rec[0]["accepted"] and rec[0]["replay_excursion_max"] <= 0
    lo, hi = rec[0]["bounds_tightened"][str(names.index("x_dot"))]
    assert (lo, hi) == pytest.approx((-9.95, 0.70))


@pytest.mark.parametrize(("section", "field"), [
    ({"back_off": {"x": 0.1}}, "optimize.back_off.x"),
    ({"bounds": {"x": [0.0, 1.0]}, "back_off": {"x": 0.5}}, "optimize.back_off.x"),
    ({"objective": {"rate": {"tau_y": 1.0}}}, "optimize.objective.rate.tau_y"),
    ({"objective": {"rate": {"tau_x": -1.0}}}, "optimize.objective.rate.tau_x"),
])
def test_bad_rate_and_back_off_name_the_field(double_integrator, tmp_path, section, field):
    with pytest.raises(SpecError) as err:
        optimize_spec(_spec(**section), out=tmp_path / "bad")
    assert err.value.path == field

"""The ``tracking`` objective and the ``residual_bound`` path constraint of ``dde optimize``
(pipeline/optimize/problem.py), each against an analytic oracle."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from dde.errors import SimulationFailure
from dde.optimize.api import optimize as optimize_spec
from tests.optimize.point_masses import point_mass_model


@pytest.fixture
def point_mass_2d():
    with point_mass_model("point_mass_2d", ("x", "y")):
        yield


def _tracking_spec(weight: float, y0: float, t_end: float) -> dict:
    """The mass starts y0 off the reference line (x_r = t, y_r = 0, heading θ_r = 0: the
    y law's set-point, 0); only τ_y is decided; the x law is a plain PD with no gain."""
    law = {"kp": 0.0, "kd": 0.0, "feedforward": 0.0}
    return {
        "name": "pm-tracking", "model": {"name": "point_mass_2d"},
        "formulation": {"method": "differentiated"},
        "initial": {"q": {"x": 0.0, "y": y0}},
        "controller": {"type": "pd", "laws": {
            "tau_x": {**law, "desired": {"type": "ramp", "slope": 1.0}},
            "tau_y": {**law, "desired": 0.0}}},
        "horizon": {"t_end": t_end, "dt": 0.01},
        "solver": {"method": "cvodes_bdf", "rtol": 1e-10, "atol": 1e-12},
        "outputs": {"rerun": False},
        "optimize": {
            "scheme": "legendre", "degree": 3, "intervals": 60,
            "inputs": {"tau_y": {"shape": "polynomial", "degree": 2}},
            "objective": {"effort": {"tau_y": 1.0},
                          "tracking": {"weight": weight, "x": "x_desired", "y": "y_desired",
                                       "theta": "y_desired"}},
            "guess": "initial"}}


def test_tracking_is_the_lq_regulator_of_the_cross_track_error(point_mass_2d, tmp_path,
                                                                monkeypatch):
    """min ∫ (w e² + τ_y²) dt with e = y − y_r, ÿ = τ_y: over a long horizon the optimal
    cost is y0ᵀ P y0 of the algebraic Riccati equation, P₁₁ = √2 w^(3/4), so
    J* = √2 w^(3/4) y0², and the optimal input is the LQR feedback τ_y = −(√w y + √2 w^(1/4) ẏ)
    (at t = 0: −√w y0)."""
    monkeypatch.chdir(tmp_path)
    w, y0, t_end = 4.0, 0.5, 12.0  # decay rate ~ w^(1/4)/√2 ≈ 1/s: e^(-24) left at T
    res = optimize_spec(_tracking_spec(w, y0, t_end), out=tmp_path / "tr")
    assert res.info["success"]
    j_star = np.sqrt(2.0) * w**0.75 * y0**2
    assert res.info["objective"] == pytest.approx(j_star, rel=1e-6)
    with h5py.File(tmp_path / "tr" / "optimization.h5") as f:
        tau0 = f["samples/tau_y"][0]
    assert tau0 == pytest.approx(-np.sqrt(w) * y0, rel=1e-4)
    # the replay (CVODES) recomputes both terms along its own trajectory and reference
    replay_j = res.info["replay_effort"] + res.info["replay_tracking"]
    assert replay_j == pytest.approx(res.info["objective"], rel=1e-3)


def test_tracking_weight_zero_leaves_the_mass_alone(point_mass_2d, tmp_path, monkeypatch):
    """Without the tracking term the minimum-effort input is zero (no terminal target)."""
    monkeypatch.chdir(tmp_path)
    res = optimize_spec(_tracking_spec(0.0, 0.5, 4.0), out=tmp_path / "zero")
    assert res.info["objective"] == pytest.approx(0.0, abs=1e-12)


BETA = 5.0  # Baumgarte gains α = β (critically damped constraint dynamics)
H0 = 1.1**2 - 1.0  # the bob starts 0.1 m outside the unit rod, at rest: H(0) = 0.21 m²


def _pendulum_spec(bound: float) -> dict:
    return {
        "name": "pendulum-residual", "model": {"name": "pendulum"},
        "formulation": {"method": "baumgarte", "alpha": BETA, "beta": BETA},
        "initial": {"q": {"x": 0.0, "y": -1.1}, "consistent": False},
        "horizon": {"t_end": 2.0, "dt": 0.01},
        "solver": {"method": "cvodes_bdf", "rtol": 1e-10, "atol": 1e-12,
                   "max_residual": 1.0},  # the replay starts off the rod on purpose
        "outputs": {"rerun": False},
        "optimize": {
            "scheme": "radau", "degree": 3, "intervals": 32,
            "inputs": {"tau_x": {"shape": "constant"}},
            "objective": {"effort": {"tau_x": 1.0}},
            "residual_bound": bound, "guess": "initial",
            "ipopt": {"max_iter": 100}}}


def test_residual_bound_holds_the_baumgarte_decay_and_fails_below_it(tmp_path, monkeypatch):
    """Baumgarte's Ḧ + 2αḢ + β²H = 0 (α = β, Ḣ(0) = 0) gives H(t) = H0 (1 + βt) e^(−βt)
    whatever the input: a bound above H0 is inactive and the collocated H follows that
    curve; a bound below H(τ₁h) at the first collocation point is infeasible (exit 3,
    the best iterate kept with complete = false)."""
    monkeypatch.chdir(tmp_path)
    res = optimize_spec(_pendulum_spec(0.25), out=tmp_path / "ok")
    assert res.info["success"]
    with h5py.File(tmp_path / "ok" / "optimization.h5") as f:
        names = json.loads(f["mesh/state"].attrs["names"])
        t = f["collocation/t"][:].ravel()
        st = f["collocation/state"][:].reshape(len(t), -1)
    h = st[:, names.index("x")] ** 2 + st[:, names.index("y")] ** 2 - 1.0
    exact = H0 * (1 + BETA * t) * np.exp(-BETA * t)
    assert np.max(np.abs(h - exact)) < 1e-4 * H0  # Radau, h = 0.0625 s (interior points: h^(d+1))
    assert np.max(np.abs(h)) <= 0.25

    with pytest.raises(SimulationFailure) as err:
        optimize_spec(_pendulum_spec(0.2), out=tmp_path / "tight")
    assert err.value.diagnostics["constraint_violation"] > 1e-3
    assert err.value.partial == tmp_path / "tight-failed" and not (tmp_path / "tight").exists()
    with h5py.File(tmp_path / "tight-failed" / "optimization.h5") as f:
        assert not f.attrs["complete"] and not f.attrs["success"]


def test_minimum_time_by_bisection_brackets_the_bang_bang_time(tmp_path, monkeypatch):
    """|τ| ≤ 1, x: 0 → 1 at rest: T* = 2 s (bang-bang, switch at T/2, a mesh point of an
    even uniform mesh, so every T ≥ 2 is feasible and none below). Bisection from
    horizon.t_end = 3 s down to 1 s ends with T within the tolerance above T*, every probe
    below T* failed and every one above solved, and the replay arrives."""
    monkeypatch.chdir(tmp_path)
    spec = {"name": "di-min-time", "model": {"name": "double_integrator_t"},
            "formulation": {"method": "differentiated"}, "horizon": {"t_end": 3.0, "dt": 0.01},
            "solver": {"method": "cvodes_bdf", "rtol": 1e-10, "atol": 1e-12},
            "outputs": {"rerun": False},
            "optimize": {"scheme": "legendre", "degree": 3, "intervals": 10,
                         "inputs": {"tau_x": {"shape": "constant", "lower": -1.0,
                                              "upper": 1.0}},
                         "objective": {"effort": {"tau_x": 1.0}, "time": 1.0},
                         "terminal": {"x": 1.0, "x_dot": 0.0},
                         "final_time": {"free": True, "search": "bisection", "lower": 1.0,
                                        "tolerance": 1e-3},
                         "guess": "initial", "ipopt": {"max_iter": 60}}}
    with point_mass_model("double_integrator_t"):
        res = optimize_spec(spec, out=tmp_path / "bisect")
    assert 2.0 - 1e-9 <= res.info["t_final"] <= 2.0 + 1e-3
    probes = res.info["bisection"]
    assert len(probes) == 1 + int(np.ceil(np.log2(2.0 / 1e-3)))
    for p in probes:
        assert p["success"] == (p["t_final"] >= 2.0 - 1e-9), p
    lo, hi = res.info["bisection_bracket"]
    assert lo < 2.0 <= hi and hi - lo <= 1e-3
    assert res.info["replay_terminal_error_max"] < 1e-6
    with h5py.File(tmp_path / "bisect" / "optimization.h5") as f:
        assert len(json.loads(f.attrs["bisection"])) == len(probes)


@pytest.mark.parametrize(("final_time", "field"), [
    ({"search": "bisection"}, "optimize.final_time.search"),      # not free
    ({"free": True, "search": "golden"}, "optimize.final_time.search"),
    ({"free": True, "search": "bisection", "lower": 5.0}, "optimize.final_time.lower"),
    ({"free": True, "search": "bisection", "tolerance": 0.0}, "optimize.final_time.tolerance"),
])
def test_bad_bisection_sections_name_the_field(point_mass_2d, tmp_path, final_time, field):
    """horizon.t_end = 4 s is the bisection's first time: a lower end above it is refused."""
    from dde.errors import SpecError

    spec = _tracking_spec(1.0, 0.5, 4.0)
    spec["optimize"]["final_time"] = final_time
    with pytest.raises(SpecError) as err:
        optimize_spec(spec, out=tmp_path / "bad")
    assert err.value.path == field
    assert not (tmp_path / "bad").exists()

"""The sfeir_dubins controller: planning (thesis 5.1.2), the corrected speed, path errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dde.controllers import sfeir_dubins as C
from dde.errors import SpecError
from dde.io.summary import summary_row
from dde.planners import sfeir_dubins as planner
from dde.run.assemble import build
from dde.simulate import simulate
from dde.spec import load_spec

EXP = Path(__file__).resolve().parents[2] / "experiments"
UNCORR = EXP / "fig-5.6-sfeir-dubins-uncorrected.yaml"
CORR = EXP / "fig-5.6-sfeir-dubins-corrected.yaml"
THESIS_SCHEDULE = EXP / "fig-5.4-sfeir-thesis-schedule.yaml"


def _raw(path, **over):
    raw = load_spec(path)
    raw["horizon"] = dict(raw["horizon"], **over) if over else raw["horizon"]
    raw["outputs"] = {"hdf5": False, "table": False, "rerun": False}
    return raw


def _run(raw):
    b = build(raw)
    tr = simulate(b.experiment)
    row = summary_row(raw["name"], tr, b.spec_hash,
                      b.experiment.model.metrics(tr, b.experiment.system_parameters()))
    return tr, b, row


@pytest.fixture(scope="module")
def runs():
    """Both 250 s runs of Table 5.2 (about 1.5 s each)."""
    return {name: _run(_raw(path, dt=0.1)) for name, path in
            (("uncorrected", UNCORR), ("corrected", CORR))}


def test_uncorrected_plan_reproduces_thesis_durations(runs):
    p = runs["uncorrected"][1].experiment.params
    assert p["plan_word"] == C.WORDS.index("LSR")  # left first, as in 5.1.2
    assert p["plan_T1"] == pytest.approx(30.4607, abs=2e-3)
    assert p["plan_T2"] == pytest.approx(120.1513, abs=2e-3)
    assert p["plan_T3"] == pytest.approx(p["plan_T1"], rel=1e-9)
    assert p["tau_d_r_t0"] == 50.0
    assert p["tau_d_r_v0"] > 0 > p["tau_d_r_v2"] and p["tau_d_r_v1"] == 0.0
    # the speed predicted from α̇ alone is the straight-line speed the model reaches
    pc = runs["corrected"][1].experiment.params
    assert pc["plan_v_straight"] == pytest.approx(p["plan_v_pred"], rel=1e-4)


def test_corrected_plan_shortens_arcs_by_measured_turn_speed(runs):
    pu = runs["uncorrected"][1].experiment.params
    pc = runs["corrected"][1].experiment.params
    gain = pc["plan_v_turn"] / pc["plan_v_straight"]
    assert gain > 1.2  # the vehicle is much faster in the turns (Fig. 5.6)
    assert pc["plan_T1"] == pytest.approx(pu["plan_T1"] / gain, rel=1e-3)
    assert pc["plan_T2"] == pytest.approx(pu["plan_T2"], abs=0.05)  # straight unchanged
    # the measured turn speed is the one the full run actually reaches in its arcs
    tr = runs["corrected"][0]
    t0, t1 = pc["tau_d_r_t0"], pc["tau_d_r_t1"]
    th = tr.column("theta")
    v = tr.column("x_dot") * np.cos(th) + tr.column("y_dot") * np.sin(th)
    mid = (tr.t > t0 + 8) & (tr.t < t1 - 3)
    assert np.mean(v[mid]) == pytest.approx(pc["plan_v_turn"], rel=2e-3)


def test_uncorrected_misses_by_metres_corrected_lands(runs):
    ru, rc = runs["uncorrected"][2], runs["corrected"][2]
    assert ru["position_error"] > 2.0  # metres
    assert rc["position_error"] < 0.3
    assert rc["orientation_error"] < 0.05
    assert ru["goal_x"] == 10.0 and ru["goal_y"] == 10.0 and ru["arrived"] and rc["arrived"]


def test_constraint_residuals_small_over_250_s(runs):
    for tr, _, row in runs.values():
        assert tr.t[-1] == 250.0
        assert np.max(np.abs(tr.residuals_nonholonomic)) < 1e-6
        assert row["max_abs_N"] < 1e-6


def test_ideal_plan_ends_at_goal(runs):
    for tr, b, _ in runs.values():
        p = b.experiment.params
        k = int(np.argmin(np.abs(tr.t - p["plan_arrival"])))
        plan = {"segments": [{"t0": p[f"plan_t{j}"], "x": p[f"plan_x{j}"],
                              "y": p[f"plan_y{j}"], "h": p[f"plan_h{j}"],
                              "kappa": p[f"plan_k{j}"], "v": p[f"plan_v{j}"]}
                             for j in range(C.N_SEG)]}
        x, y, h = C.plan_pose(plan, p["plan_arrival"] - 1e-9)
        assert (x, y) == pytest.approx((10.0, 10.0), abs=1e-8) and h == pytest.approx(0, abs=1e-9)
        # the recorded reference equals the numeric plan
        xr, yr, _ = C.plan_pose(plan, tr.t[k])
        assert tr.reference["plan_x"][k] == pytest.approx(xr, abs=1e-9)
        assert tr.reference["plan_y"][k] == pytest.approx(yr, abs=1e-9)


def test_planner_is_general_other_word_and_short_horizon():
    """Another goal (word RSR, goal heading −1.2 rad): corrected lands, uncorrected does not."""
    out = {}
    for corr in ("uncorrected", "corrected"):
        raw = _raw(CORR, t_end=170.0, dt=0.1)
        raw["controller"].update({"goal": [8.0, -6.0, -1.2], "d_turn": 0.3, "correction": corr})
        out[corr] = _run(raw)
    assert out["corrected"][1].experiment.params["plan_word"] == C.WORDS.index("RSR")
    assert out["corrected"][2]["position_error"] < 0.05
    assert out["corrected"][2]["orientation_error"] < 0.02
    assert out["uncorrected"][2]["position_error"] > 0.3
    # a horizon that ends before the planned arrival reports no arrival error
    raw = _raw(CORR, t_end=100.0, dt=0.5)
    row = _run(raw)[2]
    assert row["arrived"] is False and np.isnan(row["position_error"])


def test_yaml_numbers_are_the_fit_to_thesis_durations():
    b = build(_raw(UNCORR))
    exp = b.experiment
    ctx = {"model": exp.model, "system": exp.fos.eom.system, "eom": exp.fos.eom,
           "fos": exp.fos, "params": dict(exp.params), "spec": b.spec}
    fit = planner.fit_to_durations(ctx, (10.0, 10.0, 0.0), 50.0, 30.4607, 120.1513)
    c = b.resolved["controller"]
    assert c["alpha_rate"] == pytest.approx(fit["alpha_rate"], abs=1e-5)
    assert c["d_turn"] == pytest.approx(fit["d_turn"], abs=1e-6)


def test_pd_with_thesis_schedule_is_the_uncorrected_law():
    """The plugin produces exactly the pd + schedule law of the Fig. 5.4 spec."""
    a = simulate(build(_raw(UNCORR, t_end=90.0, dt=0.5)).experiment)
    b = simulate(build(_raw(THESIS_SCHEDULE, t_end=90.0, dt=0.5)).experiment)
    for c in ("x", "y", "theta", "d", "alpha"):
        np.testing.assert_allclose(a.column(c), b.column(c), atol=2e-5)


@pytest.mark.parametrize("key, value, field", [
    ("correction", "sometimes", "controller.correction"),
    ("alpha_rate", 3.0, "controller.alpha_rate"),      # would drive backwards
    ("d_turn", -0.1, "controller.d_turn"),
    ("gains", {"kp": 1.0}, "controller.gains.kp"),
    ("bogus", 1, "controller.bogus"),
    ("goal", [1.0, 2.0], "controller.goal"),
])
def test_spec_errors_name_the_field(key, value, field):
    raw = _raw(UNCORR, t_end=1.0)
    raw["controller"][key] = value
    with pytest.raises(SpecError) as exc:
        build(raw)
    assert exc.value.path == field


def test_other_models_refused():
    raw = {"name": "x", "model": {"name": "rolling_disk"}, "horizon": {"t_end": 1.0},
           "controller": {"type": "sfeir_dubins", "alpha_rate": -3.0, "d_turn": 0.1}}
    with pytest.raises(SpecError) as exc:
        build(raw)
    assert exc.value.path == "controller.type"

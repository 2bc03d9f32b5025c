"""The ``table`` controller (pipeline/controllers/table.py): file round trip, the
interpolant against its numeric twin, PD set-point replacement, bad tables (exit 2)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from dde.control.collocation import evaluate_table
from dde.controllers.table import (
    TableController,
    file_digest,
    polynomial,
    read_table,
    write_table,
)
from dde.errors import SpecError
from dde.run.assemble import build

BREAKS = np.array([0.0, 0.5, 1.25, 2.0])
COEF = {"tau_x": np.array([[1.0, 2.0], [3.0, -1.0], [0.5, 0.25]])}


def test_round_trip_keeps_every_digit(tmp_path):
    f = tmp_path / "u.csv"
    digest = write_table(f, BREAKS, COEF)
    assert digest == file_digest(f)
    breaks, coef = read_table(f)
    assert np.array_equal(breaks, BREAKS) and np.array_equal(coef["tau_x"], COEF["tau_x"])


def test_symbolic_interpolant_equals_the_numeric_one():
    t = ca.SX.sym("t")
    inner = list(BREAKS[1:-1])
    t0 = ca.pw_const(t, inner, list(BREAKS[:-1]))
    h = ca.pw_const(t, inner, list(np.diff(BREAKS)))
    c = [ca.pw_const(t, inner, list(COEF["tau_x"][:, j])) for j in range(2)]
    f = ca.Function("u", [t], [polynomial(t, c, t0, h)])
    ts = np.linspace(0, 2.0, 41)
    got = np.array([float(f(v)) for v in ts])
    assert np.allclose(got, evaluate_table(BREAKS, COEF["tau_x"], ts), atol=1e-14)
    assert float(f(3.0)) == pytest.approx(0.75)  # held at the end value after the last row


@pytest.mark.parametrize(("content", "message"), [
    ("a,b\n1,2\n", "t0,t1"),
    ("t0,t1,u_c0\n0,1,2\n2,3,4\n", "contiguous"),
    ("t0,t1,u_c0\n0,1,x\n", "non-numeric"),
    ("t0,t1,u_c1\n0,1,2\n", "c0"),
    ("t0,t1,u\n0,1,2\n", "<signal>_c<j>"),
])
def test_bad_tables_are_spec_errors(tmp_path, content, message):
    f = tmp_path / "bad.csv"
    f.write_text(content)
    with pytest.raises(SpecError) as err:
        read_table(f, "controller.file")
    assert err.value.path == "controller.file" and message in str(err.value)


def test_replay_of_a_setpoint_table_through_a_pd_base(tmp_path, monkeypatch):
    """Sfeir's d loop around a tabulated d_d: the set-point reference is the table."""
    monkeypatch.chdir(tmp_path)
    write_table(tmp_path / "d.csv", np.array([0.0, 1.0, 2.0]),
                {"d_desired": np.array([[0.0, 0.1], [0.1, 0.0]])})
    raw = {"name": "sfeir-table", "model": {"name": "sfeir_flat"},
           "horizon": {"t_end": 2.0, "dt": 0.1},
           "controller": {"type": "table", "file": "d.csv", "base": {
               "type": "pd", "laws": {"tau_d": {"kp": 10000.0, "kd": 800.0,
                                                "feedforward": 0.0}}}}}
    exp = build(raw).experiment
    assert isinstance(exp.controller, TableController)
    ref = exp.loop.function("reference")
    names = list(exp.loop.reference)
    out = ref(1.5, exp.param_vector())
    out = [out] if len(names) == 1 else out
    assert float(out[names.index("d_desired")]) == pytest.approx(0.1)
    bad = dict(raw, controller={"type": "table", "file": "d.csv"})  # no base: no set-point
    with pytest.raises(SpecError) as err:
        build(bad)
    assert err.value.path == "controller.file"
    wrong = dict(raw, controller={**raw["controller"], "digest": "0" * 64})
    with pytest.raises(SpecError) as err:
        build(wrong)
    assert err.value.path == "controller.digest"


def test_outside_base_hands_the_set_point_back(tmp_path, monkeypatch):
    """``outside: base``: the tabulated d_d on [1, 2] s only, the base law's own set-point
    (a 0.2 m constant) before and after; ``hold`` keeps the table's end values."""
    monkeypatch.chdir(tmp_path)
    write_table(tmp_path / "d.csv", np.array([1.0, 1.5, 2.0]),
                {"d_desired": np.array([[0.0, 0.1], [0.1, -0.1]])})
    base = {"type": "pd", "laws": {"tau_d": {"kp": 10000.0, "kd": 800.0, "feedforward": 0.0,
                                             "desired": 0.2}}}

    def d_desired(outside):
        raw = {"name": "sfeir-table", "model": {"name": "sfeir_flat"},
               "horizon": {"t_end": 3.0, "dt": 0.1},
               "controller": {"type": "table", "file": "d.csv", "base": base,
                              **({"outside": outside} if outside else {})}}
        exp = build(raw).experiment
        ref, names = exp.loop.function("reference"), list(exp.loop.reference)
        out = []
        for t in (0.5, 1.25, 1.75, 2.5):
            v = ref(t, exp.param_vector())
            v = [v] if len(names) == 1 else v
            out.append(float(v[names.index("d_desired")]))
        return out

    assert d_desired("base") == pytest.approx([0.2, 0.05, 0.05, 0.2])
    assert d_desired("hold") == pytest.approx([0.0, 0.05, 0.05, 0.0])
    assert d_desired(None) == d_desired("hold")
    with pytest.raises(SpecError) as err:
        build({"name": "x", "model": {"name": "sfeir_flat"}, "horizon": {"t_end": 1.0},
               "controller": {"type": "table", "file": "d.csv", "base": base,
                              "outside": "zero"}})
    assert err.value.path == "controller.outside"


def test_the_set_point_rate_is_exact_at_both_ends_of_the_span(tmp_path):
    """Issue 30: the logged τ_d at t = 0 and t = T of a replay is the law's value (the
    clipped local time once had a derivative of 0.5 there), to 1e-9."""
    c = np.array([[0.02, 0.3], [0.32, -0.1]])
    write_table(tmp_path / "d.csv", np.array([0.0, 0.5, 1.0]), {"d_desired": c})
    kp, kd = 10000.0, 800.0
    raw = {"name": "sfeir-table", "model": {"name": "sfeir_flat"},
           "horizon": {"t_end": 1.0, "dt": 0.1},
           "controller": {"type": "table", "file": str(tmp_path / "d.csv"), "base": {
               "type": "pd", "laws": {"tau_d": {"kp": kp, "kd": kd, "feedforward": 0.0}}}}}
    exp = build(raw).experiment
    from dde.simulate import simulate

    traj = simulate(exp)
    d, dd, tau = traj.column("d"), traj.column("d_dot"), traj.column("tau_d")
    law0 = kp * (c[0, 0] - d[0]) + kd * (c[0, 1] / 0.5 - dd[0])
    law_end = kp * (c[1, 0] + c[1, 1] - d[-1]) + kd * (c[1, 1] / 0.5 - dd[-1])
    assert tau[0] == pytest.approx(law0, abs=1e-9)
    assert tau[-1] == pytest.approx(law_end, abs=1e-9)
    rate = traj.reference["d_dot_desired"]
    assert rate[0] == pytest.approx(0.6) and rate[-1] == pytest.approx(-0.2)

"""Sfeir's vehicle on flat terrain (thesis 5.1–5.18): derived constraints, statics, physics."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from dde.mechanics import derive
from dde.models import sfeir_flat as sf
from tests.helpers import run, spec

SOLVER = {"method": "cvodes_bdf", "rtol": 1e-10, "atol": 1e-12}


def _pd(alpha_rate=-3.0, d_desired=0.0, kp_d=10000.0):
    return {"type": "pd", "laws": {
        "tau_alpha": {"coordinate": "alpha", "kp": 5.0, "kd": 1.0, "feedforward": 1.0,
                      "desired": {"type": "ramp", "slope": alpha_rate}},
        "tau_d": {"coordinate": "d", "kp": kp_d, "kd": 0.0, "feedforward": 0.0,
                  "desired": d_desired}}}


def _step(d_turn, t_step=15.0, width=1.0):
    return {"type": "schedule", "initial": 0.0, "times": [t_step], "values": [d_turn],
            "transition": width}


@pytest.fixture(scope="module")
def system():
    s = sf.build()
    return s, derive(s)


def test_constraints_derived_from_wheel_centres_are_corrected_5_12(system):
    """5.8–5.10 combined as in 5.12 give θ̇ cos²β − φ̇ sin β (the printed + sign is wrong)."""
    s, e = system
    f = ca.Function("N", [s.q, s.qd, s.p], [e.N])
    rng = np.random.default_rng(3)
    p = s.parameter_vector()
    for _ in range(5):
        q, qd = rng.normal(size=8), rng.normal(size=8)
        _x, _y, th, be, r, _ph, _d, _al = q
        xd, yd, thd, _bd, _rd, phd, _dd, _ad = qd
        got = np.array(f(q, qd, p)).ravel()
        corrected = [xd * np.cos(th) + yd * np.sin(th) - r * phd,
                     -xd * np.sin(th) + yd * np.cos(th),
                     thd * np.cos(be) ** 2 - phd * np.sin(be)]
        np.testing.assert_allclose(got, corrected, atol=1e-12)
        printed_row3 = thd * np.cos(be) ** 2 + phd * np.sin(be)
        assert abs(got[2] - printed_row3) > 1e-3


def test_mass_matrix_positive_definite(system):
    s, e = system
    M = ca.Function("M", [s.q, s.p], [e.M])
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.normal(size=8) * np.array([1, 1, 1, 0.3, 0.05, 1, 0.3, 1])
        q[4] += 0.17
        assert np.min(np.linalg.eigvalsh(np.array(M(q, s.parameter_vector())))) > 1e-3


def test_rest_compression_matches_spring_balance():
    """Released uncompressed, disk centred and held: r → r_i − (m_b + m_d) g / 2k (a third)."""
    tr, b = run(spec("sfeir_flat", 30.0, 0.05, controller=_pd(alpha_rate=0.0),
                     initial={"q": {"r": 0.25}}, solver=SOLVER))
    p = b.experiment.system_parameters()
    r_static = p["r_i"] - (p["m_b"] + p["m_d"]) * p["g"] / (2 * p["k"])
    assert sf.static_radius(p) == pytest.approx(r_static, rel=1e-15)
    r = tr.column("r")
    assert r.min() < r_static - 0.05  # it really fell and bounced
    assert r[-1] == pytest.approx(r_static, abs=1e-7)
    assert (p["r_i"] - r[-1]) / p["r_i"] == pytest.approx(1 / 3, abs=2e-3)
    for c in ("beta", "d", "x", "theta"):
        assert abs(tr.column(c)[-1]) < 1e-9
    # Newton on the engine's potential gives the same rest state
    st = sf.static_state(p)
    assert st["r"] == pytest.approx(r_static, abs=1e-12) and st["beta"] == 0.0


def test_centred_disk_unstable_without_d_controller():
    """Tilting lowers the disk: an uncontrolled centred disk runs off; kp_d holds it.

    Quasi-statically the disk feels −∂U/∂d = m_d g sin β(d), so it diverges at the
    rate λ = sqrt(g dβ/dd) with β(d) the static tilt (M_dβ = 0 at rest).
    """
    free = {"type": "pd", "laws": {"tau_alpha": {"coordinate": "alpha", "kp": 5.0, "kd": 1.0}}}
    tr, b = run(spec("sfeir_flat", 5.0, 0.01, controller=free,
                     initial={"q": {"d": 1e-4}}, solver=SOLVER))
    t, d = tr.t, tr.column("d")
    assert abs(d[-1]) > 1e-2  # grew by more than 100x in 5 s
    p = b.experiment.system_parameters()
    h = 1e-6
    dbeta = (sf.static_state(p, h)["beta"] - sf.static_state(p, -h)["beta"]) / (2 * h)
    m = (t > 2) & (t < 4.5)
    rate = np.polyfit(t[m], np.log(np.abs(d[m])), 1)[0]
    assert rate == pytest.approx(np.sqrt(p["g"] * dbeta), rel=0.03)
    tr, _ = run(spec("sfeir_flat", 5.0, 0.01, controller=_pd(alpha_rate=0.0),
                     initial={"q": {"d": 1e-4}}, solver=SOLVER))
    assert np.max(np.abs(tr.column("d"))) <= 1e-4 + 1e-9


def test_printed_spin_energy_never_moves_the_vehicle():
    """Erratum 5.6: with ½J_d2(φ̇² + α̇²) the disk spins but the vehicle stays put."""
    raw = spec("sfeir_flat", 10.0, 0.05, controller=_pd(), solver=SOLVER)
    raw["model"]["params"] = {"spin_coupling": 0.0}
    tr, _ = run(raw)
    assert abs(tr.column("alpha_dot")[-1] + 3.0) < 1e-3
    assert np.max(np.abs(tr.column("x"))) < 1e-9
    raw["model"]["params"] = {"spin_coupling": 1.0}
    tr, _ = run(raw)
    assert tr.column("x")[-1] > 0.5  # φ̇ ≈ 0.13·3 rad/s, V ≈ 0.065 m/s


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_phi_dot_rises_when_disk_leaves_centre(sign):
    """Fig. 5.5: in either direction, moving d off the centre raises φ̇ (and turns)."""
    d_turn = 0.4
    tr, _ = run(spec("sfeir_flat", 40.0, 0.05, controller=_pd(d_desired=_step(sign * d_turn)),
                     solver={"rtol": 1e-8, "atol": 1e-10}))
    t, phd = tr.t, tr.column("phi_dot")
    before = phd[(t > 8) & (t < 12)].mean()
    after = phd[t > 35].mean()
    assert after > 1.1 * before
    assert np.sign(tr.column("theta_dot")[-1]) == sign  # d > 0 (left) turns left
    # the steady turn has the static radius predicted from the tilt at that offset
    st = sf.static_state(tr_params(), sign * d_turn, 10000.0)
    v = sf.speed(tr)[-1]
    assert v / abs(tr.column("theta_dot")[-1]) == pytest.approx(st["turning_radius"], rel=1e-3)


def tr_params():
    return sf.build().parameter_defaults()


def test_energy_balance_work_minus_dissipation():
    """E(t) − E(0) = ∫ τ·q̇ dt − ∫ 2D dt to integration tolerance (turn in and out)."""
    sched = {"type": "schedule", "initial": 0.0, "times": [3.0, 8.0], "values": [0.3, -0.2],
             "transition": 0.5}
    tr, b = run(spec("sfeir_flat", 12.0, 0.002, controller=_pd(d_desired=sched), solver=SOLVER))
    p = b.experiment.system_parameters()
    bal = tr.energy_balance()
    assert bal is not None, "engine work quadratures missing"
    scale = np.max(np.abs(tr.work_input)) + np.max(np.abs(tr.work_dissipated))
    assert scale > 1.0 and tr.work_dissipated[-1] > 1e-3  # non-trivial work and damping
    assert np.max(np.abs(bal)) < 1e-7 * scale
    # the model's own 2D = μ(ṙ_r² + ṙ_l²) (5.15) is what the engine dissipates
    from scipy.integrate import simpson

    diss = simpson(sf.dissipation_rate(tr, p), x=tr.t)
    assert diss == pytest.approx(tr.work_dissipated[-1], rel=1e-5)
    work = simpson(sf.input_power(tr), x=tr.t)
    assert work == pytest.approx(tr.work_input[-1], rel=1e-5)
    # and the trapezoid fallback on the output grid agrees to grid accuracy
    assert np.max(np.abs(sf.energy_balance(tr, p))) < 1e-3 * scale


def test_scene_and_metrics():
    tr, b = run(spec("sfeir_flat", 2.0, 0.1, controller=_pd()))
    p = b.experiment.params
    sc = sf.scene(tr, p)
    assert len(sc.rings) == 3 and len(sc) == len(tr.t)
    # wheel centres at heights r_r cos β, r_l cos β: contact points on the ground
    for ring, radius in zip(sc.rings[:2], sf.wheel_radii(tr.column("beta"), tr.column("r"), p),
                            strict=True):
        np.testing.assert_allclose(ring.center[:, 2], radius * np.cos(tr.column("beta")),
                                   atol=1e-12)
    m = sf.metrics(tr, b.experiment.system_parameters())
    assert m["r_static"] == pytest.approx(sf.static_radius(p))
    assert "position_error" not in m  # no Dubins plan in this run

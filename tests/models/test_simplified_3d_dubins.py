"""Simplified 3D model along whole Dubins paths (issue 19, docs/extensions.md): the
contact-midpoint nominal, its linearization and the closed loop's targets."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from dde.analysis import simplified_3d as study
from dde.control.linearize import Linearizer
from dde.models import simplified_3d as S
from dde.run.assemble import build
from dde.simulate import simulate
from dde.spec import load_spec

EXP = Path(__file__).resolve().parents[2] / "experiments"
PARAMS = S.build().parameter_defaults()
DUBINS = {"type": "dubins", "start": [0.0, 0.0, 0.0], "goal": [30.0, 30.0, 0.0], "radius": 6.0,
          "speed": 2.0, "hold": 2.0, "blend": 1.0, "point": "contact_midpoint"}


def test_the_nominal_satisfies_the_dae_through_the_joins():
    """Inputs and multipliers reproduce M q̈ + bias to 1e-8 (here ~1e-14) at every grid
    time, and N1–N3 hold exactly, while the curvature goes 0 → 1/6 → 0 → −1/6."""
    _, nom, _, _ = study.linearization(DUBINS, t_end=26.0, dt=0.05)
    assert np.max(nom.residual) < 1e-8
    assert np.max(nom.constraint_residual) < 1e-12
    q = nom.X[:, :6]
    assert np.ptp(q[:, 4]) > 0.1  # β̄ spans ± the lean of the two arcs
    # the contact midpoint is on the reference: Q = P − z tan β e_n
    t = np.linspace(0.0, 26.0, 521)
    from dde.control.reference import reference_from_spec

    ref = reference_from_spec(DUBINS, t, "r")
    w = q[:, 2] * np.tan(q[:, 4])
    np.testing.assert_allclose(q[:, 0] + w * np.sin(q[:, 3]), ref.x, atol=1e-12)
    np.testing.assert_allclose(q[:, 1] - w * np.cos(q[:, 3]), ref.y, atol=1e-12)


def test_on_a_circle_the_midpoint_nominal_is_the_steady_turn_of_the_inner_circle():
    """Two independent constructions agree: the contact midpoint on a circle of radius R
    is the centre of mass on the circle R − z̄ tan β̄ (:func:`steady_state`, Newton)."""
    _, nom, _, _ = study.linearization({"type": "circle", "radius": 5.0, "speed": 2.0,
                                        "point": "contact_midpoint"}, t_end=1.0)
    z, beta = nom.X[0, 2], nom.X[0, 4]
    r_com = np.hypot(nom.X[0, 0], nom.X[0, 1])
    assert r_com == pytest.approx(5.0 - z * np.tan(beta), abs=1e-12)
    v_com = 2.0 * r_com / 5.0  # same yaw rate, smaller radius
    s = S.steady_state(v_com, 1 / r_com, PARAMS)
    assert z == pytest.approx(s["z"], abs=1e-10)
    assert beta == pytest.approx(s["beta"], abs=1e-10)
    assert np.ptp(nom.X[:, 2]) < 1e-12  # steady


def _experiment(name: str, *over: str):
    b = build(load_spec(EXP / f"{name}.yaml", list(over)))
    return b.experiment


def test_linearization_matches_finite_differences_of_the_nonlinear_closed_loop():
    exp = _experiment("ext-dubins-simplified3d", "horizon.t_end=6")
    ctl, fos = exp.controller, exp.fos
    p = np.array([exp.params[n] for n in fos.parameter_names], float)
    lin = Linearizer(fos)
    for t in (2.0, 2.25, 4.5):  # the blend into the first arc, its middle, the blend out
        k = int(np.argmin(np.abs(ctl.t_grid - t)))
        xb, ub, K = ctl.nominal.X[k], ctl.nominal.U[k], ctl.K[k]

        def f(x, xb=xb, ub=ub, K=K):
            return np.array(lin._f(x, ub - K @ (x - xb), p)[0]).ravel()

        # the nominal is a solution of the formulation's ODE: f(x̄, ū) = dx̄/dt
        dq = np.concatenate([ctl.nominal.X[k, 6:12]])
        np.testing.assert_allclose(f(xb)[:6], dq, atol=1e-12)
        h = 1e-6
        J = np.column_stack([(f(xb + h * e) - f(xb - h * e)) / (2 * h) for e in np.eye(fos.nx)])
        A, B = lin.at(xb, ub, p)
        scale = np.max(np.abs(J))
        np.testing.assert_allclose(A - B @ K, J, atol=1e-6 * scale)


def test_zero_error_straight_line_closed_loop_stays_on_the_nominal(tmp_path):
    """Started exactly on the nominal of a line, the nonlinear closed loop (feedforward
    plus LQR) stays on it: the nominal is an exact solution and the feedback sees 0."""
    spec = yaml.safe_load((EXP / "ext-dubins-simplified3d.yaml").read_text())
    s = S.steady_state(2.0, 0.0, PARAMS)
    spec["controller"]["reference"] = {"type": "line", "speed": 2.0, "point": "contact_midpoint"}
    spec["initial"] = {"q": {"z": s["z"]}, "qdot": {"x": 2.0, "phi": s["phi_dot"]}}
    spec["horizon"] = {"t_end": 5.0, "dt": 0.05}
    spec["solver"] = {"method": "cvodes_bdf", "rtol": 1e-10, "atol": 1e-12}
    exp = build(spec).experiment
    tr = simulate(exp)
    assert tr.complete
    for c in S.COORDS:
        dev = np.max(np.abs(tr.column(c) - tr.reference[f"{c}_desired"]))
        assert dev < 1e-9, (c, dev)
    assert np.max(np.abs(tr.column("x") - 2.0 * tr.t)) < 1e-9


def _run(name: str, *over: str):
    exp = _experiment(name, *over)
    tr = simulate(exp)
    assert tr.complete, tr.failure
    return tr, S.metrics(tr, exp.system_parameters())


def test_dubins_targets_of_issue_19():
    """Cross-track ≤ 0.05 m outside the 1 s after each curvature change, ≤ 0.15 m
    everywhere, endpoint ≤ 0.05 m; the thesis' per-instant nominal on the exact path
    does far worse, and no circle is fitted to a Dubins path."""
    tr, m = _run("ext-dubins-simplified3d")
    assert m["path"] == "general" and "circle_radius" not in m
    assert m["curvature_changes"] == 3
    assert m["max_cross_track_error_settled"] <= 0.05
    assert m["max_cross_track_error"] <= 0.15
    assert m["endpoint_error"] <= 0.05
    assert m["t_arrival"] == pytest.approx(23.7748, abs=1e-4)
    assert m["max_constraint_residual"] < 1e-6
    # what the consistent nominal buys: the exact path with the steady-turn nominal
    _, mu = _run("ext-dubins-simplified3d-unblended")
    assert mu["path"] == "general" and "circle_radius" not in mu
    assert mu["max_cross_track_error"] > 30 * m["max_cross_track_error"]


@pytest.mark.parametrize("flavour, t_end", [("frozen", 26.0), ("riccati", 11.0)])
def test_beta_impulse_on_an_arc_is_rejected_within_6_s(flavour, t_end):
    tr, m = _run("ext-dubins-simplified3d-beta", f"controller.flavour={flavour}",
                 f"horizon.t_end={t_end}")
    assert m["disturbance_times"] == "3.5"
    assert 0 < m["beta_recovery_1"] <= 6.0
    eb = tr.column("beta") - tr.reference["beta_desired"]
    assert np.max(np.abs(eb[tr.t > 3.5 + 6.0])) < 0.01
    assert np.max(np.abs(eb)) > 0.39  # the impulse did happen
    if t_end > 24:
        assert m["endpoint_error"] <= 0.05  # and it still reaches the goal

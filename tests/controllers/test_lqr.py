"""LQR tracking controller on the diff drive (thesis 3.2, Figs. 3.3–3.5)."""

from pathlib import Path

import numpy as np
import pytest

from dde.control.linearize import Linearizer
from dde.errors import SpecError
from dde.run.assemble import build
from dde.simulate import simulate
from dde.spec import load_spec

# the repository's spec, whatever the working folder
SPEC = Path(__file__).resolve().parents[2] / "experiments" / "fig-3.3-diffdrive-lqr.yaml"


def _run(**over):
    raw = load_spec(SPEC, [f"{k}={v}" for k, v in over.items()])
    b = build(raw)
    return simulate(b.experiment), b


def test_linearization_matches_finite_differences():
    b = build(load_spec(SPEC, ["horizon.t_end=2"]))
    fos = b.experiment.fos
    ctrl = b.experiment.controller
    lin = Linearizer(fos)
    p = np.array([b.experiment.params[n] for n in fos.parameter_names])
    x, u = ctrl.nominal.X[10], ctrl.nominal.U[10]
    A, B = lin.at(x, u, p)
    f0 = lambda xx, uu: lin._f(xx, uu, p)[0].full().ravel()  # noqa: E731
    eps = 1e-6
    A_fd = np.column_stack([(f0(x + eps * e, u) - f0(x - eps * e, u)) / (2 * eps)
                            for e in np.eye(len(x))])
    B_fd = np.column_stack([(f0(x, u + eps * e) - f0(x, u - eps * e)) / (2 * eps)
                            for e in np.eye(len(u))])
    np.testing.assert_allclose(A, A_fd, atol=1e-6)
    np.testing.assert_allclose(B, B_fd, atol=1e-6)
    # along() is the same Jacobian at every sample
    _, As, Bs = lin.along(ctrl.nominal.X, ctrl.nominal.U, p)
    np.testing.assert_allclose(As[10], A, atol=1e-12)
    np.testing.assert_allclose(Bs[10], B, atol=1e-12)


def test_nominal_is_dynamically_consistent():
    b = build(load_spec(SPEC, ["horizon.t_end=5"]))
    nom = b.experiment.controller.nominal
    assert np.max(nom.residual) < 1e-9  # inputs + multipliers reproduce M q̈ + bias exactly
    assert np.max(nom.constraint_residual) < 1e-9  # nominal satisfies H and N


@pytest.mark.parametrize("flavour", ["frozen", "riccati"])
def test_tracks_the_dubins_path(flavour):
    tr, b = _run(**{"controller.flavour": flavour})
    m = b.experiment.model.metrics(tr, b.experiment.system_parameters())
    assert m["max_lateral_error"] < 0.1
    xc = 0.5 * (tr.column("x1") + tr.column("x2"))
    yc = 0.5 * (tr.column("y1") + tr.column("y2"))
    assert np.hypot(xc[-1] - 10.0, yc[-1] - 10.0) < 0.05  # ends at the goal
    assert np.max(np.abs(tr.residuals_nonholonomic)) < 1e-6
    assert np.max(np.abs(tr.residuals_holonomic)) < 1e-6


def test_linear_and_nonlinear_agree_as_in_fig_3_5():
    tr, _ = _run()
    xn = 0.5 * (tr.column("x1") + tr.column("x2"))
    xl = 0.5 * (tr.reference["linear_x1"] + tr.reference["linear_x2"])
    yn = 0.5 * (tr.column("y1") + tr.column("y2"))
    yl = 0.5 * (tr.reference["linear_y1"] + tr.reference["linear_y2"])
    assert np.max(np.hypot(xn - xl, yn - yl)) < 0.3


def test_frozen_gains_use_the_controllable_subspace():
    b = build(load_spec(SPEC, ["horizon.t_end=2"]))
    ctrl = b.experiment.controller
    c = ctrl.controllable_dim
    assert c is not None and np.all(c >= 2) and np.all(c < b.experiment.fos.nx)
    names = b.experiment.fos.state_names
    K = ctrl.K
    for s in ("lambda_1", "phi1"):  # excluded states get no feedback
        assert np.all(K[:, :, names.index(s)] == 0)


def test_bad_weights_are_spec_errors():
    with pytest.raises(SpecError, match="controller.Q.nonexistent"):
        build(load_spec(SPEC, ["controller.Q.nonexistent=1"]))
    with pytest.raises(SpecError, match="controller.flavour"):
        build(load_spec(SPEC, ["controller.flavour=magic"]))

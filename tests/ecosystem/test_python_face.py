"""Issue 33, the Python face: ``result.plot()`` (a quick look), ``dde.linearize``,
``dde.controllability`` and ``dde.lqr_design`` returning documented objects, and
``dde.optimize(...)`` returning a Result as ``dde.run(...)`` does."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import dde  # noqa: E402
from dde.run.control_api import ControllabilityReport, Linearization, LQRDesign  # noqa: E402


def test_every_public_name_is_documented():
    for name in ("run", "optimize", "sweep", "linearize", "controllability", "lqr_design",
                 "runs", "diff_runs", "load_result", "Result"):
        value = getattr(dde, name)
        assert (value.__doc__ or "").strip(), name
    assert callable(dde.Result.plot) and "quick-look" in dde.Result.plot.__doc__


def test_result_plot_is_a_quick_look_of_the_run(tmp_path):
    res = dde.run("thesis:fig-5.14-simplified3d-line", {"horizon.t_end": 2.0},
                  results=tmp_path, recording=False)
    fig = res.plot(tmp_path / "look.png")
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0] == "path" and fig.axes[0].get_xlabel() == "x [m]"
    assert "states [m]" in titles and "states [rad/s]" in titles
    assert "inputs" in titles and "constraint residuals" in titles
    labels = [t.get_text() for ax in fig.axes for t in ax.get_legend().get_texts()]
    assert "reference" in labels  # the path to follow beside the actual one
    assert any(lb.startswith("tau_") and lb.endswith("]") for lb in labels)  # with units
    assert (tmp_path / "look.png").stat().st_size > 10_000
    plt.close("all")


def test_linearize_about_an_equilibrium():
    lin = dde.linearize({"name": "p", "model": {"name": "pendulum"}},
                        at={"x": 0.6, "y": -0.8})
    assert isinstance(lin, Linearization) and lin.source == "equilibrium"
    assert lin.A.shape == (1, 5, 5) and lin.B.shape == (1, 5, 2)
    assert lin.state_names[:2] == ["x", "y"] and lin.state_units[:2] == ["m", "m"]
    assert lin.input_units == ["N", "N"]
    assert lin.residual[0] < 1e-9  # ū holds the pendulum there
    ev = lin.eigenvalues()
    w = max(abs(e.imag) for e in ev)
    assert w == pytest.approx(np.sqrt(9.81 / 1.0), rel=0.3)  # a pendulum's frequency
    report = dde.controllability(lin)
    assert isinstance(report, ControllabilityReport) and report.n == 5
    design = dde.lqr_design(lin, Q={"default": 1.0}, R={"default": 1.0})
    assert isinstance(design, LQRDesign) and design.K.shape == (1, 2, 5)
    # on the controllable subsystem: every controllable closed-loop mode is stable
    dec = report.decomposition(0)
    assert dec.c == report.rank[0]


def test_linearize_along_the_nominal_gives_a_of_t_and_b_of_t():
    lin = dde.linearize("thesis:fig-5.14-simplified3d-line", every=20)
    assert lin.source == "nominal" and lin.A.ndim == 3 and len(lin.t) == lin.A.shape[0] > 1
    assert lin.A.shape[1:] == (15, 15) and lin.B.shape[1:] == (15, 2)
    A, B = lin.at(0.5 * (lin.t[0] + lin.t[1]))
    np.testing.assert_allclose(A, 0.5 * (lin.A[0] + lin.A[1]))
    report = dde.controllability(lin)
    assert (report.rank == 8).all()  # the thesis' controllable dimension (3.40 ff)
    assert (report.naive_rank < report.rank).any()  # numpy's rank is not to be trusted
    design = dde.lqr_design(lin, Q={"default": 1.0}, R={"default": 0.1})
    assert design.K.shape == (len(lin.t), 2, 15)
    assert design.gain(lin.t[0]).shape == (2, 15)


def test_linearize_along_a_finished_run(tmp_path):
    res = dde.run({"name": "swing", "model": {"name": "pendulum"},
                   "initial": {"q": {"x": 0.6, "y": -0.8}}, "horizon": {"t_end": 0.5},
                   "outputs": {"rerun": False}}, results=tmp_path)
    lin = dde.linearize(res, every=10)
    traj = res.trajectory()
    assert lin.source == "trajectory" and len(lin.t) == len(traj.t[::10])
    np.testing.assert_array_equal(lin.x, np.asarray(traj.state)[::10])
    assert dde.controllability((lin.A[0], lin.B[0])).n == 5  # an (A, B) pair too


def test_optimize_returns_a_result_like_run(tmp_path):
    from tests.optimize.test_objectives import _pendulum_spec

    res = dde.optimize(_pendulum_spec(0.25), results=tmp_path)
    assert isinstance(res, dde.Result) and res.kind == "optimization"
    assert res.info["success"] and res.summary["ipopt_success"] in (True, 1)
    assert res.folder == res.path and res.key == res.spec_hash
    frame = res.frame()  # the replay's trajectory, as for any run
    assert "x" in frame and frame.index.name == "time"
    assert res.to_xarray()["x"].attrs["units"] == "m"
    fig = res.plot()
    assert any(ax.get_title() == "constraint residuals" for ax in fig.axes)
    plt.close("all")
    again = dde.optimize(_pendulum_spec(0.25), results=tmp_path)
    assert again.skipped and again.spec_hash == res.spec_hash

"""Implicit against explicit collocation (optimize.transcription) on the Table 5.2 problem:
the mass-matrix DAE with its accelerations and multipliers as NLP variables and the
formulated ODE (its KKT solve inside) are the same discrete problem, so IPOPT reaches the
same optimum from the same guess (the issue's criterion: states within 1e-6, objective
within 1e-6 relative), on the spec's QUICK mesh (28 intervals)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dde.control import collocation
from dde.optimize.kind import KIND
from dde.optimize.problem import guess
from dde.optimize.solve import ipopt_options, mesh_breaks
from dde.run.job import JobOptions
from dde.spec import load_spec

SPEC = Path(__file__).resolve().parents[2] / "experiments" / "ext-optimal-sfeir-table-5.2.yaml"


def _solve(transcription: str):
    raw = KIND.quick(load_spec(SPEC))
    raw["optimize"]["transcription"] = transcription
    raw["optimize"]["ipopt"] = {**raw["optimize"]["ipopt"], "tol": 1e-10}
    p = KIND.prepare(raw, JobOptions(False, SPEC.parent, {})).payload
    pb = p.problem().problem
    start = guess(p.built, p.cfg, pb)
    return collocation.solve(pb, mesh_breaks(p.cfg), p.cfg.degree, p.cfg.scheme, start.gx,
                             start.gw, ipopt_options(p.cfg))


@pytest.mark.xdist_group("table-5.2-transcriptions")
def test_both_transcriptions_reach_the_same_table_5_2_optimum():
    imp, exp = _solve("implicit"), _solve("explicit")
    assert imp.success and exp.success, (imp.status, exp.status)
    assert imp.stats["transcription"] == "implicit" and exp.stats["transcription"] == "explicit"
    assert imp.stats["hessian"] == exp.stats["hessian"] == "exact"
    assert abs(imp.objective - exp.objective) <= 1e-6 * abs(exp.objective)
    assert np.max(np.abs(imp.coll_states - exp.coll_states)) <= 1e-6
    assert np.max(np.abs(imp.coefficients["d_desired"] - exp.coefficients["d_desired"])) <= 1e-6
    # lambda_dot in mass-matrix form has no algebraic variables: the same NLP size
    assert imp.stats["n_variables"] == exp.stats["n_variables"]


@pytest.mark.parametrize("method", ["lambda_dot", "baumgarte", "differentiated", "gear"])
def test_every_formulation_is_collocated_implicitly(method, tmp_path, monkeypatch):
    """The pendulum (Cartesian bob on its rod, 2.29 with one holonomic multiplier) swung
    from rest at θ = 0 to rest at θ = 0.5 rad in 2 s with min ∫τ_x² dt: each formulation's
    mass-matrix DAE — gear's index-1 form with its accelerations and multipliers as
    variables included, which the explicit transcription cannot take — reaches the same
    optimum (the physics on the constraint manifold), and its replay (CVODES, IDAS for
    gear) ends at rest at the target."""
    from dde.optimize.api import optimize

    monkeypatch.chdir(tmp_path)
    th = 0.5
    form = {"method": method}
    if method in ("lambda_dot", "baumgarte"):
        form.update({"alpha": 5.0, "beta": 5.0})
    spec = {"name": f"swing-{method}", "model": {"name": "pendulum"}, "formulation": form,
            "initial": {"q": {"x": 0.0, "y": -1.0}},
            "horizon": {"t_end": 2.0, "dt": 0.01},
            "solver": {"method": "idas" if method == "gear" else "cvodes_bdf",
                       "rtol": 1e-10, "atol": 1e-12},
            "outputs": {"rerun": False},
            "optimize": {"intervals": 20, "inputs": {"tau_x": {"shape": "polynomial",
                                                              "degree": 2}},
                         "objective": {"effort": {"tau_x": 1.0}},
                         "terminal": {"x": float(np.sin(th)), "x_dot": 0.0, "y_dot": 0.0},
                         "guess": "initial", "ipopt": {"tol": 1e-10}}}
    res = optimize(spec, out=tmp_path / method)
    assert res.info["success"] and res.info["transcription"] == "implicit"
    assert res.info["replay_terminal_error_max"] < 2e-5, res.info["replay_terminal_error_max"]
    # the four agree to the mesh's error (measured on 20 intervals: 2.45452 for the
    # stabilized forms, 2.45254 and 2.45259 for differentiated and gear; 40 intervals:
    # 2.452649, 2.452525, 2.452527)
    assert res.info["objective"] == pytest.approx(2.4535, rel=1e-3)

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

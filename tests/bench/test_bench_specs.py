"""The specs ``make bench`` runs (pipeline/bench/main.py) are valid: specs the
validator rejects (baumgarte's gamma on the pendulum, which has no velocity
constraints; alpha and beta on the rolling disk, which has no holonomic ones) stopped
``make bench`` at its first case."""

from __future__ import annotations

import pytest

from dde.bench.main import CASES
from dde.errors import SpecError
from dde.run.assemble import resolve


@pytest.mark.parametrize("name", sorted(CASES))
def test_every_bench_case_resolves(name):
    spec = CASES[name][0]
    resolve({**spec, "solver": {"method": "cvodes_bdf", "rtol": 1e-8, "atol": 1e-10,
                                "compile": "always"}})


def test_the_validator_still_rejects_gamma_on_the_pendulum():
    """The reason for the fix above: the same case with gamma is exit 2, naming the key."""
    spec = {**CASES["pendulum"][0]}
    spec["formulation"] = {**spec["formulation"], "gamma": 5.0}
    with pytest.raises(SpecError) as err:
        resolve(spec)
    assert err.value.path == "formulation.gamma"

"""Harness: every registered model × every formulation that applies, through the whole
engine (spec → resolve → derive → formulate → close the loop → integrate 1 s), by the
public checker of ``dde check model`` (pipeline/cli/model_check.py: its docstring says
what the two starts are and what each check bounds).

Each pair runs from two starts, both at the model's default pose:

* ``rest``: the default state (default q, q̇ = 0) with zero input, as a spec that names
  only the model would run. Every shipped model rests there, so this checks that the
  default state is consistent and stays so, but its energy balance is 0 = 0.
* ``moving``: the same pose with q̇ = 0.5 (in each coordinate's unit per s) projected
  onto the constraints (``initial.consistent``, the default) and a constant input of
  0.5 on every input. In 1 s W_in reaches 0.06–2.4 J and, in the models that dissipate,
  W_diss 0.25–1.6 J, so a wrong sign or a missing or mis-scaled term of the balance
  fails the test. Checked by mutating a copy of the engine: W_diss halved, W_in negated
  or E = T without U fail every moving case where that term is nonzero; a 0.1 % error
  in the Ṅ bias fails the Baumgarte-type moving cases of every nonholonomic model.
  Drift that only grows slowly (a destabilizing Baumgarte gain) is not seen in 1 s.

The parametrization is MODELS.names() × FORMULATIONS.names() read when the tests are
collected: a new model (a Python module or a model file) or formulation is covered without
editing this file. A pair that does not apply goes into EXCLUDED with its reason (it shows
as a skip with that reason, never silently); a pair the test skips only for time goes into
REDUCED. A model without constraints or inputs is checked for what it has (the checker
states the rest as notes).
"""

from __future__ import annotations

import numpy as np
import pytest

from dde.cli.model_check import STARTS, T_END, run_case
from dde.mechanics.formulations import FORMULATIONS
from dde.models import MODELS
from dde.terrain import terrain_from_spec

# (model, formulation) pairs that do not apply, with the reason. Every registered pair
# was tried and every one applies, so there is none today: gear works for the
# rough-terrain vehicle although its M is singular (gear, like the ODE formulations,
# solves the KKT system and never inverts M). A failure of a pair that does apply is a
# bug to fix, not an entry here.
EXCLUDED: dict[tuple[str, str], str] = {}

# Pairs left out only to keep the suite fast: the 13-coordinate vehicle keeps its
# default formulation (lambda_dot) and gear (the implicit IDAS path, and the one most
# likely to be affected by its singular M). Measured 0.4–1.3 s per run, against
# ≤ 0.3 s for the other models; the six runs left out pass too (measured once).
# The model files that re-declare a Python model (pipeline/models/files/*_yaml.yaml)
# keep their default formulation: their equations and trajectories are the Python
# model's, bit for bit (tests/models/test_declared.py), and the Python model runs here
# under every formulation; all their pairs pass too (measured once).
REDUCED: dict[str, tuple[str, ...]] = {
    "rough_terrain_vehicle": ("lambda_dot", "gear"),
    **{f"{m}_yaml": ("lambda_dot",) for m in ("pendulum", "rolling_disk", "diff_drive",
                                              "flexible_wheel_2d")},
}


def _pairs():
    for model in MODELS.names():
        for method in FORMULATIONS.names():
            for start in STARTS:
                marks = []
                if (model, method) in EXCLUDED:
                    marks.append(pytest.mark.skip(reason=EXCLUDED[model, method]))
                elif model in REDUCED and method not in REDUCED[model]:
                    marks.append(pytest.mark.skip(
                        reason=f"runtime budget: {model} runs only {REDUCED[model]}"))
                yield pytest.param(model, method, start, marks=marks,
                                   id=f"{model}-{method}-{start}")


def _system(model: str):
    entry = MODELS.get(model)
    terrain = terrain_from_spec({"type": "flat"}, "terrain") if entry.uses_terrain else None
    return entry.build(terrain)


@pytest.mark.parametrize(("model", "method", "start"), list(_pairs()))
def test_model_runs_and_closes_the_energy_balance(model, method, start, hang_guard):
    system = _system(model)
    with hang_guard(120.0):
        findings, tr = run_case({"name": model}, method, start, system)

    failed = [f.line() for f in findings if f.ok is False]
    assert not failed, "\n".join(failed)
    assert tr is not None and tr.complete
    assert tr.t[-1] == pytest.approx(T_END)
    assert tr.metadata["formulation"] == method
    checks = {f.check for f in findings if f.ok}
    assert "energy balance" in checks
    if system.holonomic or system.nonholonomic:
        assert "constraint residuals" in checks
    if start == "moving":  # the moving start really exercises the balance
        E = tr.energy
        assert np.max(np.abs(E - E[0])) > 1e-3
        if tr.input_names:
            assert np.max(np.abs(tr.work_input)) > 1e-3


def test_exclusions_name_registered_pairs():
    """A stale entry (a renamed model or formulation) would exclude nothing."""
    models, methods = set(MODELS.names()), set(FORMULATIONS.names())
    for (model, method), reason in EXCLUDED.items():
        assert model in models and method in methods and reason, (model, method)
    for model, kept in REDUCED.items():
        assert model in models and set(kept) <= methods, model
        assert MODELS.get(model).default_formulation in kept, model

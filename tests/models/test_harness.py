"""Harness: every registered model × every formulation that applies, through the whole
engine (spec → resolve → derive → formulate → close the loop → integrate 1 s).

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
collected: a new model or formulation is covered without editing this file. A pair
that does not apply goes into EXCLUDED with its reason (it shows as a skip with that
reason, never silently); a pair the test skips only for time goes into REDUCED.
"""

from __future__ import annotations

import numpy as np
import pytest

from dde.mechanics.formulations import FORMULATIONS
from dde.models import MODELS
from dde.terrain import terrain_from_spec
from tests.helpers import run, spec

T_END, DT = 1.0, 0.01
RTOL, ATOL = 1e-10, 1e-12
KICK = 0.5  # initial q̇ of every coordinate before the projection (moving start)
TAU = 0.5  # constant value of every input (moving start)

# Relative closure of E(t) − E(0) − W_in(t) + W_diss(t). Measured (rtol 1e-10): rest
# ≤ 4e-16, moving ≤ 2.4e-9 (rolling_disk, baumgarte/yun_sarkar).
BALANCE_RTOL = 1e-6

# max |H|, |N| over the run. rest: the initial projection stops at 1e-13
# (dde.simulate.initial.project_initial), measured ≤ 1.1e-14 after 1 s; bound
# 10 × the projection's tolerance. moving: measured ≤ 2.2e-9 (rolling_disk,
# differentiated) for the ODE formulations and ≤ 1.0e-10 for gear, which keeps H, Ḣ, N
# as algebraic equations solved to the IDAS tolerance; bound ~10 × the measurement.
RESIDUAL_BOUND = {"rest": 1e-12, "moving": 2e-8}
RESIDUAL_BOUND_GEAR = {"rest": 1e-12, "moving": 1e-9}

# (model, formulation) pairs that do not apply, with the reason. Every registered pair
# was tried and every one applies, so there is none today: each model has constraints,
# and gear works for the rough-terrain vehicle although its M is singular (gear, like
# the ODE formulations, solves the KKT system and never inverts M). A failure of a pair
# that does apply is a bug to fix, not an entry here.
EXCLUDED: dict[tuple[str, str], str] = {}

# Pairs left out only to keep the suite fast: the 13-coordinate vehicle keeps its
# default formulation (lambda_dot) and gear (the implicit IDAS path, and the one most
# likely to be affected by its singular M). Measured 0.4–1.3 s per run, against
# ≤ 0.3 s for the other models; the six runs left out pass too (measured once).
REDUCED: dict[str, tuple[str, ...]] = {"rough_terrain_vehicle": ("lambda_dot", "gear")}

STARTS = ("rest", "moving")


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


def _raw(model: str, method: str, start: str) -> dict:
    solver = {"method": "idas" if method == "gear" else "cvodes_bdf",
              "rtol": RTOL, "atol": ATOL,
              # RHS and Jacobian on CasADi's VM: 1 s runs are cheap, and gcc would make the
              # first run of a pair cost seconds (minutes for large Jacobians) on a cold cache
              "compile": "never"}
    sections = {"formulation": {"method": method}, "solver": solver}
    if start == "moving":
        system = _system(model)
        sections["initial"] = {"qdot": {c: KICK for c in system.coordinate_names}}
        sections["controller"] = {"type": "constant",
                                  "inputs": {n: TAU for n in system.input_names}}
    return spec(model, T_END, DT, **sections)


@pytest.mark.parametrize(("model", "method", "start"), list(_pairs()))
def test_model_runs_and_closes_the_energy_balance(model, method, start, hang_guard):
    with hang_guard(120.0):
        tr, _ = run(_raw(model, method, start))

    assert tr.complete, f"stopped early: {tr.failure}"
    assert tr.t[-1] == pytest.approx(T_END) and len(tr.t) == round(T_END / DT) + 1
    assert np.all(np.isfinite(tr.state))
    assert tr.metadata["formulation"] == method

    residuals = [r for r in (tr.residuals_holonomic, tr.residuals_nonholonomic)
                 if r is not None]
    assert residuals, f"{model} has no constraints: add ({model!r}, {method!r}) to EXCLUDED"
    worst = max(float(np.max(np.abs(r))) for r in residuals)
    bound = (RESIDUAL_BOUND_GEAR if method == "gear" else RESIDUAL_BOUND)[start]
    assert worst < bound, f"max constraint residual {worst:.3g} ≥ {bound:g}"

    balance = tr.energy_balance()
    assert balance is not None and np.all(np.isfinite(balance))
    E, w_in, w_diss = tr.energy, tr.work_input, tr.work_dissipated
    # The balance is a sum of E(t), E(0), W_in and W_diss, each integrated or evaluated
    # with an error relative to its own size (rtol): the largest of them sets the
    # attainable closure. |E(0)| is in it because E(t) is an absolute level (a potential
    # m g z at the static height) whose rounding scales with it, not with the change.
    # The 1 J floor makes the bound absolute (1e-6 J) for a model whose energy and work
    # are all ~0 (diff_drive and rolling_disk at rest have E ≡ 0).
    scale = max(abs(E[0]), np.max(np.abs(E - E[0])), np.max(np.abs(w_in)),
                np.max(np.abs(w_diss)), 1.0)
    closure = float(np.max(np.abs(balance))) / scale
    assert closure < BALANCE_RTOL, (
        f"energy balance off by {closure:.3g} relative (scale {scale:.3g} J; "
        f"ΔE {E[-1] - E[0]:.6g}, W_in {w_in[-1]:.6g}, W_diss {w_diss[-1]:.6g})")

    if start == "moving":  # the moving start really exercises the balance
        assert np.max(np.abs(E - E[0])) > 1e-3
        if tr.input_names:
            assert np.max(np.abs(w_in)) > 1e-3


def test_exclusions_name_registered_pairs():
    """A stale entry (a renamed model or formulation) would exclude nothing."""
    models, methods = set(MODELS.names()), set(FORMULATIONS.names())
    for (model, method), reason in EXCLUDED.items():
        assert model in models and method in methods and reason, (model, method)
    for model, kept in REDUCED.items():
        assert model in models and set(kept) <= methods, model
        assert MODELS.get(model).default_formulation in kept, model

"""rough_dubins options: where the build-time probe runs (probe_ground)."""

from __future__ import annotations

import pytest

from dde.controllers.rough_dubins import RoughDubinsController
from dde.errors import SpecError

SPEC = {"type": "rough_dubins", "goal": [30.0, 30.0, 0.0], "alpha_rate": -10.0,
        "d_turn": 1.0}


def test_probe_ground_defaults_to_the_experiments_terrain_and_accepts_flat():
    assert RoughDubinsController.validate(SPEC, "controller")["probe_ground"] == "terrain"
    flat = RoughDubinsController.validate({**SPEC, "probe_ground": "flat"}, "controller")
    assert flat["probe_ground"] == "flat"


def test_a_bad_probe_ground_names_the_field_and_the_choices():
    with pytest.raises(SpecError) as err:
        RoughDubinsController.validate({**SPEC, "probe_ground": "levelled"}, "controller")
    assert err.value.path == "controller.probe_ground"
    assert list(err.value.valid) == ["terrain", "flat"]


def test_a_probe_on_the_levelled_field_measures_what_a_probe_on_flat_ground_does():
    """probe_ground: flat runs the probe on the experiment's compiled model with every
    bump height 0: the same speeds and turning radius as a probe on flat ground."""
    import yaml

    from dde.run.assemble import build

    root = __import__("pathlib").Path(__file__).parents[2]
    raw = yaml.safe_load((root / "experiments" / "ext-dubins-rough-field-open.yaml").read_text())
    raw["horizon"] = {"t_end": 0.1, "dt": 0.05}
    flat = build({**raw, "terrain": {"type": "flat"}}).experiment.controller.plan["probe"]
    field = {"type": "random_bumps", "seed": 3, "count": 3, "x": [0.0, 10.0],
             "y": [-2.0, 2.0], "amplitude": [0.2, 0.3], "sigma": [1.0, 1.5]}
    ctrl = {**raw["controller"], "probe_ground": "flat"}
    levelled = build({**raw, "terrain": field, "controller": ctrl}).experiment.controller
    for k in ("v_straight", "v_turn", "rho_turn"):
        assert levelled.plan["probe"][k] == pytest.approx(flat[k], rel=1e-6), k

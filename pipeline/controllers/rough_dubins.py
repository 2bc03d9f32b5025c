"""``rough_dubins``: the law 5.43 on α and d of the rough-terrain vehicle with a Dubins
disk-offset schedule (thesis 5.2.3, Figs. 5.11–5.12).

    τ_d = f_d d̈_d + k_d,d (ḋ_d − ḋ) + k_p,d (d_d − d),
    τ_α = f_α α̈_d + k_d,α (α̇_d − α̇) + k_p,α (α_d − α),   α_d = α̇_d t,

(the thesis adds d̈_d and α̈_d unscaled by any inertia: f_d = f_α = 1 as printed).
The circle–line–circle schedule of 5.2.3: disk centred for ``t_hold`` while the speed
settles, then −d_turn on a left arc (the disk towards wheel 2 loads it, tilts the axle
and turns left), 0 on the straight, +d_turn on a right arc, centred after arrival. The
plan (the Dubins path from the pose reached at ``t_hold`` to ``goal`` with the turning
radius and speeds the model actually has) is made at build time by
:mod:`dde.planners.rough_dubins`. Plan parameters and references are those of
``sfeir_dubins`` (``plan_x``, ``plan_y``, ``plan_arrival``, ``plan_T1..3``, ...).

Spec::

    controller:
      type: rough_dubins
      goal: [30.0, 30.0, 0.0]
      alpha_rate: -10.0     # α̇_d [rad/s]; negative drives forward
      d_turn: 1.0           # |d_d| on arcs [m]
      t_hold: 4.0           # disk centred while the speed settles [s]
      gains: {kp_alpha: 100, kd_alpha: 10, ff_alpha: 1, kp_d: 10000, kd_d: 100, ff_d: 1}
      transition: 1.0       # width of the tanh steps of d_d [s]
      word: null            # force a Dubins word (default: shortest)
      probe: {t_straight: 10.0, t_turn: 20.0, dt: 0.05}
"""

from __future__ import annotations

from dde.config import ComponentConfig, mapping_config, number, param, positive, typed
from dde.controllers.base import _number, register_controller
from dde.controllers.pd import PDController
from dde.controllers.sfeir_dubins import (
    SfeirDubinsController,
    _goal,
    _mapping,
    _word,
    dubins_word,
    pose,
)
from dde.errors import SpecError

GAINS = {"kp_alpha": 100.0, "kd_alpha": 10.0, "ff_alpha": 1.0, "kp_d": 10000.0, "kd_d": 100.0,
         "ff_d": 1.0}  # Table 5.3, 5.43 (feedforward as printed)
PROBE = {"t_straight": 10.0, "t_turn": 20.0, "dt": 0.05}
MODEL = "rough_terrain_vehicle"


def _laws(gains: dict, alpha_rate: float, d_desired: dict) -> dict:
    return {"laws": {
        "tau_alpha": {"coordinate": "alpha", "kp": gains["kp_alpha"], "kd": gains["kd_alpha"],
                      "feedforward": gains["ff_alpha"],
                      "desired": {"type": "ramp", "slope": alpha_rate}},
        "tau_d": {"coordinate": "d", "kp": gains["kp_d"], "kd": gains["kd_d"],
                  "feedforward": gains["ff_d"], "desired": d_desired},
    }}


PROBE_GROUNDS = ("terrain", "flat")


class RoughDubinsController(SfeirDubinsController):
    """5.43 with a Dubins disk-offset schedule planned on the model (5.2.3, Figs. 5.11–5.12)."""

    type_name = "rough_dubins"
    equations = "5.43, 5.2.3"

    class Config(ComponentConfig):
        goal: typed(pose) = param([30.0, 30.0, 0.0], "m, m, rad", "goal pose [x, y, theta]")
        alpha_rate: typed(number) = param(..., "rad/s", "disk spin α̇_d (negative drives "
                                          "forward)")
        d_turn: typed(positive) = param(..., "m", "|d_d| on arcs (< l/2)")
        t_hold: typed(positive) = param(4.0, "s", "disk centred while the speed settles")
        gains: mapping_config("RoughGains", GAINS, "-", "PD gains of 5.43") = param(
            GAINS, "-", "kp_alpha, kd_alpha, ff_alpha, kp_d, kd_d, ff_d")
        transition: typed(positive) = param(1.0, "s", "width of the tanh steps of d_d")
        word: typed(dubins_word) = param(None, "-", "force a Dubins word (default: shortest)")
        probe: mapping_config("RoughProbe", PROBE, "s", "build-time probe run") = param(
            PROBE, "s", "t_straight, t_turn, dt of the build-time probe run")
        probe_ground: str = param("terrain", "-", "ground of the probe run: terrain (the "
                                  "experiment's) or flat (its relief levelled: calibrate on "
                                  "flat ground, run on the relief)")

    def __init__(self, spec: dict, fos, path: str = "controller", context: dict | None = None,
                 *, design: dict | None = None):
        """The law for the validated options ``spec`` and the plan ``design`` (made by
        :func:`dde.planners.rough_dubins.design` from the raw spec section)."""
        if design is None:
            raise SpecError(f"{path}.type", "rough_dubins is planned at build time: build it "
                            "with dde.planners.rough_dubins.design", "rough_dubins")
        self.context, self.path = context or {}, path
        self.options, self.plan = spec, design
        o, sched = self.options, self.plan["schedule"]
        PDController.__init__(self, _laws(o["gains"], o["alpha_rate"], {
            "type": "schedule", "initial": 0.0, "times": sched["times"],
            "values": sched["values"], "transition": o["transition"]}), fos, path)

    @staticmethod
    def validate(spec: dict, path: str) -> dict:
        out = {"goal": _goal(spec, path, [30.0, 30.0, 0.0]),
               "alpha_rate": _number(spec, "alpha_rate", path),
               "d_turn": _number(spec, "d_turn", path),
               "t_hold": _number(spec, "t_hold", path, 4.0),
               "transition": _number(spec, "transition", path, 1.0)}
        if out["alpha_rate"] == 0:
            raise SpecError(f"{path}.alpha_rate", "must be non-zero (the disk must spin)", 0)
        for k in ("d_turn", "t_hold", "transition"):
            if out[k] <= 0:
                raise SpecError(f"{path}.{k}", "must be > 0", out[k])
        out["word"] = _word(spec, path)
        out["gains"] = _mapping(spec, "gains", GAINS, path)
        out["probe"] = _mapping(spec, "probe", PROBE, path)
        for k, v in out["probe"].items():
            if v <= 0:
                raise SpecError(f"{path}.probe.{k}", "must be > 0", v)
        out["probe_ground"] = spec.get("probe_ground", "terrain")
        if out["probe_ground"] not in PROBE_GROUNDS:
            raise SpecError(f"{path}.probe_ground", "invalid choice", out["probe_ground"],
                            list(PROBE_GROUNDS))
        out["correction"] = "measured"
        return out


register_controller(RoughDubinsController)

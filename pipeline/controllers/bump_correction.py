"""``bump_correction``: the law 5.43 of the rough-terrain vehicle (the PD laws on α and d
of :mod:`dde.controllers.rough_dubins`) with a disk-offset set-point designed at
build time (thesis 5.2.3, Fig. 5.13) by :mod:`dde.planners.bump_correction`.

The set-point is d_d(t) = Σ_k c_k exp(−(t − t_k)²/2w²), Gaussian pulses around the
time the wheels meet the terrain's relief; the planner finds t_k and c_k by simulating
the model (the uncorrected run, then Gauss–Newton steps on the heading error).

Spec::

    controller:
      type: bump_correction
      alpha_rate: -20.0
      gains: {...}                       # as rough_dubins
      basis: {spacing: 0.25, lead: 1.0, tail: 2.0}
      optimize: {iterations: 3, lateral_weight: 0.2, during_weight: 0.02,
                 regularization: 1e-2, settle: 4.0}
      enabled: true                      # false: c = 0 (the uncorrected run)
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from dde.config import ComponentConfig, boolean, mapping_config, number, param, typed
from dde.controllers.base import Controller, _number, register_controller
from dde.controllers.rough_dubins import GAINS
from dde.controllers.sfeir_dubins import _mapping
from dde.errors import SpecError

BASIS = {"spacing": 0.25, "lead": 1.0, "tail": 2.0}
OPTIMIZE = {"iterations": 3, "lateral_weight": 0.2, "during_weight": 0.02, "regularization": 1e-2,
            "settle": 4.0}
REPORT = ("t_in", "t_out", "cost_uncorrected", "cost", "iterations", "yaw_gain", "d_peak")


class BumpCorrectionController(Controller):
    """5.43 with d_d(t) a sum of Gaussian pulses computed at build time (Fig. 5.13)."""

    type_name = "bump_correction"
    equations = "5.43, 5.2.3 (open-loop bump rejection)"

    class Config(ComponentConfig):
        alpha_rate: typed(number) = param(..., "rad/s", "disk spin α̇_d (negative drives "
                                          "forward)")
        gains: mapping_config("BumpGains", GAINS, "-", "PD gains of 5.43") = param(
            GAINS, "-", "kp_alpha, kd_alpha, ff_alpha, kp_d, kd_d, ff_d")
        basis: mapping_config("BumpBasis", BASIS, "s", "pulse basis") = param(
            BASIS, "s", "spacing (and width) of the pulses, lead before and tail after "
            "the relief")
        optimize: mapping_config("BumpOptimize", OPTIMIZE, "-", "Gauss–Newton design") = param(
            OPTIMIZE, "-", "iterations, lateral_weight, during_weight, regularization, "
            "settle [s]")
        enabled: typed(boolean) = param(True, "-", "false: no correction (the uncorrected run)")

    def __init__(self, spec: dict, fos, path: str = "controller", context: dict | None = None,
                 *, centres: list | None = None, width: float | None = None,
                 coef=None, report: dict | None = None):
        """The law for the validated options ``spec`` and its pulses (``centres``,
        ``width``, coefficients ``coef``, zero if not given), as designed by
        :func:`dde.planners.bump_correction.design`."""
        if centres is None:
            raise SpecError(f"{path}.type", "bump_correction is designed at build time: build "
                            "it with dde.planners.bump_correction.design", "bump_correction")
        self.path = path
        self.options, self.centres, self.width = spec, list(centres), float(width)
        self.coef = np.zeros(len(self.centres)) if coef is None else coef
        self.report = dict.fromkeys(REPORT, 0.0) if report is None else report

    @staticmethod
    def validate(spec: dict, path: str) -> dict:
        """The options of a ``bump_correction`` section, defaults filled in."""
        o = {"alpha_rate": _number(spec, "alpha_rate", path),
             "gains": _mapping(spec, "gains", GAINS, path),
             "basis": _mapping(spec, "basis", BASIS, path),
             "optimize": _mapping(spec, "optimize", OPTIMIZE, path)}
        enabled = spec.get("enabled", True)
        if not isinstance(enabled, bool):
            raise SpecError(f"{path}.enabled", "must be true or false", enabled)
        o["enabled"] = enabled
        if o["basis"]["spacing"] <= 0:
            raise SpecError(f"{path}.basis.spacing", "must be > 0", o["basis"]["spacing"])
        it = o["optimize"]["iterations"]
        if it < 0 or it != int(it):
            raise SpecError(f"{path}.optimize.iterations", "must be a whole number >= 0", it)
        return o

    # ---- controller protocol -------------------------------------------------------------
    def parameters(self) -> dict[str, float]:
        g, o = self.options["gains"], self.options
        out = {f"tau_alpha_{k}": g[f"{k}_alpha"] for k in ("kp", "kd")}
        out["tau_alpha_feedforward"] = g["ff_alpha"]
        out.update({f"tau_d_{k}": g[f"{k}_d"] for k in ("kp", "kd")})
        out["tau_d_feedforward"] = g["ff_d"]
        out["alpha_rate"] = o["alpha_rate"]
        out["corr_width"] = self.width
        for k, (tk, ck) in enumerate(zip(self.centres, self.coef, strict=True)):
            out[f"corr_t{k}"] = float(tk)
            out[f"corr_c{k}"] = float(ck)
        for k in REPORT:
            out[f"corr_{k}"] = float(self.report[k])
        return out

    def _shape(self) -> str:
        return f"pulses={len(self.centres)}"

    def max_step(self, values: dict | None = None) -> float:
        """Half a pulse width while any pulse is active, so no step skips one."""
        p = {**self.parameters(), **(values or {})}
        active = any(v != 0 for k, v in p.items() if k.startswith("corr_c"))
        return 0.5 * p["corr_width"] if active else 0.0

    def _desired(self, t, p):
        d = 0 * t
        w = p("corr_width")
        for k in range(len(self.centres)):
            d = d + p(f"corr_c{k}") * ca.exp(-((t - p(f"corr_t{k}")) ** 2) / (2 * w * w))
        return p("alpha_rate") * t, d

    def expression(self, t, fos, p):
        coords = fos.eom.system.coordinate_names
        a_d, d_d = self._desired(t, p)
        out = []
        for name in fos.input_names:
            coord = name.removeprefix("tau_")
            r = a_d if coord == "alpha" else d_d
            rd, i = ca.jacobian(r, t), coords.index(coord)
            out.append(p(f"{name}_feedforward") * ca.jacobian(rd, t)
                       + p(f"{name}_kp") * (r - fos.q[i]) + p(f"{name}_kd") * (rd - fos.qd[i]))
        return ca.vertcat(*out)

    def reference(self, t, fos, p):
        a_d, d_d = self._desired(t, p)
        return {"alpha_desired": a_d, "alpha_dot_desired": ca.jacobian(a_d, t),
                "d_desired": d_d, "d_dot_desired": ca.jacobian(d_d, t)}


register_controller(BumpCorrectionController)

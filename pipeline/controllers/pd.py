"""``pd``: per input, τ = f·r̈ + kp (r − q) + kd (ṙ − q̇) + offset on one coordinate,
the law of 2.58, 4.16, 5.18 and 5.43 (the thesis adds r̈ unscaled by any inertia:
``feedforward`` is that factor, 1 as printed, 0 for a plain PD).
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from dde.config import ComponentConfig, number, param, typed
from dde.control.signals import (
    signal_errors,
    signal_expression,
    signal_parameters,
    validate_signal,
)
from dde.controllers.base import Controller, _number, register_controller
from dde.errors import SpecError


class PDLaw(ComponentConfig):
    """One input's law τ = f·r̈ + kp (r − q) + kd (ṙ − q̇) + offset."""

    coordinate: str | None = param(None, "-", "the coordinate q (default: the input's name "
                                   "without tau_)")
    kp: typed(number) = param(0.0, "input/coordinate unit", "proportional gain")
    kd: typed(number) = param(0.0, "input/(coordinate unit/s)", "derivative gain")
    feedforward: typed(number) = param(1.0, "-", "factor f of r̈ (1 as printed in the thesis)")
    offset: typed(number) = param(0.0, "input unit", "constant added to the input")
    desired: Any = param(0.0, "coordinate unit", "set-point r(t): a number or a signal "
                         "(constant, ramp, sine, schedule)")


class PDController(Controller):
    """Per input, a PD law on one coordinate with a scheduled set-point."""

    type_name = "pd"
    equations = "2.58, 4.16, 5.18, 5.43"

    class Config(ComponentConfig):
        laws: dict[str, PDLaw] = param(..., "-", "input name (tau_<coord>) → its PD law")

    law_keys = ("coordinate", "kp", "kd", "feedforward", "offset", "desired")

    @classmethod
    def check_section(cls, spec: dict, path: str, names) -> list[SpecError]:
        """Each law's input, keys and coordinate against the model's names, every error."""
        laws = spec.get("laws")
        if not isinstance(laws, dict):
            return []  # a planner may fill them in (sfeir_dubins); the constructor checks
        errors = []
        for name, law in laws.items():
            lp = f"{path}.laws.{name}"
            if name not in names.inputs:
                errors.append(SpecError(lp, "unknown input", name, names.inputs))
            if not isinstance(law, dict):
                errors.append(SpecError(lp, "must be a mapping", law))
                continue
            errors += [SpecError(f"{lp}.{key}", "unknown key", key, cls.law_keys)
                       for key in law if key not in cls.law_keys]
            coord = law.get("coordinate", str(name).removeprefix("tau_"))
            if coord not in names.coordinates:
                errors.append(SpecError(f"{lp}.coordinate", "unknown coordinate", coord,
                                        names.coordinates))
            if "desired" in law:  # the set-point signal: every key (issue 30)
                errors += signal_errors(law["desired"], f"{lp}.desired")
        return errors

    def __init__(self, spec: dict, fos, path: str = "controller", context: dict | None = None):
        laws = spec.get("laws")
        if not isinstance(laws, dict) or not laws:
            raise SpecError(f"{path}.laws", "must map input names to PD laws", laws)
        coords = fos.eom.system.coordinate_names
        self.laws: dict[str, dict] = {}
        for name, law in laws.items():
            lp = f"{path}.laws.{name}"
            if name not in fos.input_names:
                raise SpecError(lp, "unknown input", name, fos.input_names)
            if not isinstance(law, dict):
                raise SpecError(lp, "must be a mapping", law)
            for key in law:
                if key not in self.law_keys:
                    raise SpecError(f"{lp}.{key}", "unknown key", key, self.law_keys)
            coord = law.get("coordinate", name.removeprefix("tau_"))
            if coord not in coords:
                raise SpecError(f"{lp}.coordinate", "unknown coordinate", coord, coords)
            self.laws[name] = {
                "coordinate": coord,
                "kp": _number(law, "kp", lp, 0.0),
                "kd": _number(law, "kd", lp, 0.0),
                "feedforward": _number(law, "feedforward", lp, 1.0),
                "offset": _number(law, "offset", lp, 0.0),
                "desired": validate_signal(law.get("desired", 0.0), f"{lp}.desired"),
            }

    def _shape(self) -> str:
        return str(sorted((n, law["coordinate"]) for n, law in self.laws.items()))

    def max_step(self, values: dict | None = None) -> float:
        """Half the narrowest transition of a scheduled set-point (0 without schedules)."""
        p = {**self.parameters(), **(values or {})}
        widths = [p[f"{name}_r_transition"] for name, law in self.laws.items()
                  if law["desired"]["type"] == "schedule" and law["desired"]["times"]]
        return 0.5 * min(widths) if widths else 0.0

    def parameters(self) -> dict[str, float]:
        out: dict[str, float] = {}
        for name, law in self.laws.items():
            for k in ("kp", "kd", "feedforward", "offset"):
                out[f"{name}_{k}"] = law[k]
            out.update(signal_parameters(law["desired"], f"{name}_r_"))
        return out

    def _desired(self, name: str, t, p):
        return signal_expression(self.laws[name]["desired"], t, p, f"{name}_r_")

    def expression(self, t, fos, p):
        coords = fos.eom.system.coordinate_names
        out = []
        for name in fos.input_names:
            if name not in self.laws:
                out.append(ca.SX(0))
                continue
            law = self.laws[name]
            i = coords.index(law["coordinate"])
            r = self._desired(name, t, p)
            rd = ca.jacobian(r, t)
            rdd = ca.jacobian(rd, t)
            out.append(
                p(f"{name}_feedforward") * rdd
                + p(f"{name}_kp") * (r - fos.q[i])
                + p(f"{name}_kd") * (rd - fos.qd[i])
                + p(f"{name}_offset")
            )
        return ca.vertcat(*out)

    def reference(self, t, fos, p):
        out = {}
        for name, law in self.laws.items():
            r = self._desired(name, t, p)
            out[f"{law['coordinate']}_desired"] = r
            out[f"{law['coordinate']}_dot_desired"] = ca.jacobian(r, t)
        return out


register_controller(PDController)

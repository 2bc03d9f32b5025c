"""``constant``: fixed generalized inputs, ``{type: constant, inputs: {tau_beta: 5.0}}`` (2.21)."""

from __future__ import annotations

import casadi as ca

from dde.config import ComponentConfig, mapping, param, typed
from dde.controllers.base import Controller, _number, register_controller
from dde.errors import SpecError


class ConstantController(Controller):
    """Fixed generalized inputs (2.21)."""

    type_name = "constant"
    equations = "2.21 (τ)"

    class Config(ComponentConfig):
        inputs: typed(mapping) = param(
            {}, "N or N·m", "generalized input values by input name (missing inputs: 0)")

    @classmethod
    def check_section(cls, spec: dict, path: str, names) -> list[SpecError]:
        """Every input name against the model's inputs."""
        inputs = spec.get("inputs", {}) or {}
        if not isinstance(inputs, dict):
            return []  # the Config words it
        return [SpecError(f"{path}.inputs.{name}", "unknown input", name, names.inputs)
                for name in inputs if name not in names.inputs]

    def __init__(self, spec: dict, fos, path: str = "controller", context: dict | None = None):
        inputs = spec.get("inputs", {}) or {}
        if not isinstance(inputs, dict):
            raise SpecError(f"{path}.inputs", "must be a mapping input name → value", inputs)
        for name in inputs:
            if name not in fos.input_names:
                raise SpecError(f"{path}.inputs.{name}", "unknown input", name, fos.input_names)
        self.values = {n: _number(inputs, n, f"{path}.inputs", 0.0) for n in fos.input_names}

    def parameters(self) -> dict[str, float]:
        return {f"u_{n}": v for n, v in self.values.items()}

    def expression(self, t, fos, p):
        return ca.vertcat(*[p(f"u_{n}") for n in fos.input_names]) if fos.nu else ca.SX(0, 1)


register_controller(ConstantController)

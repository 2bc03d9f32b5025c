"""Feedback laws evaluated inside the right-hand side (compiled, never a Python callback).

- ``constant``: fixed generalized inputs, ``{type: constant, inputs: {tau_beta: 5.0}}``.
- ``pd``: per input, τ = f·r̈ + kp (r − q) + kd (ṙ − q̇) + offset on one coordinate,
  the law of 2.58, 4.16, 5.18 and 5.43 (the thesis adds r̈ unscaled by any inertia:
  ``feedforward`` is that factor, 1 as printed, 0 for a plain PD).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import casadi as ca

from pipeline.control.signals import signal_expression, signal_parameters, validate_signal
from pipeline.errors import SpecError


def _number(spec: dict, key: str, path: str, default: float | None = None) -> float:
    value = spec.get(key, default)
    if value is None:
        raise SpecError(f"{path}.{key}", "is required")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SpecError(f"{path}.{key}", "must be a number", value)
    if value != value or abs(value) == float("inf"):
        raise SpecError(f"{path}.{key}", "must be finite", value)
    return float(value)


class Controller(ABC):
    """A law u = κ(t, x; p_c) with its numbers as parameters ``p_c``."""

    type_name: str = ""
    equations: str = ""

    @abstractmethod
    def parameters(self) -> dict[str, float]: ...

    @abstractmethod
    def expression(self, t: ca.SX, fos, p) -> ca.SX:
        """Inputs as an expression of t and the state ``fos.x``; ``p(name)`` gives a parameter."""

    def reference(self, t: ca.SX, fos, p) -> dict[str, ca.SX]:
        """Desired signals to store under /reference (name → expression of t)."""
        return {}

    def structure(self) -> str:
        """Cache key of the compiled closed loop: everything but parameter values.

        Controllers that embed data in the expression (gain tables, nominal
        trajectories) must add a hash of that data.
        """
        return f"{type(self).__name__}:{sorted(self.parameters())}:{self._shape()}"

    def _shape(self) -> str:
        return ""

    def max_step(self, values: dict | None = None) -> float:
        """Largest integrator step that cannot jump over a feature of the law (0: none),
        for the parameter ``values`` of the run (default: :meth:`parameters`).

        After a long quiet phase BDF steps grow to tens of seconds and a set-point
        step of width w that follows is stepped over unseen (measured: a Sfeir RSR
        run integrated in one piece landed 6.8 m off its goal instead of 0.016 m).
        The experiment caps the solver's step at this value.
        """
        return 0.0


class ConstantController(Controller):
    type_name = "constant"
    equations = "2.21 (τ)"
    keys = ("type", "inputs")

    def __init__(self, spec: dict, fos, path: str = "controller"):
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


class PDController(Controller):
    type_name = "pd"
    equations = "2.58, 4.16, 5.18, 5.43"
    law_keys = ("coordinate", "kp", "kd", "feedforward", "offset", "desired")

    def __init__(self, spec: dict, fos, path: str = "controller"):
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


CONTROLLER_TYPES: dict[str, type[Controller]] = {
    "constant": ConstantController,
    "pd": PDController,
}

CONTROLLER_KEYS = {"constant": {"type", "inputs"}, "pd": {"type", "laws"}}


def register_controller(cls: type[Controller], keys: set[str]) -> type[Controller]:
    """Add a controller type (modules under pipeline/control/ call this at import).

    ``cls(spec, fos, path, context)`` may use ``context`` (a dict with the model
    entry, the system parameters and the terrain) to plan at build time.
    """
    CONTROLLER_TYPES[cls.type_name] = cls
    CONTROLLER_KEYS[cls.type_name] = set(keys) | {"type"}
    return cls


def _load_plugins() -> None:
    import importlib
    import pkgutil

    import pipeline.control as pkg

    for mod in pkgutil.iter_modules(pkg.__path__):
        if mod.name.startswith("ctrl_"):
            importlib.import_module(f"pipeline.control.{mod.name}")


def controller_from_spec(
    spec: dict | None, fos, path: str = "controller", context: dict | None = None
) -> Controller:
    _load_plugins()
    spec = spec or {"type": "constant"}
    if not isinstance(spec, dict):
        raise SpecError(path, "must be a mapping", spec)
    kind = spec.get("type", "constant")
    if not isinstance(kind, str) or kind not in CONTROLLER_TYPES:
        raise SpecError(f"{path}.type", "unknown controller", kind, sorted(CONTROLLER_TYPES))
    for key in spec:
        if key not in CONTROLLER_KEYS[kind]:
            raise SpecError(f"{path}.{key}", f"unknown key for a {kind} controller", key,
                            sorted(CONTROLLER_KEYS[kind]))
    cls = CONTROLLER_TYPES[kind]
    if kind in ("constant", "pd"):
        return cls(spec, fos, path)
    return cls(spec, fos, path, context or {})

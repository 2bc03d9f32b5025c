"""Units of every output series of a run: inputs, multipliers, constraint residuals and
references (the states carry theirs from the formulation). Written by the HDF5 file as
the ``units`` attribute of each dataset (docs/output-format.md)."""

from __future__ import annotations

from dde.mechanics.formulations.base import FirstOrderSystem

FORCE_UNITS = {"m": "N", "rad": "N·m"}
"""A generalized force on a length coordinate is a force, on an angle a torque."""

# plan_speed, plan_arrival of the Dubins plans; x, y, z of a planar path in the world frame
# (diff_drive's path, rough_dubins' plan) when the model has no such coordinate
_NAMED = {"speed": "m/s", "arrival": "s", "x": "m", "y": "m", "z": "m"}


def generalized_force_unit(coordinate_unit: str) -> str:
    """The unit of τ_q (Q_q dq is work, J) for a coordinate in ``coordinate_unit``."""
    return FORCE_UNITS.get(coordinate_unit, f"J/{coordinate_unit}" if coordinate_unit else "J")


def input_units(fos: FirstOrderSystem) -> list[str]:
    """τ of each input (thesis 2.29, B τ): its declared unit, else the generalized force
    of its coordinate."""
    unit = {c.name: c.unit for c in fos.eom.system.coordinates}
    return [i.unit or generalized_force_unit(unit.get(i.coordinate, ""))
            for i in fos.eom.system.inputs]


def reference_unit(name: str, state_units: dict[str, str], input_units: dict[str, str]) -> str:
    """The unit of a reference series from its name: ``<state>_desired``,
    ``<input>_nominal``, ``linear_<state or input>`` (the LQR's linearization point),
    ``plan_<state>``, ``plan_goal_<state>``, ``plan_speed`` [m/s], ``plan_arrival`` [s],
    world ``x``/``y``/``z`` [m]; "" when the name says nothing."""
    for prefix in ("plan_goal_", "plan_", "linear_", ""):
        if not name.startswith(prefix):
            continue
        base = name[len(prefix):]
        for suffix in ("_desired", "_nominal", ""):
            if suffix and not base.endswith(suffix):
                continue
            key = base[: len(base) - len(suffix)] if suffix else base
            for table in (state_units, input_units, _NAMED):
                if key in table:
                    return table[key]
    return ""


def output_units(fos: FirstOrderSystem, reference_names: list[str]) -> dict[str, object]:
    """``{"input": [...], "multipliers": [...], "holonomic": [...], "nonholonomic": [...],
    "reference": {name: unit}}`` for a run of ``fos``."""
    s = fos.eom.system
    states = dict(zip(fos.state_names, fos.state_units, strict=True))
    inputs = input_units(fos)
    by_input = dict(zip(fos.input_names, inputs, strict=True))
    by_input.update((i.coordinate, u) for i, u in zip(s.inputs, inputs, strict=True)
                    if i.coordinate)
    return {
        "input": inputs,
        "multipliers": fos.eom.multiplier_units(),
        "holonomic": [c.unit or "m" for c in s.holonomic],
        "nonholonomic": [c.unit or "m/s" for c in s.nonholonomic],
        "reference": {n: reference_unit(n, states, by_input) for n in reference_names},
    }

"""Desired signals r(t) for the feedback laws, symbolic (CasADi) and numeric.

Each signal is a small spec dict; ``signal_expression`` returns an SX expression
in t whose numbers are symbolic parameters, so derivatives ṙ and r̈ come from AD
and a sweep over set-points never recompiles.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import casadi as ca

from dde.errors import SpecError

MIN_TRANSITION = 1e-6  # s: narrower tanh steps give rates of 1e6 per unit and beyond

SIGNAL_TYPES = {
    "constant": {"value": 0.0},
    "ramp": {"slope": 0.0, "offset": 0.0},
    "sine": {"amplitude": 1.0, "frequency": 1.0, "phase": 0.0, "offset": 0.0},
    # piecewise-constant set-points with smooth (tanh) transitions of width `transition`
    "schedule": {"times": [], "values": [], "initial": 0.0, "transition": 0.5},
}


def validate_signal(spec, path: str) -> dict:
    """Check a signal spec; returns it with defaults filled in."""
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        spec = {"type": "constant", "value": float(spec)}
    if not isinstance(spec, dict):
        raise SpecError(path, "must be a number or a mapping with a 'type'", spec)
    kind = spec.get("type", "constant")
    if not isinstance(kind, str) or kind not in SIGNAL_TYPES:
        raise SpecError(f"{path}.type", "unknown signal type", kind, sorted(SIGNAL_TYPES))
    out = {"type": kind, **SIGNAL_TYPES[kind]}
    for key, value in spec.items():
        if key == "type":
            continue
        if key not in SIGNAL_TYPES[kind]:
            raise SpecError(f"{path}.{key}", f"unknown key for a {kind} signal", key,
                            sorted(SIGNAL_TYPES[kind]))
        out[key] = value
    if kind == "schedule":
        times, values = out["times"], out["values"]
        if not isinstance(times, list) or not isinstance(values, list) or len(times) != len(values):
            raise SpecError(f"{path}.times", "times and values must be lists of equal length",
                            times)
        for key in ("times", "values"):
            for i, v in enumerate(out[key]):
                _check_number(v, f"{path}.{key}[{i}]")
        for key in ("initial", "transition"):
            _check_number(out[key], f"{path}.{key}")
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise SpecError(f"{path}.times", "must be strictly increasing", times)
        if out["transition"] < MIN_TRANSITION:
            raise SpecError(f"{path}.transition", f"must be at least {MIN_TRANSITION:g} s (the "
                            "step's derivative, the set-point rate, scales as 1/transition)",
                            out["transition"])
    else:
        for key, value in out.items():
            if key != "type":
                _check_number(value, f"{path}.{key}")
    return out


def signal_errors(spec, path: str) -> list[SpecError]:
    """Every error of a signal spec (:func:`validate_signal` stops at the first): an
    unknown type (with the closest one, whose keys are then checked), each unknown key
    with the closest valid one, and each value that is not a finite number."""
    import difflib

    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        return [] if math.isfinite(spec) else [SpecError(path, "must be finite", spec)]
    if not isinstance(spec, dict):
        return [SpecError(path, "must be a number or a mapping with a 'type'", spec)]
    kind = spec.get("type", "constant")
    out = []
    if not isinstance(kind, str) or kind not in SIGNAL_TYPES:
        close = difflib.get_close_matches(str(kind), list(SIGNAL_TYPES), n=1, cutoff=0.6)
        out.append(SpecError(f"{path}.type", "unknown signal type" + (
            f"; did you mean {close[0]!r}?" if close else ""), kind, sorted(SIGNAL_TYPES)))
        if not close:
            return out
        kind = close[0]
    keys = SIGNAL_TYPES[kind]
    for key, value in spec.items():
        if key == "type":
            continue
        if key not in keys:
            close = difflib.get_close_matches(str(key), list(keys), n=1, cutoff=0.6)
            out.append(SpecError(f"{path}.{key}", f"unknown key for a {kind} signal" + (
                f"; did you mean {close[0]!r}?" if close else ""), key, sorted(keys)))
        elif kind != "schedule":
            try:
                _check_number(value, f"{path}.{key}")
            except SpecError as exc:
                out.append(exc)
    if not out and kind == "schedule":
        try:
            validate_signal(spec, path)
        except SpecError as exc:
            out.append(exc)
    return out


def _check_number(value, path: str) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SpecError(path, "must be a number", value)
    if not math.isfinite(value):
        raise SpecError(path, "must be finite", value)


def signal_parameters(spec: dict, prefix: str) -> dict[str, float]:
    """The numbers of a validated signal as named parameters."""
    if spec["type"] == "schedule":
        out = {f"{prefix}initial": float(spec["initial"]),
               f"{prefix}transition": float(spec["transition"])}
        for i, (t, v) in enumerate(zip(spec["times"], spec["values"], strict=True)):
            out[f"{prefix}t{i}"] = float(t)
            out[f"{prefix}v{i}"] = float(v)
        return out
    return {f"{prefix}{k}": float(v) for k, v in spec.items() if k != "type"}


def signal_expression(spec: dict, t, p: Callable[[str], object], prefix: str):
    """r(t) with parameters looked up by ``p(name)`` (SX symbols or floats)."""
    kind = spec["type"]
    if kind == "constant":
        return p(f"{prefix}value") + 0 * t
    if kind == "ramp":
        return p(f"{prefix}offset") + p(f"{prefix}slope") * t
    if kind == "sine":
        return p(f"{prefix}offset") + p(f"{prefix}amplitude") * ca.sin(
            2 * ca.pi * p(f"{prefix}frequency") * t + p(f"{prefix}phase")
        )
    # schedule: value jumps from the previous value to v_i around t_i, smoothly
    r = p(f"{prefix}initial") + 0 * t
    prev = p(f"{prefix}initial")
    w = p(f"{prefix}transition")
    for i in range(len(spec["times"])):
        ti, vi = p(f"{prefix}t{i}"), p(f"{prefix}v{i}")
        r = r + (vi - prev) * 0.5 * (1 + ca.tanh(2 * (t - ti) / w))
        prev = vi
    return r

"""Typed configuration of components: each terrain type and controller type declares its
spec section once, as a pydantic model, and validation, error messages, ``dde list``
and the docs all read that one declaration.

    class Config(ComponentConfig):
        center: Vec2 = param((0.0, 0.0), "m", "bump centre [cx, cy]")
        sigma: PositiveVec2 = param((1.0, 1.0), "m", "standard deviations > 0 (scalar: both)")

:func:`validate_config` checks a section against its model and raises
:class:`~dde.errors.SpecError` naming the field (``terrain.sigma[1]``), the value
and what is valid, with a "did you mean" for a misspelt key. Field types may wrap the
small validators that raise SpecError themselves (:func:`checked`): their message and
sub-path (``[1]``) are kept.
"""

from __future__ import annotations

import difflib
import math
import numbers
from collections.abc import Callable, Mapping
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, ValidationError
from pydantic import Field as _Field
from pydantic_core import PydanticCustomError

from dde.errors import SpecError, SpecErrors

_PATH = "\x00"  # the sentinel path given to a wrapped validator


class ComponentConfig(BaseModel):
    """A component's spec section: unknown keys are errors, values are checked."""

    model_config = ConfigDict(extra="forbid", arbitrary_types_allowed=True,
                              validate_default=False)

    @classmethod
    def keys(cls) -> list[str]:
        return [f.alias or n for n, f in cls.model_fields.items()]


def param(default: Any, unit: str, description: str, **kwargs: Any) -> Any:
    """A field with its unit and description (``...`` as default: required)."""
    return _Field(default, description=description, json_schema_extra={"unit": unit}, **kwargs)


def checked(validator: Callable[..., Any], *args: Any) -> BeforeValidator:
    """A pydantic validator from ``validator(value, path, *args)``, which raises SpecError.

    The SpecError's message, value, valid choices and sub-path (``[1]`` of a pair) are
    carried through pydantic and restored by :func:`validate_config`.
    """

    def run(value: Any) -> Any:
        try:
            return validator(value, _PATH, *args)
        except SpecError as exc:
            raise PydanticCustomError("dde", "{message}", {
                "message": exc.message, "suffix": (exc.path or "").removeprefix(_PATH),
                "value": exc.value, "valid": exc.valid}) from None

    return BeforeValidator(run)


def typed(validator: Callable[..., Any], *args: Any) -> Any:
    """``Annotated[Any, checked(validator, *args)]``: a field type from a validator."""
    return Annotated[Any, checked(validator, *args)]


def _loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def validate_config(model: type[ComponentConfig], data: Mapping[str, Any], path: str,
                    kind: str = "") -> ComponentConfig:
    """``data`` validated by ``model``; every error as a SpecError under ``path`` (a
    :class:`~dde.errors.SpecErrors` when there are several), in the order of the
    spec section (then of the model's fields)."""
    if not isinstance(data, Mapping):
        raise SpecError(path, "must be a mapping", data)
    try:
        return model.model_validate(dict(data))
    except ValidationError as exc:
        raise config_error(model, exc, data, path, kind) from None


def config_error(model: type[ComponentConfig], exc: ValidationError, data: Mapping,
                 path: str, kind: str = "") -> SpecError:
    """The errors of ``exc`` as one SpecError, or a SpecErrors holding each in the order
    of ``data`` (one pass). A required key that a misspelt key was meant to be is
    reported once, as the misspelling ("did you mean ...")."""
    errors = exc.errors()
    order = {k: i for i, k in enumerate(data)}
    fields = list(model.model_fields)
    errors.sort(key=lambda e: order.get(e["loc"][0] if e["loc"] else "",
                                        len(order) + (fields.index(e["loc"][0])
                                                      if e["loc"] and e["loc"][0] in fields
                                                      else len(fields))))
    out = [_config_error(model, err, path, kind) for err in errors]
    meant = {e.hint for e in out if getattr(e, "hint", None)}
    out = [e for e, err in zip(out, errors, strict=True)
           if not (err["type"] == "missing" and _loc(err["loc"]) in meant)]
    return out[0] if len(out) == 1 else SpecErrors(out)


def _config_error(model: type[ComponentConfig], err: dict, path: str, kind: str) -> SpecError:
    where = _loc(err["loc"])
    full = f"{path}.{where}" if where else path
    if err["type"] == "extra_forbidden":
        key = str(err["loc"][-1])
        owner = _model_at(model, err["loc"][:-1])
        valid = owner.keys() if owner is not None else []
        close = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        top = owner is model and kind
        what = f"unknown key for {kind}" if top else "unknown key"
        error = SpecError(full, what + hint, valid=sorted(["type", *valid]) if top else valid)
        if close:  # the required key it stands for is not reported again
            error.hint = _loc((*err["loc"][:-1], close[0]))
        return error
    if err["type"] == "dde":
        ctx = err.get("ctx") or {}
        return SpecError(full + ctx.get("suffix", ""), err["msg"], ctx.get("value"),
                         ctx.get("valid"))
    if err["type"] == "missing":
        return SpecError(full, "is required")
    return SpecError(full, err["msg"], err.get("input"))


def mapping_config(name: str, defaults: Mapping[str, float], unit: str = "-",
                   doc: str = "") -> type[ComponentConfig]:
    """A config of named numbers with defaults (gains, probe durations, ...)."""
    from pydantic import create_model

    fields = {k: (typed(number), param(v, unit, k)) for k, v in defaults.items()}
    return create_model(name, __base__=ComponentConfig, __doc__=doc or name, **fields)


# --------------------------------------------------------------------------- small validators
def number(v: Any, path: str) -> float:
    """A finite real number (not a boolean)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise SpecError(path, "must be a number", v)
    f = float(v)
    if not math.isfinite(f):
        raise SpecError(path, "must be finite", v)
    return f


def positive(v: Any, path: str) -> float:
    """A finite number > 0."""
    f = number(v, path)
    if f <= 0:
        raise SpecError(path, "must be > 0", v)
    return f


def boolean(v: Any, path: str) -> bool:
    if not isinstance(v, bool):
        raise SpecError(path, "must be true or false", v)
    return v


def choice(v: Any, path: str, valid: list[str]) -> Any:
    if v not in valid:
        raise SpecError(path, "unknown choice", v, list(valid))
    return v


def names(v: Any, path: str) -> list[str]:
    """A list of names (null: empty)."""
    if v is None:
        return []
    if not isinstance(v, list) or not all(isinstance(s, str) for s in v):
        raise SpecError(path, "must be a list of names", v)
    return v


def mapping(v: Any, path: str) -> dict:
    if v is None:
        return {}
    if not isinstance(v, Mapping):
        raise SpecError(path, "must be a mapping", v)
    return dict(v)


def _model_at(model: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The (nested) config model that owns the location ``loc`` of ``model``."""
    import typing

    current: Any = model
    for part in loc:
        if isinstance(current, type) and issubclass(current, BaseModel):
            field = current.model_fields.get(str(part))
            if field is None:
                return None
            current = field.annotation
            continue
        # inside a container: dict[str, X] or list[X] -> X
        args = [a for a in typing.get_args(current)
                if isinstance(a, type) and issubclass(a, BaseModel)]
        if not args:
            return None
        current = args[0]
    while not (isinstance(current, type) and issubclass(current, BaseModel)):
        args = [a for a in typing.get_args(current)
                if isinstance(a, type) and issubclass(a, BaseModel)]
        if not args:
            return None
        current = args[0]
    return current


def describe_config(model: type[ComponentConfig]) -> list[dict[str, Any]]:
    """``name``, ``default``, ``unit``, ``description``, ``required`` of every field."""
    out = []
    for name, f in model.model_fields.items():
        extra = f.json_schema_extra if isinstance(f.json_schema_extra, dict) else {}
        nested = f.annotation if isinstance(f.annotation, type) \
            and issubclass(f.annotation, BaseModel) else None
        entry = {"name": f.alias or name, "default": None if f.is_required() else f.default,
                 "unit": extra.get("unit", "-"), "description": f.description or "",
                 "required": f.is_required()}
        if nested is not None:  # a sub-section (gains, probe, ...): its own keys
            entry["default"] = None
            out.append(entry)
            out += [{**sub, "name": f"{entry['name']}.{sub['name']}"}
                    for sub in describe_config(nested)]
        else:
            out.append(entry)
    return out

"""Error values that carry the path of the offending spec field.

A :class:`SpecError` names the field (``controller.gains.kp``), the value that was
given and what would be valid; the CLI maps it to exit code 2. A
:class:`SimulationFailure` is a numerical failure (step-size collapse, constraint
blow-up, NaN) with diagnostics; the CLI maps it to exit code 3.
"""

from __future__ import annotations

from typing import Any

# an error message is one readable line: the value given and the list of valid ones are
# quoted up to these lengths (a 10 000-element list would otherwise be repeated whole)
VALUE_LIMIT = 200
VALID_LIMIT = 1000
MESSAGE_LIMIT = 1000


def clip(text: str, limit: int) -> str:
    """``text`` cut to ``limit`` characters (ending in "…" when cut)."""
    text = str(text)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _quoted(value: Any) -> str:
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - a repr that fails is replaced, never raised
        text = f"<{type(value).__name__}>"
    return clip(text, VALUE_LIMIT)


class SpecError(ValueError):
    """A spec (or command-line override) is invalid at ``path``.

    ``value`` and ``valid`` keep what was given; the message quotes them clipped
    (``VALUE_LIMIT``, ``VALID_LIMIT``), so it stays one short line whatever the value.
    """

    def __init__(self, path: str, message: str, value: Any = None, valid: Any = None):
        self.path = path
        self.message = message
        self.value = value
        self.valid = valid
        text = f"{path or '<spec>'}: {clip(message, MESSAGE_LIMIT)}"
        if value is not None:
            text += f" (got {_quoted(value)})"
        if valid is not None:
            if isinstance(valid, (list, tuple, set)):
                valid = ", ".join(str(v) for v in valid)
            text += f"; valid: {clip(valid, VALID_LIMIT)}"
        super().__init__(text)


class SimulationFailure(RuntimeError):
    """The integration failed; ``diagnostics`` says when, where and why."""

    def __init__(self, message: str, diagnostics: dict[str, Any] | None = None, partial=None):
        self.diagnostics = diagnostics or {}
        self.partial = partial
        super().__init__(message)

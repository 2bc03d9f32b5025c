"""Error values that carry the path of the offending spec field.

A :class:`SpecError` names the field (``controller.gains.kp``), the value that was
given and what would be valid; the CLI maps it to exit code 2. A
:class:`SimulationFailure` is a numerical failure (step-size collapse, constraint
blow-up, NaN) with diagnostics; the CLI maps it to exit code 3.
"""

from __future__ import annotations

from typing import Any


class SpecError(ValueError):
    """A spec (or command-line override) is invalid at ``path``."""

    def __init__(self, path: str, message: str, value: Any = None, valid: Any = None):
        self.path = path
        self.value = value
        self.valid = valid
        text = f"{path or '<spec>'}: {message}"
        if value is not None:
            text += f" (got {value!r})"
        if valid is not None:
            if isinstance(valid, (list, tuple, set)):
                valid = ", ".join(str(v) for v in valid)
            text += f"; valid: {valid}"
        super().__init__(text)


class SimulationFailure(RuntimeError):
    """The integration failed; ``diagnostics`` says when, where and why."""

    def __init__(self, message: str, diagnostics: dict[str, Any] | None = None, partial=None):
        self.diagnostics = diagnostics or {}
        self.partial = partial
        super().__init__(message)

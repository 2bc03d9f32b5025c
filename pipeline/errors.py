"""Error values that carry the path of the offending spec field.

A :class:`SpecError` names the field (``controller.gains.kp``), the value that was
given and what would be valid; the CLI maps it to exit code 2. A
:class:`SimulationFailure` is a numerical failure (step-size collapse, constraint
blow-up, NaN) with diagnostics; the CLI maps it to exit code 3. An
:class:`EnvironmentFailure` is the machine's, not the input's (a full disk, a quota, a
read-only file system, an I/O error, no file descriptors or memory left): exit code 74.
"""

from __future__ import annotations

import errno as _errno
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


class EnvironmentFailure(RuntimeError):
    """The environment failed a write or a read, not the input (exit 74, sysexits'
    EX_IOERR): ``path`` names the destination, ``reason`` what the system said
    (``No space left on device``). Nothing half-written is left behind when it is
    raised: the store removes its temporary files first."""

    def __init__(self, path: Any, reason: str):
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {clip(reason, MESSAGE_LIMIT)}")


# errno values that are the environment's failure, never the input's: no space, a quota,
# a file too large for a limit, an I/O error, a read-only file system, no descriptors,
# no memory, no permission, a stale NFS handle, no locks
ENVIRONMENT_ERRNOS = frozenset(
    getattr(_errno, name) for name in
    ("ENOSPC", "EDQUOT", "EFBIG", "EIO", "EROFS", "EMFILE", "ENFILE", "ENOMEM", "EACCES",
     "EPERM", "ESTALE", "ENOLCK", "ETXTBSY") if hasattr(_errno, name))


def is_environment_error(exc: BaseException) -> bool:
    """An OSError whose errno is the environment's (:data:`ENVIRONMENT_ERRNOS`), or a
    MemoryError."""
    if isinstance(exc, MemoryError):
        return True
    return isinstance(exc, OSError) and exc.errno in ENVIRONMENT_ERRNOS


def environment_failure(exc: BaseException, path: Any) -> EnvironmentFailure:
    """``exc`` (:func:`is_environment_error`) as an :class:`EnvironmentFailure` naming
    ``path`` (the destination being written)."""
    if isinstance(exc, MemoryError):
        return EnvironmentFailure(path, "out of memory")
    reason = exc.strerror or str(exc) if isinstance(exc, OSError) else str(exc)
    where = getattr(exc, "filename", None)
    if where and str(where) != str(path):
        reason = f"{reason} ({where})"
    return EnvironmentFailure(path, reason)


class SpecErrors(SpecError):
    """Several errors of one spec, found in one pass, in the order of the spec file.

    A :class:`SpecError` itself (exit 2, ``path`` and ``message`` of the first), so every
    handler of one error handles many; ``errors`` holds each, and the message has one
    line per error.
    """

    def __init__(self, errors: list[SpecError]):
        self.errors = list(errors)
        first = self.errors[0]
        super().__init__(first.path, first.message, first.value, first.valid)
        self.args = ("\n".join(str(e) for e in self.errors),)

    def __str__(self) -> str:
        return self.args[0]


def raise_all(errors: list[SpecError]) -> None:
    """Raise nothing (no errors), the one error, or a :class:`SpecErrors`."""
    flat: list[SpecError] = []
    for e in errors:
        flat += e.errors if isinstance(e, SpecErrors) else [e]
    if len(flat) == 1:
        raise flat[0]
    if flat:
        raise SpecErrors(flat)

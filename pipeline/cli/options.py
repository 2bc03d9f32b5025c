"""Command-line options checked before anything is created on disk (docs/reliability.md).

Each check raises :class:`~dde.errors.SpecError` naming the option (``--out``,
``--results``, ``--jobs``), which the commands turn into exit 2.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import threading
from collections.abc import Iterator
from pathlib import Path

from dde.errors import SpecError

# the store writes ".<name>.tmp-<random>" and ".<name>.lock" beside a destination, and a
# failed run "<name>-failed": a destination's last component leaves room for them
SIBLING_ROOM = 24
PATH_MAX = 4096

# the exit codes of every command (docs/reliability.md; :func:`exit_codes` maps to them)
EXIT_OK = 0
EXIT_BUG = 1  # an internal error: always a bug
EXIT_INPUT = 2
EXIT_NUMERICS = 3
EXIT_ENVIRONMENT = 74  # sysexits' EX_IOERR: a full disk, a quota, a read-only file system
EXIT_INTERRUPTED = 130


def _name_max(path: Path) -> int:
    probe = path
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    try:
        return int(os.pathconf(probe if probe.exists() else ".", "PC_NAME_MAX"))
    except (OSError, ValueError):
        return 255


def check_folder(path: Path | None, option: str, last_is_destination: bool = True) -> None:
    """``path`` can be a folder dde writes: no component too long for the filesystem (the
    last one with room for the temporary and lock siblings), no component that exists
    as something other than a folder, not longer than ``PATH_MAX``."""
    if path is None:
        return
    text = os.fspath(path)
    if not text.strip():
        raise SpecError(option, "must not be empty", text)
    if "\x00" in text:
        raise SpecError(option, "contains a NUL character")
    if len(os.fsencode(text)) > PATH_MAX - 64:
        raise SpecError(option, f"path longer than {PATH_MAX - 64} bytes", text[:80] + "…")
    limit = _name_max(Path(text).absolute())
    parts = Path(text).parts
    for i, part in enumerate(parts):
        room = SIBLING_ROOM if last_is_destination and i == len(parts) - 1 else 0
        if len(os.fsencode(part)) > limit - room:
            raise SpecError(option, f"a path component is longer than {limit - room} bytes "
                            f"(the filesystem allows {limit}"
                            + (f", less {room} for dde's temporary and lock files" if room
                               else "") + ")", part[:80] + ("…" if len(part) > 80 else ""))
    probe = Path(text)
    for ancestor in [probe, *probe.parents]:
        if ancestor.is_symlink() or ancestor.exists():
            if not ancestor.is_dir():
                raise SpecError(option, "is a file (or inside one), not a folder",
                                str(ancestor))
            break


def check_positive_int(value: int | None, option: str, minimum: int = 1) -> None:
    if value is not None and value < minimum:
        raise SpecError(option, f"must be an integer >= {minimum}", value)


_ADDRESS = re.compile(r"^((tcp|tls|inproc|ucx|ws|wss)://)?(\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+)"
                      r"(:\d{1,6})?/?$")


def check_scheduler(address: str | None, option: str = "--scheduler") -> None:
    """A Dask scheduler address of the form ``[tcp://]host[:port]`` (syntax only; the
    connection itself is checked by the executor)."""
    if address is None:
        return
    if not _ADDRESS.match(address):
        raise SpecError(option, "not a scheduler address", address,
                        "tcp://host:port (or tls://, ws://, wss://, inproc://, ucx://)")
    port = address.split("://", 1)[-1].rpartition(":")[2].rstrip("/")
    if ":" in address.split("://", 1)[-1] and port.isdigit() and not 0 < int(port) < 65536:
        raise SpecError(option, "port out of range 1..65535", address)


_INTERRUPT_REPORTED = [False]


def report_interrupt(message: str = "interrupted: no results written") -> None:
    """Print a command's interrupt message (and remember that one was printed)."""
    import typer

    _INTERRUPT_REPORTED[0] = True
    try:
        typer.echo(message, err=True)
    except (OSError, ValueError):
        pass


def report_interrupt_once(message: str = "interrupted: no results written") -> None:
    """The generic message, unless the command printed its own."""
    if not _INTERRUPT_REPORTED[0]:
        report_interrupt(message)


@contextlib.contextmanager
def exit_codes(failed: str = "failed",
               interrupted: str = "interrupted: no results written",
               partial: str = "partial result") -> Iterator[None]:
    """The one mapping of outcomes to exit codes, for every command (docs/reliability.md):
    :class:`~dde.errors.SpecError` (invalid input, a destination that is not ours,
    a busy folder) → 2, one line per error; :class:`~dde.errors.SimulationFailure`
    (numerics, a solver that failed) → 3 with its diagnostics and where the partial
    result was kept; :class:`~dde.errors.EnvironmentFailure` (a full disk, a quota, a
    read-only file system, an I/O error, no descriptors or memory left; also such an
    OSError or a MemoryError that reached here unnamed) → 74 with the destination; an
    interrupt (SIGINT, or SIGTERM turned into one) → 130."""
    import typer

    from dde.errors import (
        EnvironmentFailure,
        SimulationFailure,
        environment_failure,
        is_environment_error,
    )
    from dde.io.store import FolderBusy

    previous = signal.getsignal(signal.SIGTERM)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _sigterm_interrupts)
    try:
        yield
    except SpecError as exc:
        for line in str(exc).splitlines() or [""]:
            typer.echo(f"error: {line}", err=True)
        raise typer.Exit(EXIT_INPUT) from None
    except FolderBusy as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(EXIT_INPUT) from None
    except SimulationFailure as exc:
        typer.echo(f"{failed}: {exc}", err=True)
        for k, v in exc.diagnostics.items():
            if k != "message":
                typer.echo(f"  {k}: {v}", err=True)
        if exc.partial:
            typer.echo(f"  {partial} kept (complete = false) in {exc.partial}", err=True)
        raise typer.Exit(EXIT_NUMERICS) from None
    except EnvironmentFailure as exc:
        typer.echo(f"error: environment: {exc} (nothing half-written was kept; free space "
                   "or fix the file system, then run the same command again)", err=True)
        raise typer.Exit(EXIT_ENVIRONMENT) from None
    except (OSError, MemoryError) as exc:
        if not is_environment_error(exc):
            raise
        where = getattr(exc, "filename", None) or "?"
        typer.echo(f"error: environment: {environment_failure(exc, where)}", err=True)
        raise typer.Exit(EXIT_ENVIRONMENT) from None
    except KeyboardInterrupt:
        report_interrupt(interrupted)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    finally:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, previous)


def _sigterm_interrupts(signum, frame):  # SIGTERM ends a command as Ctrl-C does
    raise KeyboardInterrupt

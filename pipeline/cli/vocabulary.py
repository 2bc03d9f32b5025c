"""One option vocabulary for the commands that run things (``dde run``, ``dde optimize``,
``dde sweep``), issue 33:

- ``--out DIR``: this result's own folder, as given (run, optimize, sweep);
- ``--results ROOT``: the results root the default folder goes under, ``results``
  (run, optimize, sweep);
- ``--recording / --no-recording``: write ``recording.rrd`` (rerun.io) or not (run:
  default the spec's ``outputs.rerun``, on; sweep: default off, one per point);
- ``--force``: run again even if up to date; ``--set/-s KEY=VALUE``: an override (in a
  sweep ``v1,v2`` adds an axis); ``--quiet/-q``: no progress bar (every command).

The older ``dde run --no-rerun`` and ``dde sweep --rerun`` still work, with a
deprecation note on stderr (:func:`recording_choice`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

Out = Annotated[Path | None, typer.Option(
    "--out", help="this result's folder, as given (default: <results>/<name>, or "
                  "<results>/<name>+<short hash> when changed by -s)")]
Results = Annotated[Path, typer.Option(
    "--results", help="the results root of the default folder")]
Recording = Annotated[bool | None, typer.Option(
    "--recording/--no-recording", help="write recording.rrd (rerun.io) or not")]
NoRerun = Annotated[bool, typer.Option(
    "--no-rerun", hidden=True, help="deprecated: --no-recording")]
Rerun = Annotated[bool, typer.Option("--rerun", hidden=True, help="deprecated: --recording")]


def recording_choice(recording: bool | None, old_flag: bool, old: str,
                     value_of_old: bool) -> bool | None:
    """``--recording/--no-recording``, or the deprecated ``old`` flag (``--no-rerun``,
    ``--rerun``) with a note on stderr; given both, they must agree."""
    if not old_flag:
        return recording
    new = "--recording" if value_of_old else "--no-recording"
    typer.echo(f"note: {old} is deprecated and will be removed: use {new}", err=True)
    if recording is not None and recording != value_of_old:
        from dde.errors import SpecError

        raise SpecError(old, f"contradicts {'--recording' if recording else '--no-recording'}")
    return value_of_old

"""``dde view results/<name>``: open a run's recording in the bundled rerun viewer
(registered in :mod:`dde.cli.main`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def view(
    result: Annotated[Path, typer.Argument(help="results/<name> (or its recording.rrd)")],
    print_only: Annotated[bool, typer.Option(
        "--print", help="print the viewer command instead of starting it")] = False,
) -> None:
    """Open the recording of a result in the rerun viewer matching the pinned
    rerun-sdk (the same as ``rerun results/<name>/recording.rrd``)."""
    import os
    import shutil
    import sys

    rrd = result / "recording.rrd" if result.is_dir() else result
    if not rrd.is_file() or rrd.suffix != ".rrd":
        typer.echo(f"error: result: no recording at {rrd} (run it with the recording on, "
                   "outputs.rerun: true, without --no-recording)", err=True)
        raise typer.Exit(2)
    exe = Path(sys.executable).with_name("rerun")
    cmd = [str(exe)] if exe.is_file() else [shutil.which("rerun") or "rerun"]
    cmd.append(str(rrd))
    if print_only:
        typer.echo(" ".join(cmd))
        return
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
            or sys.platform == "darwin"):
        typer.echo("error: no display to open the viewer on; copy the file to a machine "
                   f"with one and run: rerun {rrd.name}", err=True)
        raise typer.Exit(2)
    os.execv(cmd[0], cmd)  # the viewer replaces this process

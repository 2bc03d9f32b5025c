"""``dde cache list|clear``: the compiled right-hand sides (registered in
:mod:`dde.cli.main`)."""

from __future__ import annotations

from typing import Annotated

import typer


def cache(action: Annotated[str, typer.Argument(help="list | clear")] = "list") -> None:
    """Show or remove the compiled right-hand sides (built in the background when a
    run's cost model says compiling pays for later runs)."""
    import datetime as dt

    from dde.simulate import compiled

    if action not in ("list", "clear"):
        typer.echo(f"error: action: unknown action (got {action!r}); valid: list, clear",
                   err=True)
        raise typer.Exit(2)
    from dde.cli.options import exit_codes

    with exit_codes():  # DDE_CACHE_DIR (or HOME) a file: exit 2 naming it
        if action == "clear":
            n = compiled.clear_cache()
            typer.echo(f"removed {n} files from {compiled.cache_dir()}")
            return
        entries = compiled.cache_entries()
        where = compiled.cache_dir()
    typer.echo(f"{where}: {sum(e['state'] == 'compiled' for e in entries)} "
               f"compiled, {sum(e['state'] == 'building' for e in entries)} building")
    for e in entries:
        when = dt.datetime.fromtimestamp(e["mtime"]).isoformat(timespec="seconds")
        typer.echo(f"  {e['key']}  {e['state']:<9} {e['bytes'] / 1e6:8.2f} MB  {when}")

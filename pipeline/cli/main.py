"""The ``dde`` command line: run, validate, list, show, equations.

Exit codes (every command, :func:`dde.cli.options.exit_codes`): 0 success, 2 invalid
input (spec, override, path), 3 numerical failure (diagnostics printed, partial
trajectory kept with complete = false), 74 the environment failed (a full disk, a
read-only file system), 130 interrupted.
"""

from __future__ import annotations

import json
import signal
import sys
from pathlib import Path
from typing import Annotated

import typer

from dde.cli import vocabulary as _vocab  # one option vocabulary across commands
from dde.errors import SpecError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="dde: declarative experiments on constrained Lagrangian robots.")

Overrides = Annotated[list[str] | None, typer.Option("--set", "-s", help="key.sub=value")]


def _show_version(value: bool) -> None:
    if value:
        from dde.version import __version__

        typer.echo(f"dde {__version__}")
        raise typer.Exit(0)


@app.callback()
def _options(version: Annotated[bool, typer.Option(
        "--version", callback=_show_version, is_eager=True,
        help="print the version and exit")] = False) -> None:
    """dde: declarative experiments on constrained Lagrangian robots."""


_CONSOLE = [False]  # set by main(): this process is the dde command


def _err(msg: str) -> None:
    typer.echo(msg, err=True)


def _spec_err(prefix: str, exc: Exception) -> None:
    """One line per error (a SpecErrors holds every error of a spec, in file order)."""
    for line in str(exc).splitlines() or [""]:
        _err(f"{prefix}{line}")


def _on_signal(signum, frame):  # turn SIGTERM into a clean KeyboardInterrupt
    raise KeyboardInterrupt




@app.command()
def run(
    spec: Annotated[Path, typer.Argument(help="experiment spec (YAML)")],
    overrides: Overrides = None,
    out: _vocab.Out = None,
    results: _vocab.Results = Path("results"),
    recording: _vocab.Recording = None,
    force: Annotated[bool, typer.Option(help="run again even if up to date")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar")] = False,
    strict: Annotated[bool, typer.Option(
        "--strict", help="exit 3 if the run has warnings (closed-loop sanity: run.json "
        "'warnings'); a missed outputs.expect is exit 3 always")] = False,
    no_rerun: _vocab.NoRerun = False,
) -> None:
    """Run one experiment and write results/<name>/ (trajectory.h5, summary, recording.rrd).

    With overrides (-s key=value) the run goes to results/<name>+<short spec_hash>/:
    the canonical results/<name>/ is never written over.

    A spec with a `sweep:` section runs its base point (the spec as written); use
    `dde sweep` to run the sweep. A spec with an `optimize:` section is solved as
    `dde optimize` solves it.
    """
    from dde.cli.launch import launch
    from dde.cli.options import exit_codes
    from dde.run import single

    if _CONSOLE[0]:  # the dde command itself, not an in-process invocation of the app
        single.STARTUP_S = single.process_age()  # interpreter start-up and imports
    with exit_codes("simulation failed", partial="partial trajectory"):
        recording = _vocab.recording_choice(recording, no_rerun, "--no-rerun", False)
        asked = ["dde", "run", str(spec), *(a for o in overrides or [] for a in ("-s", o)),
                 *(["--out", str(out)] if out is not None else []),
                 *(["--results", str(results)] if str(results) != "results" else []),
                 *({True: ["--recording"], False: ["--no-recording"]}.get(recording, [])),
                 *(["--force"] if force else []),
                 *(["-q"] if quiet else []),
                 *(["--strict"] if strict else [])]  # in-process: the command it stands for
        _judged(lambda: launch(spec, overrides or [], out, force, recording, quiet, asked,
                               results=results, strict=strict))


def _judged(start) -> None:
    """Run ``start()``; a result that misses its spec's ``outputs.expect`` (or has warnings
    under ``--strict``) is exit 3 with what was missed (the result itself is published)."""
    from dde.run.job import ExpectationMissed

    try:
        start()
    except ExpectationMissed as exc:
        _err(f"error: {exc}")
        raise typer.Exit(3) from None


@app.command()
def validate(specs: Annotated[list[Path], typer.Argument(help="specs to check")],
             overrides: Overrides = None,
             deep: Annotated[bool, typer.Option(
                 "--deep", help="also derive, formulate and design the controller (what "
                 "needs the model's equations: LQR nominals, build-time planners)")] = False,
             ) -> None:
    """Check specs without running them: every section, model parameter, terrain and
    controller key (--deep: also the controller design)."""
    from dde.cli.launch import spec_folder
    from dde.cli.options import exit_codes
    from dde.run.job import JobOptions, prepare
    from dde.spec import load_spec

    bad = 0
    with exit_codes():
        for path in specs:
            try:
                job = prepare(load_spec(path, overrides or []), JobOptions(
                    base_dir=spec_folder(path)))
                if deep:
                    job.kind.check(job)
                typer.echo(f"ok    {path} ({job.name}, spec_hash {job.key})")
            except SpecError as exc:
                bad += 1
                _spec_err(f"error {path}: ", exc)
    if bad:
        raise typer.Exit(2)


LIST_HELP = "models|terrains|controllers|formulations|solvers|experiments"


@app.command("list")
def list_(what: Annotated[str, typer.Argument(help=LIST_HELP)] = "models") -> None:
    """List registered models, terrains, controllers, formulations, solvers, or the
    shipped thesis experiments (run them from anywhere: dde run thesis:NAME)."""
    from dde.cli import catalog
    from dde.cli.options import exit_codes

    with exit_codes():
        try:
            text = catalog.describe(what)
        except KeyError:
            _err(f"error: unknown list {what!r}; valid: {', '.join(catalog.LISTS)}")
            raise typer.Exit(2) from None
        typer.echo(text)


@app.command()
def show(path: Annotated[Path, typer.Argument(
             help="results/<name>/trajectory.h5, or with --resolved a spec (thesis:NAME)")],
         resolved: Annotated[bool, typer.Option(
             "--resolved", help="print the spec PATH self-contained: every extends merged, "
             "overrides applied")] = False,
         overrides: Overrides = None) -> None:
    """Summary, spec and solver statistics of a trajectory file; with --resolved, a spec
    with every `extends` merged (save it and it runs on its own, same spec_hash)."""
    from dde.io.hdf5 import read_trajectory

    if resolved:
        _show_resolved(path, overrides or [])
        return
    if not path.is_file():
        _err(f"error: no such file {path}")
        raise typer.Exit(2)
    try:
        traj, attrs = read_trajectory(path)  # checked first: pipeline/io/h5check.py
    except (OSError, ValueError, KeyError, TypeError, IndexError, RecursionError) as exc:
        _err(f"error: {path} is not a dde trajectory file ({' '.join(str(exc).split())[:300]})")
        raise typer.Exit(2) from None
    typer.echo(f"model {attrs.get('model')}  formulation {attrs.get('formulation')}  "
               f"spec_hash {attrs.get('spec_hash')}  complete {traj.complete}")
    wall = attrs.get("wall_s")
    span = f"t = {traj.t[0]:g} .. {traj.t[-1]:g} s" if len(traj.t) else "no samples"
    typer.echo(f"samples {len(traj.t)}  {span}  "
               f"nsteps {attrs.get('nsteps')}  nfev {attrs.get('nfev')}  "
               + (f"simulate {wall:.3f} s" if isinstance(wall, float) else f"wall {wall} s"))
    timings = attrs.get("timings")
    try:
        timings = json.loads(timings) if isinstance(timings, str) else timings
    except ValueError:  # a hand-edited file: shown as it is below, never an internal error
        timings = None
    if isinstance(timings, dict):  # where the run's time went (run.json adds the writing)
        typer.echo("time: " + ", ".join(
            f"{k.removesuffix('_s')} {v:.3f} s" for k, v in timings.items()
            if isinstance(v, int | float) and k != "simulate_s"))
    if "canonical" in attrs:
        typer.echo(f"canonical {attrs['canonical']}  overrides {attrs.get('overrides') or []}")
    if len(traj.t):
        typer.echo("final state:")
        for k, v in traj.final_state().items():
            typer.echo(f"  {k:>16} = {v: .6g}")
    metrics = attrs.get("metrics")
    if metrics:
        typer.echo(f"metrics: {metrics if isinstance(metrics, str) else json.dumps(metrics)}")
    typer.echo("spec:")
    typer.echo(attrs.get("spec", ""))


def _show_resolved(spec: Path, overrides: list[str]) -> None:
    """``dde show --resolved``: the merged spec as YAML, headed by its spec_hash."""
    import yaml

    from dde.run.assemble import resolve
    from dde.spec import load_spec

    try:
        raw = load_spec(spec, overrides)
        built = resolve(raw)
    except SpecError as exc:
        _err(f"error: {exc}")
        raise typer.Exit(2) from None
    typer.echo(f"# {spec}{''.join(f' -s {o}' for o in overrides)}: every extends merged "
               f"(dde show --resolved)\n# spec_hash {built.spec_hash}")
    typer.echo(yaml.safe_dump(raw, sort_keys=False, allow_unicode=True, width=100).rstrip())


@app.command()
def equations(model: Annotated[str, typer.Argument(help="model name")],
              latex: Annotated[bool, typer.Option(help="print LaTeX")] = False,
              out: Annotated[Path | None, typer.Option(
                  "--out", help="write a compilable LaTeX document (e.g. equations.tex)")]
              = None) -> None:
    """The derived equations of motion and constraints of a model. With --latex: one
    LaTeX equation per line in the matrix form M q̈ + C q̇ + g + b q̇ = B τ + Aᵀ λ
    (2.29), entries of M, C q̇, g, b q̇ and A and common subexpressions named apart,
    lines of at most 200 characters; --out FILE writes them as a LaTeX document."""
    from dde.cli import catalog
    from dde.cli.options import exit_codes
    from dde.io.store import check_file_destination, write_file

    with exit_codes():
        try:
            if out is not None:
                # the destination rule before any derivation: a regular file or nothing
                # (a FIFO, a device, a folder or a symbolic link is exit 2, untouched)
                check_file_destination(out, "--out")
                text = catalog.equations(model, document=True)
                write_file(out, text.encode(), "--out")
                typer.echo(f"wrote {out}")
                return
            typer.echo(catalog.equations(model, latex=latex))
        except KeyError:
            from dde.models import model_names

            _err(f"error: unknown model {model!r}; valid: {', '.join(model_names())}")
            raise typer.Exit(2) from None


def _register_extra_commands() -> None:
    from dde.cli.control import controllability

    app.command()(controllability)


_register_extra_commands()


def _register_sweep_command() -> None:  # dde sweep (pipeline/cli/sweep.py)
    from dde.cli.cache import cache
    from dde.cli.reproduce import reproduce
    from dde.cli.sweep import sweep
    from dde.cli.view import view

    app.command("sweep")(sweep)
    app.command("reproduce")(reproduce)
    app.command("cache")(cache)
    app.command("view")(view)


_register_sweep_command()


def _register_optimize_command() -> None:  # dde optimize (pipeline/cli/optimize.py)
    from dde.cli.optimize import optimize

    app.command("optimize")(optimize)


_register_optimize_command()
app.add_typer(__import__("dde.cli.model", fromlist=["APP"]).APP)  # new, check, linearize
app.add_typer(__import__("dde.cli.runs", fromlist=["APP"]).APP)  # runs, runs diff (issue 33)


def main() -> None:  # pragma: no cover
    """Entry point: no traceback for unexpected errors unless DDE_DEBUG is set."""
    import os

    from dde.threads import single_threaded_blas

    # SIGTERM ends every command as Ctrl-C does (exit 130, nothing half written), from
    # the first moment the command runs
    signal.signal(signal.SIGTERM, _on_signal)
    _CONSOLE[0] = True
    from dde.cli import launch

    launch.CONSOLE[0] = True
    single_threaded_blas()  # before numpy loads: the program, not the shell, decides
    from dde.cli import options

    options._INTERRUPT_REPORTED[0] = False  # this invocation's own message, once
    report_interrupt_once = options.report_interrupt_once
    try:
        app()
    except SystemExit as done:
        if done.code == 130:  # typer/click exit 130 silently on an interrupt while parsing
            report_interrupt_once()
        _exit_now(done.code)
        raise
    except KeyboardInterrupt:  # Ctrl-C before a command reached its own handler
        report_interrupt_once()
        raise SystemExit(130) from None
    except Exception as exc:  # noqa: BLE001
        if os.environ.get("DDE_DEBUG"):
            raise
        from dde.errors import environment_failure, is_environment_error

        if is_environment_error(exc):  # a command without exit_codes: still the machine's
            where = getattr(exc, "filename", None) or "?"
            _err(f"error: environment: {environment_failure(exc, where)}")
            raise SystemExit(options.EXIT_ENVIRONMENT) from None
        _err(f"internal error: {type(exc).__name__}: {exc} (set DDE_DEBUG=1 for a traceback)")
        raise SystemExit(1) from None
    finally:  # main() called in-process (a test): later in-process commands are not it
        _CONSOLE[0] = launch.CONSOLE[0] = False


def _exit_now(code) -> None:
    """Leave without the interpreter's teardown (0.3 s with casadi, rerun, pandas and h5py
    loaded: freeing memory the OS frees anyway). Every result is already closed, flushed
    and fsync'ed when a command returns; with another thread still running (a Dask
    client, say) the ordinary exit is kept."""
    import os
    import threading

    if threading.active_count() > 1:
        return
    status = 0 if code is None else code if isinstance(code, int) else 1
    if not isinstance(code, (int, type(None))):
        _err(str(code))
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        return
    os._exit(status)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(app())

"""The ``dde`` command line (typer); ``main`` is the console-script entry point."""


def main() -> None:  # pragma: no cover - the console script
    """Signals first, then the (0.1 s) imports: a SIGINT or SIGTERM at any moment after
    the interpreter started is exit 130 with a message (docs/reliability.md)."""
    import signal
    import sys

    def interrupted(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupted)
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        from dde.cli.main import main as _main
    except KeyboardInterrupt:
        sys.stderr.write("interrupted: no results written\n")
        raise SystemExit(130) from None
    _main()

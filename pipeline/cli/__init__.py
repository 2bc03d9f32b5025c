"""The ``dde`` command line (typer); ``main`` is the console-script entry point."""


def main() -> None:  # pragma: no cover - the console script
    from pipeline.cli.main import main as _main

    _main()

"""The suite's in-process CLI (tests.helpers.reuse_click_commands): typer's CliRunner
reuses the click command built for an app, and builds a new one when the app's
registrations change."""

from __future__ import annotations

import typer
import typer.testing
from typer.testing import CliRunner

from dde.cli.main import app


def test_the_command_of_dde_is_built_once_and_answers_as_a_fresh_one():
    first = typer.testing._get_command(app)
    assert typer.testing._get_command(app) is first
    fresh = typer.main.get_command(app)
    runner = CliRunner()
    for args in (["--version"], ["list", "models"], ["validate", "missing.yaml"]):
        reused = runner.invoke(app, args)
        again = runner.invoke(app, args)
        assert (reused.exit_code, reused.stdout, reused.stderr) == \
            (again.exit_code, again.stdout, again.stderr)
    assert sorted(first.commands) == sorted(fresh.commands)


def test_a_command_registered_later_is_seen():
    demo = typer.Typer()

    @demo.command()
    def one() -> None:
        print("one")

    @demo.command()
    def two() -> None:
        print("two")

    runner = CliRunner()
    assert runner.invoke(demo, ["one"]).stdout == "one\n"
    assert runner.invoke(demo, ["three"]).exit_code == 2  # not there yet

    @demo.command()
    def three() -> None:
        print("three")

    res = runner.invoke(demo, ["three"])
    assert (res.exit_code, res.stdout) == (0, "three\n")

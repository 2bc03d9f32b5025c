"""The hostile corpus (tests/hostile/corpus.py) through the dde command, in process: each
case gives its exit code and keywords, never an internal error, and an input error
leaves no results/ folder (docs/reliability.md)."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from dde.cli.main import app
from tests.hostile.corpus import CASES, NUMERIC_CASES, Case, materialize


def invoke(case: Case, root, monkeypatch):
    materialize(case, root)
    cwd = root / case.cwd
    monkeypatch.chdir(cwd)
    res = CliRunner().invoke(app, case.argv)
    return res, res.stdout + res.stderr, cwd


def check(case: Case, res, output: str, cwd) -> None:
    assert not (res.exception and not isinstance(res.exception, SystemExit)), (
        f"{case.id}: internal error {res.exception!r}")
    assert "internal error" not in output
    assert res.exit_code == case.exit, f"{case.id}: exit {res.exit_code}: {output[-800:]}"
    for word in case.keywords:
        assert word in output, f"{case.id}: {word!r} not in {output[-800:]!r}"
    for secret in case.forbidden:
        assert secret not in output, f"{case.id}: echoed {secret!r}"
    if not case.creates_results:
        assert not (cwd / "results").exists(), f"{case.id}: created results/"


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_hostile_input_is_refused_by_name(case, tmp_path, monkeypatch, hang_guard):
    with hang_guard(60):  # a CPU-time guard against a hang, not a timing assertion
        res, output, cwd = invoke(case, tmp_path, monkeypatch)
    check(case, res, output, cwd)


@pytest.mark.parametrize("case", NUMERIC_CASES, ids=[c.id for c in NUMERIC_CASES])
def test_a_run_that_cannot_progress_spends_its_step_budget(case, tmp_path, monkeypatch,
                                                          hang_guard):
    with hang_guard(120):
        res, output, cwd = invoke(case, tmp_path, monkeypatch)
    check(case, res, output, cwd)
    # the diagnosis: the steps counted, a step size, and the partial trajectory kept
    assert "mean_step_size" in output and "steps: " in output
    assert len(list((cwd / "results").glob("*-failed/trajectory.h5"))) == 1


def test_the_corpus_covers_every_attack_kind():
    kinds = {c.id.split("-")[0] for c in CASES}
    assert kinds >= {"spec", "extends", "heightmap", "budget", "sweep", "run", "show",
                     "controllability", "unused", "max", "schedule"}

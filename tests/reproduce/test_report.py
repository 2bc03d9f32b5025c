"""make reproduce: exit status and clean failure lines, the verdict vocabulary (enforced),
"Beyond the thesis", the calibrated parameters and the tally in REPRODUCTION.md."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
import yaml

import dde.figures as figures
from dde.figures import BEYOND_VERDICTS, VERDICTS, Outcome
from dde.figures.base import Entry
from dde.registry import Registry
from dde.reproduce import build as reproduce
from dde.reproduce.report import Failure, anchor, tally

ROOT = Path(__file__).resolve().parents[2]
ERRATA = ROOT / "docs" / "errata.md"


# --------------------------------------------------------------------------- the vocabulary
def test_an_unknown_verdict_is_an_error():
    with pytest.raises(ValueError, match="unknown verdict 'qualitatively reproduced'"):
        Outcome([], verdict="qualitatively reproduced")


def test_reproduced_needs_a_tolerance_and_differs_a_reason():
    with pytest.raises(ValueError, match="tolerance"):
        Outcome([], verdict="reproduced")
    with pytest.raises(ValueError, match="reason"):
        Outcome([], verdict="differs")
    with pytest.raises(ValueError, match="reason"):
        Outcome([], verdict="not a data figure")
    assert Outcome([], verdict="reproduced", tolerance="1e-6 m").verdict == "reproduced"


def test_a_stated_tolerance_that_is_missed_is_differs():
    """Issue 30: an entry judged by a tolerance is reproduced or differs, never 'in shape'."""
    with pytest.raises(ValueError, match="stated tolerance"):
        Outcome([], verdict="reproduced in shape", tolerance="within 10 %")
    assert Outcome([], verdict="differs", tolerance="within 10 %",
                   reason="-30 %").verdict == "differs"


def test_the_vocabulary_is_the_issues():
    assert list(VERDICTS) == ["reproduced", "reproduced in shape", "differs",
                              "not a data figure"]
    assert {"target met", "consistent with the target", "target missed"} <= set(
        BEYOND_VERDICTS)


def _headings() -> set[str]:
    return {line.lstrip("#").strip() for line in ERRATA.read_text().splitlines()
            if line.startswith("#")}


def _errata_literals() -> list[tuple[str, str]]:
    """Every ``errata="..."`` string written in the figure modules."""
    found = []
    for path in sorted((ROOT / "pipeline" / "figures").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.keyword) and node.arg == "errata":
                value = ast.literal_eval(node.value)
                if value:
                    found.append((path.name, value))
    return found


def test_every_errata_reference_is_a_heading_of_docs_errata():
    from dde.figures.calibrated import CALIBRATED

    refs = _errata_literals() + [("calibrated.py", c.errata) for c in CALIBRATED if c.errata]
    assert len(refs) >= 8
    headings = _headings()
    assert [r for r in refs if r[1] not in headings] == []


def test_the_issues_named_entries_are_judged_honestly():
    """Fig. 4.2 (36.7 % overshoot) and Figs. 5.16/5.18 (0.52 m excursion) can only be
    'reproduced' / 'in shape' if their claim holds; Fig. 4.10 is a schematic."""
    import inspect

    from dde.figures import chapter4, chapter4_3d, chapter5_3

    src = inspect.getsource(chapter4.fig_4_2)
    assert "claim_holds = ts <= 0.25 and overshoot <= 0.02" in src
    assert 'verdict="not a data figure"' in inspect.getsource(chapter4_3d.fig_4_10)
    assert "unperturbed = worst <= UNPERTURBED" in inspect.getsource(chapter5_3._xy_fig)
    assert chapter5_3.UNPERTURBED < 0.52


# --------------------------------------------------------------------------- the run
def _fake_registry(monkeypatch, entries: dict) -> Registry:
    reg = Registry("figure")
    for key, draw in entries.items():
        reg.register(key, Entry(key, f"caption of {key}", [], draw))
    monkeypatch.setattr(figures, "REGISTRY", reg)
    return reg


def _isolated(tmp_path, monkeypatch):
    empty = tmp_path / "experiments"
    (empty / "sweeps").mkdir(parents=True)
    monkeypatch.setattr(reproduce, "EXPERIMENTS", empty)
    monkeypatch.setattr(reproduce, "SWEEPS", empty / "sweeps")
    monkeypatch.setattr(reproduce, "RESULTS", tmp_path / "results")
    monkeypatch.setattr(reproduce, "discover", lambda root=empty: [])
    monkeypatch.chdir(tmp_path)


def _good(results: Path, out: Path) -> Outcome:
    out.mkdir(parents=True, exist_ok=True)
    (out / "good.csv").write_text("a\n1\n")
    return Outcome([out / "good.csv"], verdict="reproduced", tolerance="exact")


def _broken(results: Path, out: Path) -> Outcome:
    raise RuntimeError("boom: the figure cannot be drawn\nsecond line")


def test_reproduce_exits_nonzero_on_a_broken_figure_without_traceback(tmp_path, monkeypatch,
                                                                      capsys):
    _isolated(tmp_path, monkeypatch)
    _fake_registry(monkeypatch, {"table-good": _good, "fig-broken": _broken})
    assert reproduce.reproduce() == 1
    err = capsys.readouterr().err
    assert "FAILED fig-broken: RuntimeError: boom: the figure cannot be drawn" in err
    assert "Traceback" not in err and "second line" not in err
    md = (tmp_path / "results" / "REPRODUCTION.md").read_text()
    assert "| [fig-broken](#fig-broken) | **failed**: RuntimeError: boom" in md
    assert "| [table-good](#table-good) | reproduced |" in md
    assert "1 reproduced, 0 reproduced in shape, 0 differs, 0 not a data figure" in md
    assert "; 1 failed" in md


def test_debug_prints_the_traceback(tmp_path, monkeypatch, capsys):
    _isolated(tmp_path, monkeypatch)
    _fake_registry(monkeypatch, {"fig-broken": _broken})
    assert reproduce.reproduce(debug=True) == 1
    assert "Traceback" in capsys.readouterr().err


def test_reproduce_exits_zero_and_prints_the_tally_when_all_is_well(tmp_path, monkeypatch,
                                                                    capsys):
    _isolated(tmp_path, monkeypatch)
    _fake_registry(monkeypatch, {"table-good": _good})
    assert reproduce.reproduce() == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out[-1].startswith("verdicts: 1 reproduced, 0 reproduced in shape")
    assert out[-1].endswith("0 failed")


def test_a_figure_with_an_unknown_verdict_fails_the_run(tmp_path, monkeypatch, capsys):
    def bad_word(results, out):
        return Outcome([], verdict="mostly reproduced")

    _isolated(tmp_path, monkeypatch)
    _fake_registry(monkeypatch, {"fig-word": bad_word})
    assert reproduce.reproduce() == 1
    assert "FAILED fig-word: ValueError: unknown verdict 'mostly reproduced'" in (
        capsys.readouterr().err)


def test_a_missing_input_run_is_one_clean_line(tmp_path, monkeypatch):
    reg = _fake_registry(monkeypatch, {})
    reg.register("fig-needs", Entry("fig-needs", "c", ["no-such-run"], _good))
    oc = reproduce.draw_one("fig-needs", reg["fig-needs"], tmp_path)
    assert isinstance(oc, Failure)
    assert oc.message.startswith("input not available") and "no-such-run/trajectory.h5" in (
        oc.message)


# --------------------------------------------------------------------------- the sections
TINY = {"model": {"name": "pendulum"}, "initial": {"q": {"x": 1.0, "y": 0.0}},
        "horizon": {"t_end": 0.2, "dt": 0.01}, "outputs": {"rerun": False}}


def _beyond_met(results, out):
    return Outcome([], verdict="target met", reason="3 % against a 5 % target")


def test_beyond_the_thesis_holds_every_ext_key(tmp_path, monkeypatch):
    _isolated(tmp_path, monkeypatch)
    _fake_registry(monkeypatch, {"table-good": _good, "fig-ext-demo": _beyond_met,
                                 "ext-demo-table": _good})
    assert reproduce.reproduce() == 1  # the ext- table uses a thesis verdict
    md = (tmp_path / "results" / "REPRODUCTION.md").read_text()
    thesis, beyond = md.split("## Beyond the thesis")
    beyond = beyond.split("## Entries")[0]
    assert "fig-ext-demo" in beyond and "target met" in beyond
    assert "ext-demo-table" in beyond and "verdict 'reproduced' of an entry beyond" in beyond
    assert "fig-ext-demo" not in thesis.split("## Calibrated parameters")[0]


def test_thesis_only_leaves_out_every_ext_spec_sweep_and_entry(tmp_path, monkeypatch):
    """``--thesis-only``: the ext- entries are not drawn, the ext- specs and sweeps not run,
    and the report says so (the thesis' own entries as usual)."""
    _isolated(tmp_path, monkeypatch)
    drawn = []

    def ext_entry(results, out):
        drawn.append("ext")
        return _beyond_met(results, out)

    _fake_registry(monkeypatch, {"table-good": _good, "fig-ext-demo": ext_entry})
    specs = tmp_path / "specs"
    specs.mkdir()
    for stem in ("fig-9.9-demo", "ext-demo"):
        (specs / f"{stem}.yaml").write_text(yaml.safe_dump({**TINY, "name": stem}))
    sweeps = tmp_path / "sweeps"
    sweeps.mkdir()
    for stem in ("demo-sweep", "ext-demo-sweep"):
        (sweeps / f"{stem}.yaml").write_text(yaml.safe_dump(
            {**TINY, "name": f"{stem}-point",
             "sweep": {"name": stem, "method": "grid",
                       "parameters": {"model.params.m": [1.0]}}}))
    monkeypatch.setattr(reproduce, "discover", lambda root=specs: sorted(specs.glob("*.yaml")))
    monkeypatch.setattr(reproduce, "SWEEPS", sweeps)
    assert reproduce.reproduce(jobs=1, thesis_only=True) == 0
    results = tmp_path / "results"
    assert (results / "fig-9.9-demo" / "run.json").is_file()
    assert (results / "demo-sweep" / "sweep.csv").is_file()
    assert not (results / "ext-demo").exists() and not (results / "ext-demo-sweep").exists()
    assert drawn == []
    md = (results / "REPRODUCTION.md").read_text()
    assert "Generated by `make reproduce-thesis`" in md
    beyond = md.split("## Beyond the thesis")[1].split("## Entries")[0]
    assert "--thesis-only" in beyond and "fig-ext-demo" not in beyond
    assert "| [table-good](#table-good) | reproduced |" in md
    # the full run draws the ext- entry and runs the ext- spec and sweep
    assert reproduce.reproduce(jobs=1) == 0
    assert drawn == ["ext"]
    assert (results / "ext-demo" / "run.json").is_file()
    assert (results / "ext-demo-sweep" / "sweep.csv").is_file()


def test_a_sweep_figure_is_redrawn_only_when_its_table_changes(tmp_path, monkeypatch):
    """A figure drawn from a sweep (input ``sweeps/<name>``) is keyed on the sweep's
    table: a second reproduce with nothing changed reuses it, a changed table redraws."""
    calls = []

    def from_sweep(results, out):
        calls.append(1)
        return _good(results, out)

    reg = _fake_registry(monkeypatch, {})
    reg.register("fig-sweepy", Entry("fig-sweepy", "c", ["sweeps/demo"], from_sweep))
    results = tmp_path / "results"
    (results / "demo").mkdir(parents=True)
    (results / "demo" / "sweep.csv").write_text("k,x\n1,2\n")
    reproduce.draw_all(results, progress=False)
    reproduce.draw_all(results, progress=False)
    assert len(calls) == 1
    (results / "demo" / "sweep.csv").write_text("k,x\n1,3\n")
    reproduce.draw_all(results, progress=False)
    assert len(calls) == 2


def test_beyond_the_thesis_renders_with_none_present(tmp_path, monkeypatch):
    _isolated(tmp_path, monkeypatch)
    _fake_registry(monkeypatch, {"table-good": _good})
    assert reproduce.reproduce() == 0
    md = (tmp_path / "results" / "REPRODUCTION.md").read_text()
    assert "## Beyond the thesis" in md and "None registered." in md
    head = md.split("## Thesis figures and tables")[0]
    for word in (*VERDICTS, *BEYOND_VERDICTS):  # defined at the top
        assert f"| **{word}** |" in head


def test_calibrated_parameters_list_the_sfeir_half_axle(tmp_path, monkeypatch):
    _isolated(tmp_path, monkeypatch)
    _fake_registry(monkeypatch, {"table-good": _good})
    reproduce.reproduce()
    md = (tmp_path / "results" / "REPRODUCTION.md").read_text()
    cal = md.split("## Calibrated parameters")[1].split("## Beyond the thesis")[0]
    assert "| Sfeir half axle L | 0.675 m |" in cal and "22.1323 s" in cal


def test_tally_counts_failures_apart():
    oc = Outcome([], verdict="reproduced in shape")
    c = tally([("a", oc), ("b", oc), ("c", Failure("c", "x"))])
    assert c["reproduced in shape"] == 2 and c["failed"] == 1


def test_anchor_matches_github():
    assert anchor("fig-4.2") == "fig-42"
    assert anchor("Eq. 4.34: a force balance, not the acceleration") == (
        "eq-434-a-force-balance-not-the-acceleration")


def test_the_sfeir_sweep_spans_the_issues_range():
    import yaml

    spec = yaml.safe_load((ROOT / "experiments" / "sweeps" / "sfeir-half-axle.yaml").read_text())
    values = spec["sweep"]["parameters"]["model.params.L"]
    assert min(values) == 0.25 and max(values) == 1.0 and 0.675 in values
    assert spec["sweep"]["parameters"]["controller.correction"] == ["uncorrected", "corrected"]
    assert "fig-sweep-sfeir-L" in figures.REGISTRY


def test_quick_thins_every_grid_axis_to_first_middle_last(tmp_path):
    import yaml

    spec = {"name": "tiny-point", "model": {"name": "pendulum"},
            "initial": {"q": {"x": 1.0, "y": 0.0}}, "horizon": {"t_end": 2.0, "dt": 0.01},
            "outputs": {"rerun": False},
            "sweep": {"name": "tiny", "method": "grid",
                      "parameters": {"model.params.m": [1.0, 2.0, 3.0, 4.0, 5.0],
                                     "model.params.l": "linspace(1, 2, 2)"}}}
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(spec))
    raw = reproduce.quick_sweep(path)
    assert raw["horizon"]["t_end"] == 2.0 * reproduce.QUICK_FRACTION
    assert raw["sweep"]["parameters"]["model.params.m"] == [1.0, 3.0, 5.0]
    assert raw["sweep"]["parameters"]["model.params.l"] == "linspace(1, 2, 2)"  # 2 values: kept


def test_quick_cuts_a_sampled_sweep_to_a_handful_of_draws(tmp_path):
    """QUICK mode: a Monte-Carlo sweep keeps its distributions and seed, its count drops
    to QUICK_DRAWS, its grid axes are thinned like a grid sweep's."""
    import yaml

    from dde.batch.sweep import plan_from_raw

    spec = {"name": "mc-point", "model": {"name": "pendulum"},
            "initial": {"q": {"x": 1.0, "y": 0.0}}, "horizon": {"t_end": 2.0, "dt": 0.01},
            "outputs": {"rerun": False},
            "sweep": {"name": "mc", "method": "monte_carlo", "count": 100, "seed": 3,
                      "parameters": {"model.params.m": [1.0, 2.0]},
                      "grid": {"model.params.l": [1.0, 1.5, 2.0, 2.5, 3.0]}}}
    path = tmp_path / "mc.yaml"
    path.write_text(yaml.safe_dump(spec))
    raw = reproduce.quick_sweep(path)
    assert raw["horizon"]["t_end"] == 2.0 * reproduce.QUICK_FRACTION
    sec = raw["sweep"]
    assert sec["count"] == reproduce.QUICK_DRAWS and sec["seed"] == 3
    assert sec["grid"]["model.params.l"] == [1.0, 2.0, 3.0]
    assert sec["parameters"] == {"model.params.m": [1.0, 2.0]}
    plan = plan_from_raw(raw, design=False)
    assert len(plan.runs) == 3 * reproduce.QUICK_DRAWS
    assert all(1.0 <= r.values["model.params.m"] < 2.0 for r in plan.runs)


def test_the_shipped_monte_carlo_sweeps_draw_the_same_goals_for_both_loops():
    """Closed and open loop meet the same random problems: the goal draws are the same
    columns of the same seeded generator (docs/extensions.md, Monte Carlo)."""
    from dde.batch.sweep import plan_sweep

    closed, opened = (plan_sweep(ROOT / "experiments" / "sweeps" / f"ext-montecarlo-{n}.yaml",
                                 design=False) for n in ("lqr", "open"))
    assert len(closed.runs) == len(opened.runs) >= 6
    for c, o in zip(closed.runs, opened.runs, strict=True):
        assert c.raw["controller"]["reference"]["goal"] == o.raw["controller"]["goal"]
        assert c.raw["terrain"] == o.raw["terrain"]
        g = c.raw["controller"]["reference"]["goal"]
        assert np.hypot(g[0], g[1]) <= 30.0 and 15.0 <= c.raw["controller"]["reference"][
            "radius"] <= 20.0
    assert {r.raw["terrain"]["seed"] for r in closed.runs} == {1, 2, 3}


def test_fig_4_2_differs_on_the_thesis_run(dde, tmp_path, monkeypatch):
    """The thesis' one quantitative claim for Fig. 4.2 (0.5 rad/s in 0.2 s, no overshoot)
    does not hold with the printed gains (docs/errata.md, 4.16): the verdict says so."""
    monkeypatch.chdir(tmp_path)  # never run the CLI inside the repository
    spec = ROOT / "experiments" / "fig-4.2-wheel2d-flat.yaml"
    results = tmp_path / "results"
    res = dde("run", str(spec), "--out", str(results / "fig-4.2-wheel2d-flat"), "--no-recording",
              "-q")
    assert res.exit_code == 0, res.output
    oc = reproduce.draw_one("fig-4.2", figures.REGISTRY["fig-4.2"], results)
    assert isinstance(oc, Outcome), oc
    assert oc.verdict == "differs" and oc.errata == "Chapter 4"
    assert "overshoots by 36.7%" in oc.reason  # measured, not typed: (max θ̇ − 0.5)/0.5

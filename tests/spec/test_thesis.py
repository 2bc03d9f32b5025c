"""``thesis:<name>``: the shipped experiments by name, in ``dde run|validate|show`` and in
``extends:`` (pipeline/spec/thesis.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from dde.errors import SpecError
from dde.run.assemble import resolve as resolve_spec
from dde.spec import load_spec
from dde.spec.thesis import catalog, experiments, experiments_root, resolve

REPO = Path(__file__).resolve().parents[2]


def test_names_and_relative_paths_resolve_to_the_shipped_spec():
    root = experiments_root()
    assert resolve("thesis:fig-4.4-wheel2d-bump") == root / "fig-4.4-wheel2d-bump.yaml"
    assert resolve("thesis:drift-disk-driven-gear") == root / "drift" / "disk-driven-gear.yaml"
    assert resolve("thesis:drift/disk-driven-gear") == root / "drift" / "disk-driven-gear.yaml"
    assert resolve("thesis:fig-4.2-wheel2d-flat.yaml") == root / "fig-4.2-wheel2d-flat.yaml"
    assert resolve("some/spec.yaml") == Path("some/spec.yaml")  # other paths untouched


def test_the_runnable_experiments_are_what_reproduce_runs():
    from dde.reproduce import build as reproduce

    listed = {path.resolve() for _, path in experiments()}
    assert listed == {p.resolve() for p in reproduce.discover(REPO / "experiments")}
    names = [name for name, _ in experiments()]
    assert len(names) == len(set(names)) == len(listed)
    assert sum(not n.startswith("ext-") for n in names) == 66  # the thesis' own experiments
    for name, path in experiments():
        assert load_spec(path)["name"] == name


def test_an_unknown_name_is_a_spec_error_with_suggestions():
    with pytest.raises(SpecError) as info:
        resolve("thesis:fig-4.4-wheel2d-bmp")
    assert info.value.path == "spec"
    assert "did you mean thesis:fig-4.4-wheel2d-bump" in str(info.value)
    with pytest.raises(SpecError):
        resolve("thesis:")


def test_load_spec_and_extends_accept_thesis_names(tmp_path):
    by_name = load_spec("thesis:fig-4.4-wheel2d-bump")
    assert by_name == load_spec(REPO / "experiments" / "fig-4.4-wheel2d-bump.yaml")
    mine = tmp_path / "mine.yaml"  # a spec of one's own, anywhere, on a thesis base
    mine.write_text("extends: thesis:fig-4.2-wheel2d-flat\nname: stiffer\n"
                    "model: {params: {k: 150.0}}\n")
    raw = load_spec(mine)
    assert raw["name"] == "stiffer" and raw["model"]["params"]["k"] == 150.0
    assert raw["controller"] == load_spec("thesis:fig-4.2-wheel2d-flat")["controller"]
    assert "extends" not in raw


def test_cli_run_validate_and_show_resolved(dde, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ok = dde("validate", "thesis:fig-4.2-wheel2d-flat")
    h = resolve_spec(load_spec("thesis:fig-4.2-wheel2d-flat")).spec_hash
    assert ok.exit_code == 0 and h in ok.stdout
    shown = dde("show", "--resolved", "thesis:drift-pendulum-free-gear", "-s",
                "horizon.t_end=2")
    assert shown.exit_code == 0, shown.output
    spec = yaml.safe_load(shown.stdout)
    assert "extends" not in spec and spec["horizon"]["t_end"] == 2
    assert spec["formulation"]["method"] == "gear"  # from the child
    assert spec["model"]["name"] == "pendulum"  # from the base _pendulum-free.yaml
    (tmp_path / "alone.yaml").write_text(shown.stdout)
    want = resolve_spec(load_spec("thesis:drift-pendulum-free-gear", ["horizon.t_end=2"]))
    assert resolve_spec(load_spec(tmp_path / "alone.yaml")).spec_hash == want.spec_hash
    assert f"# spec_hash {want.spec_hash}" in shown.stdout
    bad = dde("show", "--resolved", "thesis:nope")
    assert bad.exit_code == 2 and "no thesis experiment named 'nope'" in bad.stderr
    assert catalog()  # the catalogue is cached, still complete

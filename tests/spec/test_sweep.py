"""The ``sweep:`` section as part of a spec: validated at spec load (``dde validate``,
``dde run``: exit 2 naming the field and what is valid), inert otherwise (``dde run``
runs the base point, the spec_hash ignores the section), and composed by ``extends``
and ``-s`` overrides like any other section."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from dde.batch.sweep import plan_sweep
from dde.cli.main import app
from dde.errors import SpecError
from dde.run.assemble import resolve
from dde.spec import load_spec, validate_structure

BASE = {
    "name": "sweep-spec",
    "model": {"name": "flexible_wheel_2d", "params": {"k": 100.0}},
    "terrain": {"type": "gaussian", "center": [0.3, 0.0], "amplitude": 0.2,
                "sigma": [0.5, 1.0]},
    "horizon": {"t_end": 0.2, "dt": 0.01},
    "outputs": {"rerun": False},
}
GRID = {"parameters": {"model.params.k": [100, 200], "terrain.amplitude": [0.1, 0.3]}}


def write(folder: Path, name: str, data: dict) -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def cli(*args: str):
    return CliRunner().invoke(app, [*args])


# --------------------------------------------------------------------------- malformed: exit 2

BAD = [  # (sweep section, field named, a piece of what is valid)
    ({"count": 0, "method": "lhs"}, "sweep.count", "an integer from 1 to 100000"),
    ({"count": "ten", "method": "lhs"}, "sweep.count", "an integer from 1 to 100000"),
    ({**GRID, "count": 5}, "sweep.count", "only methods random, lhs and monte_carlo"),
    ({**GRID, "seed": 1}, "sweep.seed", "only methods random, lhs and monte_carlo"),
    ({**GRID, "counts": 5}, "sweep.counts: unknown key", "valid: name, method, parameters"),
    ({**GRID, "method": "sobol"}, "sweep.method", "valid: grid, random, lhs, monte_carlo"),
    ({"method": "lhs", "count": 4, "seed": -1}, "sweep.seed", "an integer >= 0"),
    ({"name": "../escape"}, "sweep.name", "letters, digits"),
    ({"parameters": {"modle.params.k": [1, 2]}}, "sweep.parameters.modle.params.k",
     "valid: model, formulation, terrain"),
    ({"parameters": {"model.params.k": 5}}, "sweep.parameters.model.params.k",
     "range(a, b, step)"),
    ({"parameters": {"terrain.amplitude": "range(0, 1, 0)"}},
     "sweep.parameters.terrain.amplitude", "step must not be 0"),
    ({"parameters": [1, 2]}, "sweep.parameters", "a mapping of swept spec keys"),
    ({"method": "lhs", "count": 4, "parameters": {"model.params.k": [1, 2, 3]}},
     "sweep.parameters.model.params.k", "[low, high]"),
    ({"method": "lhs", "count": 4, "grid": {"model.params.k": [1, 2]},
      "parameters": {"model.params.k": [1, 2]}}, "sweep.parameters.model.params.k",
     "both a grid axis and a distribution"),
    ({"grid": {"model.params.k": [1, 2]}}, "sweep.grid", "only for random/lhs"),
    (5, "sweep: must be a mapping", "got 5"),
]


@pytest.mark.parametrize(("sweep", "field", "valid"), BAD)
def test_a_malformed_sweep_section_is_an_invalid_spec(sweep, field, valid):
    with pytest.raises(SpecError) as info:
        validate_structure({**BASE, "sweep": sweep})
    text = str(info.value)
    assert text.startswith(field.split(":")[0] + ":"), text
    assert field in text and valid in text, text


@pytest.mark.parametrize("command", ["validate", "run"])
@pytest.mark.parametrize(("sweep", "field", "valid"), [BAD[0], BAD[2], BAD[4], BAD[8]])
def test_validate_and_run_exit_2_on_a_malformed_sweep(tmp_path, monkeypatch, command, sweep,
                                                      field, valid):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, "spec.yaml", {**BASE, "sweep": sweep})
    res = cli(command, str(path))
    assert res.exit_code == 2, res.output
    assert field in res.output and valid in res.output
    assert not (tmp_path / "results").exists()


def test_what_only_the_sweep_command_line_completes_is_not_required_in_the_spec():
    """dde sweep may add axes (-s key=...), distributions and --count: a section
    that leaves them to the command line is a valid spec."""
    for sweep in ({"name": "later"}, {"method": "lhs", "count": 8, "seed": 2},
                  {"method": "random", "parameters": {"model.params.k": [100, 200]}}, {}):
        assert validate_structure({**BASE, "sweep": sweep}).sweep is not None


# --------------------------------------------------------------------------- inert otherwise


def test_the_sweep_section_is_not_part_of_the_resolved_spec_nor_its_hash():
    plain = resolve(BASE)
    with_sweep = resolve({**BASE, "sweep": GRID})
    other = resolve({**BASE, "sweep": {**GRID, "name": "other"}})
    # the resolved spec keeps its key (so hashes of specs without a sweep are unchanged)
    assert "sweep" in plain.resolved and plain.resolved["sweep"] is None
    assert with_sweep.resolved == plain.resolved
    assert with_sweep.spec_hash == plain.spec_hash == other.spec_hash
    assert with_sweep.spec.sweep.parameters == GRID["parameters"]  # validated, kept on Spec
    assert resolve({**BASE, "model": {**BASE["model"], "params": {"k": 200.0}}}).spec_hash \
        != plain.spec_hash


def test_dde_run_of_a_sweep_spec_runs_its_base_point(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, "spec.yaml", {**BASE, "sweep": GRID})
    res = cli("run", str(path), "-q")
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in (tmp_path / "results").iterdir()) == ["sweep-spec"]
    folder = tmp_path / "results" / "sweep-spec"
    info = json.loads((folder / "run.json").read_text())
    assert info["complete"] is True and info["spec_hash"] == resolve(BASE).spec_hash
    recorded = yaml.safe_load((folder / "spec.yaml").read_text())
    assert recorded["sweep"] is None and recorded["model"]["params"]["k"] == 100.0
    # the same spec without its sweep section is that run: up to date
    plain = write(tmp_path, "plain.yaml", BASE)
    again = cli("run", str(plain))
    assert again.exit_code == 0 and "up to date" in again.output, again.output


def test_dde_validate_accepts_a_sweep_spec_and_the_shipped_one(tmp_path):
    path = write(tmp_path, "spec.yaml", {**BASE, "sweep": GRID})
    shipped = Path(__file__).parents[2] / "experiments" / "sweeps"
    res = cli("validate", str(path), *map(str, sorted(shipped.glob("*.yaml"))))
    assert res.exit_code == 0, res.output
    assert res.output.count("ok ") == 1 + len(list(shipped.glob("*.yaml")))


# --------------------------------------------------------------------------- extends, overrides


def test_extends_merges_sweep_sections_and_validates_the_result(tmp_path):
    write(tmp_path, "parent.yaml", {**BASE, "sweep": GRID})
    # a child changes one axis: the merged section has both (deep merge)
    child = write(tmp_path, "child.yaml", {"extends": "parent.yaml", "name": "child",
                                            "sweep": {"parameters": {
                                                "terrain.amplitude": [0.2, 0.4, 0.6]}}})
    plan = plan_sweep(child)
    assert plan.name == "child-sweep" and len(plan.runs) == 6
    assert {r.values["terrain.amplitude"] for r in plan.runs} == {0.2, 0.4, 0.6}
    assert validate_structure(load_spec(child)).sweep.parameters["model.params.k"] == [100, 200]
    # a child that adds a count to its parent's grid sweep is an invalid spec ...
    bad = write(tmp_path, "bad.yaml", {"extends": "parent.yaml", "sweep": {"count": 4}})
    with pytest.raises(SpecError, match=r"^sweep\.count: only methods random"):
        resolve(load_spec(bad))
    # ... unless it makes it a sampling sweep (distributions, crossed with no grid)
    lhs = write(tmp_path, "lhs.yaml", {"extends": "parent.yaml", "name": "lhs",
                                        "sweep": {"method": "lhs", "count": 4, "seed": 1,
                                                  "parameters": {"model.params.k": [100, 300],
                                                                 "terrain.amplitude": [0.1, 1]}}})
    plan = plan_sweep(lhs)
    assert len(plan.runs) == 4 and all(100 <= r.values["model.params.k"] < 300
                                       for r in plan.runs)
    # sweep: null drops the inherited section; a plain parent gets one from its child
    none = write(tmp_path, "none.yaml", {"extends": "parent.yaml", "sweep": None})
    assert validate_structure(load_spec(none)).sweep is None
    plain = write(tmp_path, "plain.yaml", BASE)
    adds = write(tmp_path, "adds.yaml", {"extends": "plain.yaml", "sweep": GRID})
    assert len(plan_sweep(adds).runs) == 4
    assert resolve(load_spec(adds)).spec_hash == resolve(load_spec(plain)).spec_hash


def test_overrides_reach_the_sweep_section(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, "spec.yaml", {**BASE, "sweep": GRID})
    res = cli("validate", str(path), "-s", "sweep.count=3")
    assert res.exit_code == 2 and "sweep.count: only methods random" in res.output
    res = cli("validate", str(path), "-s", "sweep.method=sobol")
    assert res.exit_code == 2 and "sweep.method" in res.output and "lhs" in res.output
    res = cli("validate", str(path), "-s", "sweep.name=renamed")
    assert res.exit_code == 0, res.output
    # dde sweep: a plain -s on the section, an axis from the command line
    plan = plan_sweep(path, ["sweep.name=renamed", "horizon.dt=0.01,0.02"])
    assert plan.name == "renamed" and len(plan.runs) == 8
    res = cli("sweep", str(path), "-s", "sweep.count=3", "--dry-run")
    assert res.exit_code == 2 and "sweep.count" in res.output
    res = cli("sweep", str(path), "-s", "sweep.method=random", "-s", "sweep.count=3",
              "--dry-run")
    assert res.exit_code == 0 and "3 points" in res.output, res.output

"""The spec layer: YAML loading, ``extends``, ``-s`` overrides, validation, hashing.

Everything here goes through ``dde.spec`` / ``dde.run.assemble`` directly;
the same failures seen through the command line are in ``test_cli.py``.
"""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from dde.errors import SpecError
from dde.run.assemble import build
from dde.spec import (
    MAX_ALIASES,
    MAX_SPEC_BYTES,
    apply_overrides,
    canonical_json,
    deep_merge,
    load_spec,
    load_yaml,
    parse_yaml,
    validate_structure,
)

pytestmark = pytest.mark.usefixtures("workdir")

FLAT = "fig-4.2-wheel2d-flat.yaml"
BUMP = "fig-4.4-wheel2d-bump.yaml"
SHORT = ["horizon.t_end=0.5"]


def flat_dict() -> dict:
    return yaml.safe_load(Path(FLAT).read_text())


def write_spec(path: str | Path, data: dict | str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return path


def spec_error(fn, *args) -> SpecError:
    with pytest.raises(SpecError) as info:
        fn(*args)
    return info.value


def alias_bomb(width: int, levels: int) -> str:
    """A billion-laughs document: ``levels`` lists each holding ``width`` aliases of the last."""
    lines = ["name: bomb", "a0: &a0 [" + ", ".join(['"lol"'] * width) + "]"]
    for i in range(1, levels + 1):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- YAML loading


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n", "---\n"])
def test_empty_spec_is_an_error(text):
    err = spec_error(parse_yaml, text)
    assert "empty" in str(err)


@pytest.mark.parametrize("text", ["- a\n- b\n", "just a string\n", "42\n"])
def test_spec_must_be_a_mapping(text):
    err = spec_error(parse_yaml, text)
    assert "mapping" in str(err)


def test_malformed_yaml_reports_line():
    err = spec_error(parse_yaml, "name: ok\nmodel: {name: pendulum\nhorizon: {t_end: 1}\n")
    assert "malformed YAML" in str(err)
    assert "line" in str(err)


def test_multiple_documents_are_refused():
    err = spec_error(parse_yaml, "name: a\n---\nname: b\n")
    assert "malformed YAML" in str(err)


@pytest.mark.parametrize(
    "text",
    [
        "name: !!python/object/apply:os.system ['touch pwned']\n",
        "!!python/object:dde.spec.Spec {name: x}\n",
        "name: !!python/name:os.system ''\n",
    ],
)
def test_python_tags_are_refused_and_never_executed(text, workdir):
    err = spec_error(parse_yaml, text)
    assert "python/" in str(err)
    assert not (workdir / "pwned").exists()


def test_non_string_keys_are_refused():
    err = spec_error(parse_yaml, "name: x\nmodel: {1: pendulum}\n")
    assert err.path == "model"
    assert "keys must be strings" in str(err)


def test_deep_nesting_is_refused():
    nested = "x"
    for _ in range(20):
        nested = f"[{nested}]"
    err = spec_error(parse_yaml, f"name: x\nsweep: {{deep: {nested}}}\n")
    assert "nesting too deep" in str(err)


def test_many_aliases_are_refused_before_expansion(hang_guard):
    # (the classic 80-alias billion laughs is accepted and hangs: see
    # test_cli.py::test_classic_billion_laughs_exits_2)
    # 11 levels of 10 aliases: 110 aliases > MAX_ALIASES, 10**11 strings if expanded
    text = alias_bomb(width=10, levels=11)
    assert text.count("*") > MAX_ALIASES
    with hang_guard(1.5):
        err = spec_error(parse_yaml, text)
    assert "alias" in str(err)


def test_load_yaml_file_errors(workdir):
    assert "not found" in str(spec_error(load_yaml, workdir / "missing.yaml"))
    assert "directory" in str(spec_error(load_yaml, workdir))
    (workdir / "latin1.yaml").write_bytes("name: caf\xe9\n".encode("latin-1"))
    assert "UTF-8" in str(spec_error(load_yaml, workdir / "latin1.yaml"))
    (workdir / "big.yaml").write_text("# " + "x" * MAX_SPEC_BYTES + "\n")
    assert "larger than" in str(spec_error(load_yaml, workdir / "big.yaml"))


def test_load_yaml_reads_the_shipped_spec():
    data = load_yaml(FLAT)
    assert data["name"] == "fig-4.2-wheel2d-flat"
    assert data["model"]["params"]["k"] == 100.0
    assert data["horizon"] == {"t_end": 5.0, "dt": 0.005}


# --------------------------------------------------------------------------- extends


def test_deep_merge_merges_nested_and_does_not_mutate():
    base = {"a": {"x": 1, "y": {"z": 2}}, "b": [1, 2]}
    top = {"a": {"y": {"w": 3}}, "b": [9]}
    before = copy.deepcopy(base), copy.deepcopy(top)
    out = deep_merge(base, top)
    assert out == {"a": {"x": 1, "y": {"z": 2, "w": 3}}, "b": [9]}
    assert (base, top) == before
    out["a"]["x"] = 99
    assert base["a"]["x"] == 1


def test_child_overriding_one_field_inherits_the_rest():
    write_spec("child.yaml", {"extends": FLAT, "name": "child",
                              "model": {"params": {"k": 150.0}}})
    parent, child = load_spec(FLAT), load_spec("child.yaml")
    assert "extends" not in child
    assert child["name"] == "child"
    assert child["model"]["params"] == {**parent["model"]["params"], "k": 150.0}
    assert child["model"]["name"] == "flexible_wheel_2d"
    for key in ("formulation", "terrain", "initial", "controller", "horizon", "solver"):
        assert child[key] == parent[key], key
    b = build(child)
    assert b.experiment.params["k"] == 150.0
    assert b.experiment.params["mu"] == 10.0
    assert b.experiment.dt == 0.005


def test_shipped_bump_spec_extends_the_flat_one():
    flat, bump = load_spec(FLAT), load_spec(BUMP)
    assert bump["name"] == "fig-4.4-wheel2d-bump"
    assert bump["terrain"]["type"] == "gaussian"
    assert bump["horizon"] == {"t_end": 40.0, "dt": 0.01}
    assert bump["controller"] == flat["controller"]
    assert bump["model"] == flat["model"]
    assert bump["solver"] == flat["solver"]


def test_extends_is_relative_to_the_child_file_not_the_cwd(workdir):
    write_spec(workdir / "sub" / "deeper" / "child.yaml",
               {"extends": f"../../{FLAT}", "name": "nested-child"})
    child = load_spec(workdir / "sub" / "deeper" / "child.yaml")
    assert child["name"] == "nested-child"
    assert child["model"] == load_spec(FLAT)["model"]


def test_multi_level_extends_applies_in_order():
    write_spec("mid.yaml", {"extends": FLAT, "name": "mid", "horizon": {"t_end": 2.0}})
    write_spec("leaf.yaml", {"extends": "mid.yaml", "name": "leaf",
                             "model": {"params": {"mu": 3.0}}})
    leaf = load_spec("leaf.yaml")
    assert leaf["name"] == "leaf"
    assert leaf["horizon"] == {"t_end": 2.0, "dt": 0.005}
    assert leaf["model"]["params"]["mu"] == 3.0
    assert leaf["model"]["params"]["k"] == 100.0


@pytest.mark.parametrize("cycle", ["self", "pair", "triangle"])
def test_extends_cycle_is_an_error(cycle):
    names = {"self": ["a"], "pair": ["a", "b"], "triangle": ["a", "b", "c"]}[cycle]
    for i, n in enumerate(names):
        write_spec(f"{n}.yaml", {"extends": f"{names[(i + 1) % len(names)]}.yaml", "name": n})
    err = spec_error(load_spec, "a.yaml")
    assert err.path == "extends"
    assert "cycle" in str(err)


def test_extends_missing_or_malformed_parent():
    write_spec("orphan.yaml", {"extends": "nope.yaml", "name": "orphan"})
    err = spec_error(load_spec, "orphan.yaml")
    assert err.path == "extends" and "not found" in str(err)
    write_spec("badext.yaml", {"extends": 5, "name": "x"})
    assert spec_error(load_spec, "badext.yaml").path == "extends"


# --------------------------------------------------------------------------- overrides


def test_override_values_are_parsed_as_yaml_and_input_untouched():
    data = flat_dict()
    before = copy.deepcopy(data)
    out = apply_overrides(data, [
        "model.params.k=150", "horizon.t_end=0.5", "outputs.rerun=false",
        "initial.qdot={theta: 0.5}", "description=a=b", "sweep.values=[1, 2]",
    ])
    assert data == before
    assert out["model"]["params"]["k"] == 150
    assert out["horizon"] == {"t_end": 0.5, "dt": 0.005}
    assert out["outputs"] == {"rerun": False}
    assert out["initial"]["qdot"] == {"theta": 0.5}
    assert out["description"] == "a=b"
    assert out["sweep"] == {"values": [1, 2]}


def test_overrides_apply_after_extends():
    write_spec("child.yaml", {"extends": FLAT, "name": "child", "horizon": {"t_end": 2.0}})
    child = load_spec("child.yaml", ["horizon.t_end=0.25"])
    assert child["horizon"] == {"t_end": 0.25, "dt": 0.005}


@pytest.mark.parametrize(
    ("override", "path", "needle"),
    [
        ("nonsense.key=1", "nonsense.key", "does not exist"),
        ("nonsense=1", "nonsense", "does not exist"),
        ("horizon.t_end", "horizon.t_end", "section.key=value"),
        ("model..name=x", "model..name", "empty part"),
        ("=1", "", "empty part"),
        ("name.sub=1", "name", "not a section"),
    ],
)
def test_bad_overrides(override, path, needle):
    err = spec_error(apply_overrides, flat_dict(), [override])
    assert err.path == path
    assert needle in str(err)


def test_unknown_override_lists_the_sections():
    err = spec_error(apply_overrides, flat_dict(), ["nonsense.key=1"])
    assert {"model", "horizon", "solver", "initial"} <= set(err.valid)
    assert "horizon" in str(err)


def test_override_of_an_unknown_nested_key_fails_validation():
    err = spec_error(build, load_spec(FLAT, ["model.nonsense=1"]))
    assert err.path == "model.nonsense"
    assert set(err.valid) == {"name", "file", "define", "params"}  # docs/models-in-yaml.md


def test_exponent_override_without_dot_is_a_number():
    b = build(load_spec(FLAT, [*SHORT, "solver.rtol=1e-9"]))
    assert b.spec.solver.rtol == 1e-9


# --------------------------------------------------------------------------- validation


def test_unknown_top_level_key_names_key_and_lists_valid_keys():
    data = flat_dict() | {"bogus": 1}
    err = spec_error(validate_structure, data)
    assert err.path == "bogus"
    assert "unknown key" in str(err)
    assert {"name", "model", "horizon", "solver", "extends"} - set(err.valid) == {"extends"}


def test_unknown_nested_key_lists_the_section_keys():
    data = flat_dict()
    data["horizon"]["steps"] = 3
    err = spec_error(validate_structure, data)
    assert err.path == "horizon.steps"
    assert err.valid == ["t_end", "dt"]


@pytest.mark.parametrize(
    ("section", "key", "value", "path"),
    [
        ("horizon", "t_end", "abc", "horizon.t_end"),
        ("horizon", "t_end", 0.0, "horizon.t_end"),
        ("horizon", "t_end", -1.0, "horizon.t_end"),
        ("horizon", "dt", 0.0, "horizon.dt"),
        ("solver", "rtol", 1.5, "solver.rtol"),
        ("solver", "method", "euler", "solver.method"),
        ("formulation", "method", "magic", "formulation.method"),
        ("formulation", "alpha", -1.0, "formulation.alpha"),
        ("outputs", "hdf5", "yes", "outputs.hdf5"),
    ],
)
def test_structural_errors_name_the_field(section, key, value, path):
    data = flat_dict()
    data.setdefault(section, {})[key] = value
    err = spec_error(validate_structure, data)
    assert err.path == path
    assert path in str(err)


def test_literal_error_lists_the_choices():
    data = flat_dict()
    data["solver"]["method"] = "euler"
    err = spec_error(validate_structure, data)
    for name in ("cvodes_bdf", "idas", "rk45"):
        assert name in str(err.valid)


@pytest.mark.parametrize("missing", ["name", "model", "horizon"])
def test_required_sections(missing):
    data = flat_dict()
    del data[missing]
    err = spec_error(validate_structure, data)
    assert err.path == missing
    assert "required" in str(err).lower()


@pytest.mark.parametrize("name", ["../escape", "a/b", "..", ".hidden", "-x", "", "x" * 129,
                                  "a b", "/abs"])
def test_names_that_are_not_folder_names_are_refused(name):
    data = flat_dict() | {"name": name}
    assert spec_error(validate_structure, data).path == "name"


@pytest.mark.parametrize(
    ("override", "path"),
    [
        ("model.params.m=.nan", "model.params.m"),
        ("model.params.k=.inf", "model.params.k"),
        ("horizon.t_end=.nan", "horizon.t_end"),
        ("horizon.dt=.nan", "horizon.dt"),
        ("formulation.gamma=.nan", "formulation.gamma"),
        ("initial.q.r=.nan", "initial.q.r"),
        ("controller.laws.tau_theta.kp=.nan", "controller.laws.tau_theta.kp"),
        ("terrain.z0=.nan", "terrain.z0"),
        ("disturbances=[{t: 0.1, state: x_dot, impulse: .nan}]", "disturbances[0].impulse"),
    ],
)
def test_non_finite_numbers_are_refused_with_their_field(override, path):
    err = spec_error(build, load_spec(FLAT, [*SHORT, override]))
    assert err.path == path


def test_non_finite_signal_number_names_its_field():
    override = "controller.laws.tau_theta.desired.slope=.nan"
    err = spec_error(build, load_spec(FLAT, [*SHORT, override]))
    assert err.path == "controller.laws.tau_theta.desired.slope"


@pytest.mark.parametrize(
    "desired",
    ["{type: schedule, times: [1, x], values: [0, 1]}",
     "{type: schedule, times: [0.1, 0.2], values: [0, x]}",
     "{type: schedule, times: [0.1], values: [1], transition: abc}"],
)
def test_schedule_signal_with_non_numbers_is_a_spec_error(desired):
    override = f"controller.laws.tau_theta.desired={desired}"
    err = spec_error(build, load_spec(FLAT, [*SHORT, override]))
    assert err.path.startswith("controller.laws.tau_theta.desired")


# --------------------------------------------------------------------------- semantic (build)


@pytest.mark.parametrize(
    ("override", "path", "valid_member"),
    [
        ("model.name=nope", "model.name", "pendulum"),
        ("model.params.zz=1", "model.params.zz", "k"),
        ("model.params.m=-1", "model.params.m", None),
        ("model.params.k=0", "model.params.k", None),
        ("terrain.type=lava", "terrain.type", "gaussian"),
        ("terrain.bogus=1", "terrain.bogus", "z0"),
        ("controller.type=mpc", "controller.type", "pd"),
        ("controller.laws.tau_zz={kp: 1}", "controller.laws.tau_zz", "tau_theta"),
        ("formulation.sigma=1", "formulation.sigma", "gamma"),
        ("initial.q.nonexistent=1", "initial.q.nonexistent", "theta"),
        ("initial.qdot.nonexistent=1", "initial.qdot.nonexistent", "theta"),
        ("initial.lambda=[1, 2]", "initial.lambda", None),
        ("disturbances=[{t: 0.1, state: zz, impulse: 1}]", "disturbances[0].state", "theta_dot"),
        ("disturbances=[{t: 9, state: x_dot, impulse: 1}]", "disturbances[0].t", None),
        ("horizon.dt=1", "horizon.dt", None),
        ("formulation.method=gear", "formulation.gamma", None),
    ],
)
def test_semantic_errors_name_the_field_and_the_choices(override, path, valid_member):
    err = spec_error(build, load_spec(FLAT, [*SHORT, override]))
    assert err.path == path
    assert str(err).startswith(f"{path}:")
    if valid_member is not None:
        assert valid_member in err.valid


def test_gear_requires_idas():
    err = spec_error(build, load_spec(FLAT, [*SHORT, "formulation={method: gear}"]))
    assert err.path == "solver.method"
    assert err.valid == ["idas"]


def test_terrain_on_a_model_without_terrain():
    data = {"name": "p", "model": {"name": "pendulum"}, "horizon": {"t_end": 0.5},
            "terrain": {"type": "gaussian"}}
    err = spec_error(build, data)
    assert err.path == "terrain"


# --------------------------------------------------------------------------- hashing


def hash_of(*overrides: str, path: str = FLAT) -> str:
    return build(load_spec(path, [*SHORT, *overrides])).spec_hash


def test_spec_hash_changes_with_a_parameter_and_not_with_spelling():
    base = hash_of()
    assert len(base) == 16
    assert hash_of("model.params.k=150") != base
    assert hash_of("model.params.k=100") == base  # same value as the spec, int spelling
    assert hash_of("model.params.material_no_slip=0.0") == base  # explicit model default
    assert hash_of("horizon.t_end=1") == hash_of("horizon.t_end=1.0")
    assert hash_of("formulation.gamma=1.0") == base
    assert hash_of("solver.rtol=1.0e-9") == base


def test_spec_hash_ignores_key_order_and_comments(workdir):
    data = flat_dict()
    reordered = dict(reversed(list(data.items())))
    reordered["model"] = {"params": dict(reversed(list(data["model"]["params"].items()))),
                          "name": data["model"]["name"]}
    write_spec("reordered.yaml", "# a different comment\n" + yaml.safe_dump(reordered,
                                                                            sort_keys=False))
    assert hash_of(path="reordered.yaml") == hash_of()


def test_spec_hash_of_an_extending_child_equals_the_inlined_spec():
    write_spec("child.yaml", {"extends": FLAT, "name": "inline", "horizon": {"t_end": 0.5}})
    inlined = flat_dict() | {"name": "inline"}
    inlined["horizon"] = {"t_end": 0.5, "dt": 0.005}
    write_spec("inline.yaml", inlined)
    assert hash_of(path="child.yaml") == hash_of(path="inline.yaml")


def test_canonical_json_is_order_independent_and_refuses_nan():
    assert canonical_json({"b": 1.0, "a": [1, {"d": 2, "c": 3}]}) == \
        canonical_json({"a": [1, {"c": 3, "d": 2}], "b": 1.0})
    with pytest.raises(SpecError):
        canonical_json({"x": float("nan")})


def test_resolved_spec_is_complete():
    b = build(load_spec(FLAT, SHORT))
    r = b.resolved
    assert r["formulation"]["method"] == "lambda_dot"
    assert r["formulation"]["gamma"] == 1.0
    assert set(r["model"]["params"]) == {"m", "r0", "k", "g", "mu", "material_no_slip"}
    assert r["terrain"]["type"] == "flat"
    # r(0) defaults to the static radius r0 - m g / k (spec comment)
    assert r["initial"]["q"]["r"] == pytest.approx(1.0 - 9.81 / 100.0)
    assert r["horizon"] == {"t_end": 0.5, "dt": 0.005}
    assert b.experiment.grid().shape == (101,)


def test_a_misspelt_section_is_named_with_a_suggestion():
    from dde.errors import SpecError

    with pytest.raises(SpecError) as info:
        validate_structure({"name": "x", "model": {"name": "pendulum"},
                            "horizn": {"t_end": 1.0}})
    assert info.value.path == "horizn"  # not "horizon: Field required"
    assert "did you mean 'horizon'?" in str(info.value)


def test_valid_choices_are_listed_once():
    from dde.errors import SpecError

    with pytest.raises(SpecError) as info:
        validate_structure({"name": "x", "model": {"name": "pendulum"},
                            "horizon": {"t_end": 1.0}, "solver": {"method": "rk4"}})
    assert str(info.value).count("cvodes_bdf") == 1


def test_a_key_given_twice_is_an_error_naming_it_and_its_lines():
    from dde.errors import SpecError

    text = "name: x\nmodel: {name: pendulum}\nhorizon: {t_end: 1}\nhorizon: {t_end: 2}\n"
    with pytest.raises(SpecError) as info:
        parse_yaml(text)
    assert info.value.path == "horizon" and "lines 3 and 4" in str(info.value)
    nested = "name: x\nmodel: {name: pendulum, name: rolling_disk}\n"
    with pytest.raises(SpecError, match="given twice"):
        parse_yaml(nested)
    assert parse_yaml("a: &x {b: 1}\nc: *x\n") == {"a": {"b": 1}, "c": {"b": 1}}

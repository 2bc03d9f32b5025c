"""The ``dde`` command line, in-process through typer's CliRunner.

Every test runs in a temporary working directory (fixture ``workdir``) holding
copies of the shipped specs, so results land in ``<tmp>/results``.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest
import yaml

from dde.controllers import CONTROLLERS
from dde.io.hdf5 import read_trajectory
from dde.mechanics.formulations import FORMULATIONS
from dde.models import model_names
from dde.run.assemble import build
from dde.simulate import SOLVERS, simulate
from dde.spec import load_spec
from dde.terrain import TERRAINS

pytestmark = pytest.mark.usefixtures("workdir")

FLAT = "fig-4.2-wheel2d-flat.yaml"
NAME = "fig-4.2-wheel2d-flat"
SHORT = ["-s", "horizon.t_end=0.5"]
RUN = ["run", FLAT, *SHORT, "--no-recording", "-q"]
STATES = ["x", "theta", "r", "x_dot", "theta_dot", "r_dot", "lambda_1"]


def flat_dict() -> dict:
    return yaml.safe_load(Path(FLAT).read_text())


def run_folder(workdir: Path, overrides: tuple[str, ...] = ("horizon.t_end=0.5",)) -> Path:
    """Where ``dde run FLAT -s ...`` writes: results/<name>+<short spec_hash> (a run with
    overrides never writes the canonical results/<name>)."""
    from dde.run.job import variant_name

    return workdir / "results" / variant_name(NAME, build(load_spec(FLAT, list(overrides)))
                                              .spec_hash)


# --------------------------------------------------------------------------- end to end


def test_run_writes_every_output(dde, workdir):
    res = dde(*RUN)
    assert res.exit_code == 0, res.output
    folder = run_folder(workdir)
    files = {p.name for p in folder.iterdir()}
    assert files == {"trajectory.h5", "summary.csv", "summary.md", "run.json", "spec.yaml"}
    # nothing but the result folder (no temporary or backup folders) in results/
    assert [p.name for p in (workdir / "results").iterdir()] == [folder.name]

    expected_hash = build(load_spec(FLAT, ["horizon.t_end=0.5"])).spec_hash
    assert folder.name == f"{NAME}+{expected_hash[:8]}"
    run = json.loads((folder / "run.json").read_text())
    assert {k: run[k] for k in ("spec_hash", "complete", "name", "failure")} == {
        "spec_hash": expected_hash, "complete": True, "name": NAME, "failure": None}
    assert run["rhs_tier"] in ("vm", "compiled")

    with h5py.File(folder / "trajectory.h5", "r") as f:
        for ds in ("time", "state", "input", "residuals/nonholonomic", "energy"):
            assert isinstance(f[ds], h5py.Dataset), ds
        assert isinstance(f["reference"], h5py.Group)
        assert set(f["reference"]) == {"theta_desired", "theta_dot_desired"}
        assert [s.decode() if isinstance(s, bytes) else s for s in f["state"].attrs["names"]] \
            == STATES
        for key in ("spec", "spec_hash", "model", "formulation", "nfev"):
            assert key in f.attrs, key
        assert f.attrs["spec_hash"] == expected_hash
        assert f.attrs["model"] == "flexible_wheel_2d"
        assert f.attrs["formulation"] == "lambda_dot"
        assert int(f.attrs["nfev"]) > 0
        t = f["time"][()]
        state = f["state"][()]
        nonhol = f["residuals/nonholonomic"][()]
        theta_d = f["reference/theta_desired"][()]
    assert t.shape == (101,) and t[0] == 0.0 and t[-1] == pytest.approx(0.5)
    assert state.shape == (101, len(STATES))
    assert np.all(np.isfinite(state))
    assert np.max(np.abs(nonhol)) < 1e-6  # the no-slip constraint holds along the run
    np.testing.assert_allclose(theta_d, 0.5 * t, atol=1e-12)  # desired: ramp, slope 0.5

    # the spec attribute, spec.yaml and the resolved spec agree
    spec_attr = yaml.safe_load(f_attr_spec(folder))
    assert yaml.safe_load((folder / "spec.yaml").read_text()) == spec_attr
    assert spec_attr["horizon"]["t_end"] == 0.5
    assert spec_attr["model"]["params"]["k"] == 100.0

    # summary tables describe this run
    table = pd.read_csv(folder / "summary.csv")
    assert len(table) == 1
    row = table.iloc[0]
    assert row["name"] == NAME and row["spec_hash"] == expected_hash
    assert bool(row["complete"]) is True
    assert row["final_r"] == pytest.approx(state[-1, STATES.index("r")], rel=1e-12)
    assert row["final_x"] == pytest.approx(state[-1, STATES.index("x")], rel=1e-12)
    md = (folder / "summary.md").read_text()
    assert md.startswith(f"# {NAME}") and expected_hash in md  # grouped two-column tables


def f_attr_spec(folder: Path) -> str:
    _, attrs = read_trajectory(folder / "trajectory.h5")
    return attrs["spec"]


def test_hdf5_state_equals_a_direct_simulation(dde, workdir):
    overrides = ["horizon.t_end=0.5", "model.params.k=130"]
    res = dde("run", FLAT, "-s", overrides[0], "-s", overrides[1], "--no-recording", "-q")
    assert res.exit_code == 0, res.output
    traj, attrs = read_trajectory(run_folder(workdir, tuple(overrides)) / "trajectory.h5")
    direct = simulate(build(load_spec(workdir / FLAT, overrides)).experiment)
    assert traj.state_names == direct.state_names == STATES
    assert traj.input_names == direct.input_names
    np.testing.assert_allclose(traj.t, direct.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.state, direct.state, rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.inputs, direct.inputs, rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.energy, direct.energy, rtol=0, atol=1e-12)
    assert json.loads(attrs["parameters"])["k"] == 130.0


def test_run_without_quiet_reports_what_it_wrote(dde, workdir):
    res = dde("run", FLAT, *SHORT, "--no-recording")
    assert res.exit_code == 0, res.output
    h = json.loads((run_folder(workdir) / "run.json").read_text())["spec_hash"]
    assert f"{NAME}: wrote {run_folder(workdir).resolve()}" in res.stdout
    assert h in res.stdout and "RHS evaluations" in res.stdout


def test_quiet_run_prints_nothing(dde):
    res = dde(*RUN)
    assert res.exit_code == 0
    assert res.output == ""


def test_out_option_writes_there_and_not_into_results(dde, workdir):
    res = dde(*RUN, "--out", "elsewhere/run1")
    assert res.exit_code == 0, res.output
    assert (workdir / "elsewhere" / "run1" / "trajectory.h5").is_file()
    assert not (workdir / "results").exists()


def test_extending_child_runs_with_inherited_fields(dde, workdir):
    (workdir / "child.yaml").write_text(
        f"extends: {FLAT}\nname: child\nhorizon: {{t_end: 0.25}}\n")
    res = dde("run", "child.yaml", "--no-recording", "-q")
    assert res.exit_code == 0, res.output
    traj, attrs = read_trajectory(workdir / "results" / "child" / "trajectory.h5")
    assert len(traj.t) == 51  # dt = 0.005 inherited from the parent, t_end from the child
    spec = yaml.safe_load(attrs["spec"])
    assert spec["name"] == "child"
    assert spec["controller"]["type"] == "pd"
    assert spec["formulation"] == flat_dict()["formulation"] | {"alpha": 1.0, "beta": 1.0}
    assert not (workdir / "results" / NAME).exists()


def test_extends_cycle_exits_2(dde, workdir):
    (workdir / "a.yaml").write_text("extends: b.yaml\nname: a\n")
    (workdir / "b.yaml").write_text("extends: a.yaml\nname: b\n")
    for cmd in ("run", "validate"):
        res = dde(cmd, "a.yaml")
        assert res.exit_code == 2, res.output
        assert "extends" in res.stderr and "cycle" in res.stderr
    assert not (workdir / "results").exists()


# --------------------------------------------------------------------------- bad specs


def _mutate(fn):
    def make() -> str:
        data = flat_dict()
        fn(data)
        return yaml.safe_dump(data, sort_keys=False)

    return make


def _text(text: str):
    return lambda: text


def _replace(old: str, new: str):
    def make() -> str:
        src = Path(FLAT).read_text()
        assert old in src
        return src.replace(old, new)

    return make


BOMB = "\n".join(
    ["name: bomb", 'a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    + [f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 12)]
) + "\n"  # 110 aliases (> MAX_ALIASES)

BAD_SPECS = {
    # id: (spec text factory, extra CLI args, substrings the message must contain)
    "unknown-top-level-key": (_mutate(lambda d: d.update(bogus=1)), [],
                              ["bogus", "unknown key", "valid:", "horizon"]),
    "t_end-wrong-type": (_replace("t_end: 5.0", 't_end: "abc"'), [],
                         ["horizon.t_end", "number", "abc"]),
    "unknown-model": (_mutate(lambda d: d["model"].update(name="nope")), SHORT,
                      ["model.name", "nope", "valid:", "flexible_wheel_2d", "pendulum",
                       "rolling_disk"]),
    "unknown-terrain": (_mutate(lambda d: d["terrain"].update(type="lava")), SHORT,
                        ["terrain.type", "lava", "valid:", "flat", "gaussian"]),
    "unknown-controller": (_mutate(lambda d: d["controller"].update(type="mpc")), SHORT,
                           ["controller.type", "mpc", "valid:", "constant", "pd"]),
    "unknown-solver": (_mutate(lambda d: d["solver"].update(method="euler")), SHORT,
                       ["solver.method", "euler", "valid:", "cvodes_bdf", "idas"]),
    "negative-mass": (_mutate(lambda d: d["model"]["params"].update(m=-1.0)), SHORT,
                      ["model.params.m", "> 0", "-1"]),
    "t_end-zero": (_replace("t_end: 5.0", "t_end: 0.0"), [], ["horizon.t_end", "greater than 0"]),
    "t_end-negative": (_replace("t_end: 5.0", "t_end: -2.0"), [],
                       ["horizon.t_end", "greater than 0"]),
    "unknown-coordinate": (_mutate(lambda d: d["initial"]["q"].update(nonexistent=1.0)), SHORT,
                           ["initial.q.nonexistent", "unknown coordinate", "valid:", "theta"]),
    "unknown-disturbance-state": (
        _mutate(lambda d: d.update(disturbances=[{"t": 0.1, "state": "nope", "impulse": 1.0}])),
        SHORT, ["disturbances[0].state", "nope", "valid:", "theta_dot", "lambda_1"]),
    "malformed-yaml": (_text("name: x\nmodel: {name: pendulum\nhorizon: {t_end: 1}\n"), [],
                       ["malformed YAML", "line"]),
    "empty-file": (_text(""), [], ["empty"]),
    "python-object-tag": (_text("name: !!python/object/apply:os.system ['touch pwned']\n"), [],
                          ["python/object"]),
    "override-unknown-key": (lambda: Path(FLAT).read_text(), ["-s", "nonsense.key=1"],
                             ["nonsense", "does not exist", "valid:", "horizon"]),
    "alias-bomb": (_text(BOMB), [], ["alias"]),
    "nan-parameter": (_replace("mu: 10.0", "mu: .nan"), SHORT, ["model.params.mu", "finite"]),
    "nan-t_end": (_replace("t_end: 5.0", "t_end: .nan"), [], ["horizon.t_end", "finite"]),
    "nan-override": (lambda: Path(FLAT).read_text(), [*SHORT, "-s", "formulation.gamma=.nan"],
                     ["formulation.gamma", "finite"]),
    "name-escapes": (_replace(f"name: {NAME}", "name: ../escaped-by-dde-test"), SHORT,
                     ["name", "../escaped-by-dde-test"]),
    "name-override-escapes": (lambda: Path(FLAT).read_text(),
                              [*SHORT, "-s", "name=../escaped-by-dde-test"],
                              ["name", "../escaped-by-dde-test"]),
}


@pytest.mark.parametrize("case", sorted(BAD_SPECS))
def test_bad_spec_exits_2_names_the_field_and_writes_nothing(case, dde, workdir, hang_guard):
    make, extra, needles = BAD_SPECS[case]
    (workdir / "bad.yaml").write_text(make())
    with hang_guard(1.5):
        res = dde("run", "bad.yaml", *extra, "--no-recording", "-q")
    assert res.exit_code == 2, (res.output, res.exception)
    assert res.stdout == ""
    msg = res.stderr
    assert msg.startswith("error: ")
    for needle in needles:
        assert needle in msg, (needle, msg)
    assert not (workdir / "results").exists()
    assert not (workdir / "pwned").exists()
    assert not (workdir.parent / "escaped-by-dde-test").exists()  # nothing outside either


def test_classic_billion_laughs_exits_2(dde, workdir, hang_guard):
    text = "\n".join(
        ["name: bomb", 'a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
        + [f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 9)]
    ) + "\n"
    (workdir / "bomb.yaml").write_text(text)
    with hang_guard(1.5):
        res = dde("run", "bomb.yaml", "--no-recording", "-q")
    assert res.exit_code == 2, (res.output, res.exception)
    assert "alias" in res.stderr
    assert not (workdir / "results").exists()


def test_missing_spec_file_exits_2(dde, workdir):
    res = dde("run", "does-not-exist.yaml", "-q")
    assert res.exit_code == 2
    assert "not found" in res.stderr
    assert not (workdir / "results").exists()


# --------------------------------------------------------------------------- validate


def test_validate_ok_prints_name_and_hash(dde):
    res = dde("validate", FLAT, "fig-4.4-wheel2d-bump.yaml")
    assert res.exit_code == 0, res.output
    lines = res.stdout.splitlines()
    assert len(lines) == 2
    h = build(load_spec(FLAT)).spec_hash
    assert lines[0].startswith("ok") and NAME in lines[0] and h in lines[0]
    assert "fig-4.4-wheel2d-bump" in lines[1]


def test_validate_hash_matches_the_run(dde, workdir):
    res = dde("validate", FLAT, *SHORT)
    assert res.exit_code == 0
    assert dde(*RUN).exit_code == 0
    h = json.loads((run_folder(workdir) / "run.json").read_text())["spec_hash"]
    assert h in res.stdout


def test_validate_reports_each_bad_spec_and_exits_2(dde, workdir):
    (workdir / "bad.yaml").write_text(Path(FLAT).read_text().replace("m: 1.0", "m: -1.0"))
    res = dde("validate", FLAT, "bad.yaml")
    assert res.exit_code == 2
    assert f"ok    {FLAT}" in res.stdout
    assert "error bad.yaml: model.params.m" in res.stderr
    assert not (workdir / "results").exists()


def test_validate_applies_overrides(dde):
    res = dde("validate", FLAT, "-s", "solver.method=nope")
    assert res.exit_code == 2
    assert "solver.method" in res.stderr


# --------------------------------------------------------------------------- list


LISTED = {
    "models": lambda: model_names(),
    "terrains": lambda: list(TERRAINS),
    "controllers": lambda: CONTROLLERS.names(),
    "formulations": lambda: list(FORMULATIONS),
    "solvers": lambda: list(SOLVERS),
}
MUST_LIST = {
    "models": ["pendulum", "rolling_disk", "flexible_wheel_2d"],
    "terrains": ["flat", "gaussian", "step", "sinusoid", "sum", "heightmap"],
    "controllers": ["constant", "pd", "lqr", "sfeir_dubins", "rough_dubins", "bump_correction"],
    "formulations": ["lambda_dot", "gear", "baumgarte", "differentiated", "yun_sarkar"],
    "solvers": ["cvodes_bdf", "cvodes_adams", "idas", "rk45", "radau"],
}


@pytest.mark.parametrize("kind", sorted(LISTED))
def test_list_prints_every_registered_name(kind, dde):
    res = dde("list", kind)
    assert res.exit_code == 0, res.output
    entries = [ln.split(":", 1)[0] for ln in res.stdout.splitlines() if not ln.startswith(" ")]
    assert sorted(entries) == sorted(LISTED[kind]())
    assert set(MUST_LIST[kind]) <= set(entries)


def _block(text: str, entry: str) -> str:
    """The lines of ``entry`` in a ``dde list`` output (its line and the indented ones)."""
    lines = text.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith(f"{entry}:"))
    end = next((i for i in range(start + 1, len(lines)) if not lines[i].startswith(" ")),
               len(lines))
    return "\n".join(lines[start:end])


def _param_line(block: str, name: str) -> str:
    return next(ln for ln in block.splitlines() if ln.split() and ln.split()[0] == name)


def test_list_terrains_shows_every_parameter_with_default_and_unit(dde):
    from dde.terrain import describe_types

    out = dde("list", "terrains").stdout
    for t in describe_types():
        block = _block(out, t["name"])
        assert t["formula"] in block
        for p in t["parameters"]:
            line = _param_line(block, p["name"])
            assert f"= {p['default']!r}" in line, line
            assert line.split(f"= {p['default']!r}", 1)[1].split()[0] == (p["unit"] or "-")
            assert p["description"] in line
    gaussian = _param_line(_block(out, "gaussian"), "amplitude").split()
    assert gaussian[:4] == ["amplitude", "=", "1.0", "m"]


def test_list_formulations_shows_gains_with_defaults_units_and_solvers(dde):
    from dde.mechanics.formulations import FORMULATION_DOCS

    out = dde("list", "formulations").stdout
    for name, doc in FORMULATION_DOCS.items():
        block = _block(out, name)
        for gain, default in doc["gains"].items():
            assert _param_line(block, gain).split()[:4] == [gain, "=", repr(default), "1/s"]
    assert "idas only" in _block(out, "gear")
    assert "(3.17)" in _param_line(_block(out, "yun_sarkar"), "sigma")


def test_list_solvers_shows_the_solver_section_keys(dde):
    from dde.spec.schema import SolverSection

    out = dde("list", "solvers").stdout
    for key, field in SolverSection.model_fields.items():
        line = _param_line(out, key)
        assert f"= {field.default!r}" in line, line
    assert _param_line(out, "max_step").split()[3] == "s"
    assert "BDF" in _block(out, "cvodes_bdf")


def test_list_defaults_to_models_and_shows_parameters(dde):
    res = dde("list")
    assert res.exit_code == 0
    assert res.stdout == dde("list", "models").stdout
    block = res.stdout.split("flexible_wheel_2d:", 1)[1].split("\npendulum:", 1)[0]
    assert "coordinates: x, theta, r" in block
    assert "tau_theta" in block
    for param in ("m", "r0", "k", "g", "mu"):
        assert f" {param} = " in block


def test_list_unknown_kind_exits_2(dde):
    res = dde("list", "gizmos")
    assert res.exit_code == 2
    assert "gizmos" in res.stderr
    for kind in LISTED:
        assert kind in res.stderr


# --------------------------------------------------------------------------- equations


def test_equations_pendulum(dde):
    res = dde("equations", "pendulum")
    assert res.exit_code == 0, res.output
    out = res.stdout
    assert "q = (x, y)" in out
    assert "rod" in out and "(2.23)" in out
    rod = next(ln for ln in out.splitlines() if ln.strip().startswith("H rod"))
    for token in ("sqr(x)", "sqr(y)", "sqr(l)"):
        assert token in rod
    assert "(x)" in out and "(y)" in out and "lambda_1" in out
    assert "tau_x" in out and "tau_y" in out
    assert "m*g" in out  # gravity acts on y only


def test_equations_rolling_disk_lists_nonholonomic_constraints(dde):
    res = dde("equations", "rolling_disk")
    assert res.exit_code == 0
    assert "q = (x, y, theta, phi)" in res.stdout
    assert "N roll_x" in res.stdout and "N roll_y" in res.stdout
    assert "H " not in res.stdout


def test_equations_latex(dde):
    res = dde("equations", "pendulum", "--latex")
    assert res.exit_code == 0
    rod = next(ln for ln in res.stdout.splitlines() if ln.startswith("H_{\\mathrm{rod}}"))
    assert rod == "H_{\\mathrm{rod}} = - l^{2} + x^{2} + y^{2} = 0"


def test_equations_out_writes_a_latex_document(dde, tmp_path):
    out = tmp_path / "eq" / "equations.tex"
    res = dde("equations", "pendulum", "--out", str(out))
    assert res.exit_code == 0 and out.is_file()
    doc = out.read_text()
    assert doc.startswith("\\documentclass") and doc.rstrip().endswith("\\end{document}")
    assert "M_{11} = m" in doc


def test_equations_latex_has_no_unknown_operators(dde):
    res = dde("equations", "pendulum", "--latex")
    assert res.exit_code == 0
    assert "\\operatorname{op" not in res.stdout


def test_equations_unknown_model_exits_2(dde):
    res = dde("equations", "nope")
    assert res.exit_code == 2
    assert "nope" in res.stderr
    for name in ("pendulum", "rolling_disk", "flexible_wheel_2d"):
        assert name in res.stderr


# --------------------------------------------------------------------------- show


def test_show_summarises_a_result(dde, workdir):
    assert dde(*RUN).exit_code == 0
    path = run_folder(workdir) / "trajectory.h5"
    traj, attrs = read_trajectory(path)
    res = dde("show", path)
    assert res.exit_code == 0, res.output
    out = res.stdout
    assert f"spec_hash {attrs['spec_hash']}" in out
    assert "model flexible_wheel_2d" in out and "formulation lambda_dot" in out
    assert "samples 101" in out and "complete True" in out
    final = {ln.split("=")[0].strip(): float(ln.split("=")[1]) for ln in out.splitlines()
             if ln.startswith("  ") and "=" in ln and ln.split("=")[0].strip() in STATES}
    assert set(final) == set(STATES)
    for name, value in traj.final_state().items():
        assert final[name] == pytest.approx(value, rel=1e-5, abs=1e-9)
    assert "t_end: 0.5" in out  # the resolved spec is printed


def test_show_missing_file_exits_2(dde):
    res = dde("show", "results/none/trajectory.h5")
    assert res.exit_code == 2
    assert "no such file" in res.stderr


def test_show_non_hdf5_file_exits_2(dde):
    res = dde("show", FLAT)
    assert res.exit_code == 2
    assert "not a dde trajectory file" in res.stderr


def test_show_foreign_hdf5_exits_2(dde, workdir):
    with h5py.File(workdir / "foreign.h5", "w") as f:
        f["x"] = [1.0, 2.0]
    res = dde("show", "foreign.h5")
    assert res.exit_code == 2, res.exception
    assert "not a dde" in res.stderr


def test_view_prints_the_bundled_viewer_command(dde, workdir):
    assert dde("run", "fig-4.2-wheel2d-flat.yaml", "-s", "horizon.t_end=0.5", "-q",
               "--out", "r").exit_code == 0
    res = dde("view", "r", "--print")
    assert res.exit_code == 0
    cmd = res.stdout.split()
    assert cmd[-1].endswith("r/recording.rrd") and Path(cmd[0]).name == "rerun"


def test_view_without_a_recording_exits_2(dde, workdir):
    res = dde("view", "nowhere")
    assert res.exit_code == 2 and "no recording" in res.stderr

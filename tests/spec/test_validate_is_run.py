"""``dde validate`` ≡ ``dde run`` (issue 30 item 2): on a corpus of bad specs, each a good
spec with the typical mistakes of a new user, plain ``dde validate`` (no --deep) and
``dde run`` reject exactly the same fields, and each reports every mistake in one pass
(the fields are the mutated ones: fixing what validate reports is enough for run)."""

from __future__ import annotations

import copy
import re

import pytest
import yaml
from typer.testing import CliRunner

from dde.cli.main import app

DROP = object()  # a mutation that removes the key

WHEEL = {"name": "wheel", "model": {"name": "flexible_wheel_2d", "params": {"k": 150.0}},
         "terrain": {"type": "sinusoid", "wavelength": 2.0},
         "controller": {"type": "pd", "laws": {"tau_theta": {
             "kp": 100.0, "kd": 10.0, "desired": {"type": "ramp", "slope": 0.5}}}},
         "horizon": {"t_end": 2.0, "dt": 0.01}}
PENDULUM = {"name": "pend", "model": {"name": "pendulum"}, "horizon": {"t_end": 1.0}}
LINE = {"name": "line", "model": {"name": "simplified_3d"},
        "controller": {"type": "lqr", "reference": {"type": "line", "speed": 2.0},
                       "Q": {"y": 100.0, "default": 1.0}, "R": {"default": 1.0},
                       "exclude": ["lambda_1", "lambda_2", "lambda_3", "phi"]},
        "horizon": {"t_end": 2.0}}
OPT = {"name": "opt", "model": {"name": "sfeir_flat"},
       "controller": {"type": "pd", "laws": {"tau_d": {"kp": 10000.0, "kd": 800.0,
                                                       "feedforward": 0.0}}},
       "horizon": {"t_end": 2.0, "dt": 0.1},
       "optimize": {"intervals": 4, "inputs": {"d_desired": {"shape": "polynomial",
                                                             "degree": 1}},
                    "objective": {"effort": {"tau_d": 1.0e-6}},
                    "terminal": {"x": 0.0}, "guess": "initial"}}

TEN = {"descripton": "ten mistakes", "model.params.k": "150 N/m", "model.params.muu": 3,
       "terrain.type": "sinusoidal", "terrain.wavelength": DROP, "terrain.wavelenght": 2.0,
       "initial": {"q": {"X": 0.0}},
       "controller.laws": {"tau_phi": {"kp": 1, "desired": {"type": "ramp", "slop": 0.5}}},
       "horizon.t_end": "20 s", "solver": {"method": "cvode_bdf"}}
TEN_FIELDS = {"descripton", "model.params.k", "model.params.muu", "terrain.type",
              "terrain.wavelenght", "initial.q.X", "controller.laws.tau_phi",
              "controller.laws.tau_phi.coordinate", "controller.laws.tau_phi.desired.slop",
              "horizon.t_end", "solver.method"}

LAW = "controller.laws.tau_theta"
# (id, base, mutations {dotted path: value | DROP}, the fields both commands reject)
CORPUS = [
    ("ten-mistakes", WHEEL, TEN, TEN_FIELDS),
    ("top-level-typo", WHEEL, {"descripton": "x"}, {"descripton"}),
    ("number-with-unit", WHEEL, {"model.params.k": "150 N/m"}, {"model.params.k"}),
    ("unknown-parameter", WHEEL, {"model.params.muu": 3}, {"model.params.muu"}),
    ("negative-mass-and-schema", WHEEL, {"model.params.m": -1.0, "solver": {"rtol": -1}},
     {"model.params.m", "solver.rtol"}),
    ("terrain-type-typo", WHEEL, {"terrain.type": "sinusoidal"}, {"terrain.type"}),
    ("terrain-type-and-key-typo", WHEEL, {"terrain.type": "sinusoidal",
                                          "terrain.wavelength": DROP,
                                          "terrain.wavelenght": 2.0},
     {"terrain.type", "terrain.wavelenght"}),
    ("terrain-key-typo", WHEEL, {"terrain.wavelenght": 2.0}, {"terrain.wavelenght"}),
    ("terrain-bad-value", WHEEL, {"terrain.wavelength": -2.0}, {"terrain.wavelength"}),
    ("gaussian-two", WHEEL, {"terrain": {"type": "gaussian", "amplitud": 1.0, "sigma": -1}},
     {"terrain.amplitud", "terrain.sigma"}),
    ("coordinate-case", WHEEL, {"initial": {"q": {"X": 0.0}}}, {"initial.q.X"}),
    ("qdot-typo", WHEEL, {"initial": {"qdot": {"thetadot": 1.0}}}, {"initial.qdot.thetadot"}),
    ("lambda-count", WHEEL, {"initial": {"lambda": [1.0, 2.0, 3.0, 4.0, 5.0]}},
     {"initial.lambda"}),
    ("law-input", WHEEL, {"controller.laws": {"tau_phi": {"kp": 1.0}}},
     {"controller.laws.tau_phi", "controller.laws.tau_phi.coordinate"}),
    ("signal-key", WHEEL, {f"{LAW}.desired.slop": 0.5, f"{LAW}.desired.slope": DROP},
     {f"{LAW}.desired.slop"}),
    ("signal-type", WHEEL, {f"{LAW}.desired": {"type": "rampp", "slope": 0.5}},
     {f"{LAW}.desired.type"}),
    ("signal-sine-key", WHEEL, {f"{LAW}.desired": {"type": "sine", "frequncy": 2.0}},
     {f"{LAW}.desired.frequncy"}),
    ("law-key", WHEEL, {f"{LAW}.kpp": 1.0}, {f"{LAW}.kpp"}),
    ("law-gain-unit", WHEEL, {f"{LAW}.kp": "100 N"}, {f"{LAW}.kp"}),
    ("controller-type-typo", WHEEL, {"controller.type": "pdd"}, {"controller.type"}),
    ("controller-type-and-signal", WHEEL, {"controller.type": "pdd",
                                           f"{LAW}.desired.slop": 1.0},
     {"controller.type", f"{LAW}.desired.slop"}),
    ("controller-key", WHEEL, {"controller.gains": {}}, {"controller.gains"}),
    ("horizon-unit", WHEEL, {"horizon.t_end": "20 s"}, {"horizon.t_end"}),
    ("horizon-typo", WHEEL, {"horizon": DROP, "horizn": {"t_end": 1.0}}, {"horizn"}),
    ("dt-larger", WHEEL, {"horizon.dt": 5.0}, {"horizon.dt"}),
    ("solver-method", WHEEL, {"solver": {"method": "cvode_bdf"}}, {"solver.method"}),
    ("solver-two", WHEEL, {"solver": {"method": "rk4", "atol": 2.0}},
     {"solver.method", "solver.atol"}),
    ("outputs-bool", WHEEL, {"outputs": {"hdf5": "yes"}}, {"outputs.hdf5"}),
    ("outputs-key", WHEEL, {"outputs": {"rerrun": False}}, {"outputs.rerrun"}),
    ("formulation-method", WHEEL, {"formulation": {"method": "lambdadot"}},
     {"formulation.method"}),
    ("formulation-gain-typo", WHEEL, {"formulation": {"alpah": 3.0}}, {"formulation.alpah"}),
    ("formulation-negative", WHEEL, {"formulation": {"gamma": -1.0}}, {"formulation.gamma"}),
    ("formulation-method-and-params", WHEEL, {"formulation": {"method": "lambdadot"},
                                              "model.params.muu": 1.0},
     {"formulation.method", "model.params.muu"}),
    ("disturbance-state", WHEEL, {"disturbances": [{"t": 0.5, "state": "x_dto",
                                                    "impulse": 1.0}]},
     {"disturbances[0].state"}),
    ("disturbance-late", WHEEL, {"disturbances": [{"t": 5.0, "state": "x_dot",
                                                   "impulse": 1.0}]}, {"disturbances[0].t"}),
    ("disturbance-unit-and-state", WHEEL, {"disturbances": [
        {"t": "1 s", "state": "x_dot", "impulse": 1.0},
        {"t": 0.5, "state": "x_dto", "impulse": 1.0}]},
     {"disturbances[0].t", "disturbances[1].state"}),
    ("model-typo", WHEEL, {"model.name": "flexibel_wheel_2d", "terrain.wavelenght": 1.0},
     {"model.name", "terrain.wavelenght"}),
    ("spec-name", WHEEL, {"name": "my spec!", "model.params.muu": 1.0},
     {"name", "model.params.muu"}),
    ("limits", WHEEL, {"limits": {"samples": -1}}, {"limits.samples"}),
    ("expect-bound", WHEEL, {"outputs": {"expect": {"r_min": {"min": 2.0, "max": 1.0}}}},
     {"outputs.expect"}),
    ("gear-needs-idas", PENDULUM, {"formulation": {"method": "gear"}}, {"solver.method"}),
    ("gain-unused", PENDULUM, {"formulation": {"method": "baumgarte", "gamma": 2.0}},
     {"formulation.gamma"}),
    ("gain-of-another", PENDULUM, {"formulation": {"method": "yun_sarkar", "alpha": 1.0}},
     {"formulation.alpha"}),
    ("lqr-weights", LINE, {"controller.Q": {"yy": 1.0}, "controller.R": {"tau_zz": 1.0}},
     {"controller.Q.yy", "controller.R.tau_zz"}),
    ("lqr-exclude", LINE, {"controller.exclude": ["lambda_1", "phii"]}, {"controller.exclude"}),
    ("reference-type", LINE, {"controller.reference": {"type": "circel", "radius": 3.0,
                                                       "speed": 1.0}},
     {"controller.reference.type"}),
    ("reference-key", LINE, {"controller.reference": {"type": "circle", "radius": 3.0,
                                                      "speed": 1.0, "phse": 0.0}},
     {"controller.reference.phse"}),
    ("reference-speed", LINE, {"controller.reference": {"type": "circle", "radius": 3.0}},
     {"controller.reference.speed"}),
    ("reference-and-weights", LINE, {"controller.Q": {"yy": 1.0},
                                     "controller.reference.hedding": 0.0},
     {"controller.Q.yy", "controller.reference.hedding"}),
    ("lqr-flavour", LINE, {"controller.flavour": "frozn"}, {"controller.flavour"}),
    ("optimize-signal", OPT, {"optimize.inputs": {"e_desired": {"shape": "constant"}}},
     {"optimize.inputs.e_desired"}),
    ("optimize-terminal-and-effort", OPT, {"optimize.terminal": {"xx": 1.0},
                                           "optimize.objective.effort": {"tau_q": 1.0}},
     {"optimize.terminal.xx", "optimize.objective.effort.tau_q"}),
    ("optimize-key-and-model", OPT, {"optimize.degre": 3, "model.params.m_dd": 1.0},
     {"optimize.degre", "model.params.m_dd"}),
]


def _mutate(base: dict, mutations: dict) -> dict:
    out = copy.deepcopy(base)
    for path, value in mutations.items():
        parts = path.split(".")
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        if value is DROP:
            node.pop(parts[-1], None)
        else:
            node[parts[-1]] = copy.deepcopy(value)
    return out


_FIELD = re.compile(r"^error(?: [^:]+)?: ([^:]+):")


def _fields(output: str) -> set[str]:
    return {m.group(1) for line in output.splitlines() if (m := _FIELD.match(line))}


def test_the_corpus_is_large_enough():
    assert len(CORPUS) >= 40
    assert len({c[0] for c in CORPUS}) == len(CORPUS)


@pytest.mark.parametrize(("case", "base", "mutations", "expected"), CORPUS,
                         ids=[c[0] for c in CORPUS])
def test_validate_and_run_reject_the_same_fields_in_one_pass(tmp_path, case, base,
                                                             mutations, expected):
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(_mutate(base, mutations), sort_keys=False))
    runner = CliRunner()
    validated = runner.invoke(app, ["validate", str(spec)])
    ran = runner.invoke(app, ["run", str(spec), "--out", str(tmp_path / "out"), "-q",
                              "--no-rerun"])
    assert validated.exit_code == 2, validated.output
    assert ran.exit_code == 2, ran.output
    got_validate, got_run = _fields(validated.stderr), _fields(ran.stderr)
    assert got_validate == got_run, (validated.stderr, ran.stderr)
    assert got_validate == expected, validated.stderr
    assert not (tmp_path / "out").exists()  # nothing written, nothing integrated


def test_the_ten_mistakes_each_with_a_suggestion(tmp_path):
    """The issue's spec: one report, each misspelt name with the one it was meant to be."""
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(_mutate(WHEEL, TEN), sort_keys=False))
    out = CliRunner().invoke(app, ["validate", str(spec)]).stderr
    for meant in ("description", "mu", "sinusoid", "wavelength", "x", "tau_theta", "slope",
                  "cvodes_bdf"):
        assert f"{meant!r}" in out, meant
    assert "units are implied (write 150" in out and "(write 20" in out

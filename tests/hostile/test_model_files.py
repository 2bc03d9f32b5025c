"""Hostile model files through ``dde run`` (docs/models-in-yaml.md): each is a clear
error, exit 2 naming the field and the column (or exit 3 with the diagnosis for a system
whose KKT matrix is singular at the initial state), and nothing is written. Most run
in-process; the largest through the real ``dde`` command with resource limits (address
space and CPU seconds, the trampoline of test_bounded.py), in bounded time and memory."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from tests.hostile.test_bounded import MAX_RSS_KB, TRAMPOLINE

REPO = Path(__file__).resolve().parents[2]
BASE = yaml.safe_load((REPO / "pipeline/models/files/pendulum_yaml.yaml").read_text())
SPEC = "name: hostile\nmodel: {file: models/robot.yaml}\nhorizon: {t_end: 0.2}\n"
ROD = {"expression": "x^2 + y^2 - l^2", "unit": "m²"}


def model(**changes) -> dict:
    return {**BASE, "name": "robot", **changes}


# (id, the model file: a mapping or raw text, exit code, words of the message)
CASES = [
    ("import", model(potential="__import__('os').system('touch pwned')"), 2,
     ["models/robot.yaml:potential: column 1: attribute access"]),
    ("import-call", model(potential="__import__('os')"), 2,
     ["potential: column 1: unknown function '__import__'"]),
    ("attribute", model(potential="m.__class__"), 2, ["potential: column 1: attribute access"]),
    ("lambda", model(potential="(lambda: 0)()"), 2, ["potential: column 2: lambda"]),
    ("comprehension", model(potential="[m for m in [1]][0]"), 2, ["comprehensions"]),
    ("string", model(potential="'m*g*y'"), 2, ["strings are not allowed"]),
    ("unknown-function", model(potential="m*g*sinh2(y)"), 2,
     ["potential: column 5: unknown function 'sinh2'; did you mean 'sinh'?"]),
    ("unknown-symbol", model(potential="m*gg*y"), 2,
     ["potential: column 3: unknown symbol 'gg'; did you mean 'g'?"]),
    ("undeclared-coordinate", model(holonomic={"rod": {"expression": "x^2 + z^2 - l^2",
                                                       "unit": "m²"}}), 2,
     ["holonomic.rod.expression: column 7: unknown symbol 'z'"]),
    ("deep-10k", model(potential="(" * 10_000 + "y" + ")" * 10_000), 2,
     ["potential: column 1: expression of 20001 characters exceeds the limit of 20000"]),
    ("deep-5k", model(potential="sin(" * 2_000 + "y/l" + ")" * 2_000), 2,
     ["potential: column 404: nested deeper than 100 levels (limits.expression_depth)"]),
    ("terms-400k", model(potential="+".join(["y"] * 400_000)), 2,
     ["potential: column 1: expression of 799999 characters exceeds the limit of 20000"]),
    ("unknown-key", model(kinetc="0"), 2, ["models/robot.yaml:kinetc: unknown key; did you "
                                           "mean 'kinetic'?"]),
    ("velocity-in-holonomic", model(holonomic={"rod": {"expression": "x*x_dot",
                                                       "unit": "m²/s"}}), 2,
     ["holonomic.rod.expression: a holonomic constraint", "nonholonomic"]),
    ("unit-of-residual", model(holonomic={"rod": {"expression": "x^2 + y^2 - l^2",
                                                   "unit": "m"}}), 2,
     ["holonomic.rod.unit: the residual's unit is [m²], not [m]"]),
    ("power-nonlinear", model(inputs={"tau": {"power": "tau*x_dot^2"}}), 2,
     ["inputs.tau.power: the virtual power must be linear in the velocities"]),
    ("mass-of-q", model(masses={"bob": {"mass": "m*x/l", "position": "[x, y]"}}), 2,
     ["masses.bob.mass: a mass must not depend on the coordinates"]),
    ("not-a-mapping", "- just\n- a list\n", 2, ["model.file: robot.yaml: ", "mapping"]),
    ("duplicate-key", "name: robot\ncoordinates: {x: {unit: m}}\ncoordinates: {y: {}}\n", 2,
     ["model.file: robot.yaml: coordinates: key given twice"]),
    ("not-utf8", b"name: robot\n\xff\xfe\n", 2, ["not UTF-8"]),
    ("singular-kkt", model(holonomic={"rod": ROD, "again": {
        "expression": "2*(x^2 + y^2 - l^2)", "unit": "m²"}}), 3,
     ["KKT matrix", "singular at the initial state", "rod, again are dependent"]),
    ("massless", model(coordinates={**BASE["coordinates"], "z": {"unit": "m"}},
                       potential="m*g*y + 0.5*m*g*z^2/l"), 3,
     ["no inertia along z"]),
]
BIG = ["terms-400k", "deep-10k", "singular-kkt"]  # also through the real command, limited


def materialize(folder: Path, content) -> None:
    (folder / "models").mkdir(parents=True, exist_ok=True)
    target = folder / "models" / "robot.yaml"
    if isinstance(content, bytes):
        target.write_bytes(content)
    elif isinstance(content, str):
        target.write_text(content)
    else:
        target.write_text(yaml.safe_dump(content, sort_keys=False, allow_unicode=True,
                                         width=10**7))
    (folder / "spec.yaml").write_text(SPEC)


@pytest.mark.parametrize(("case", "content", "code", "words"), CASES,
                         ids=[c[0] for c in CASES])
def test_hostile_model_file(case, content, code, words, dde, tmp_path, monkeypatch,
                            hang_guard):
    materialize(tmp_path, content)
    monkeypatch.chdir(tmp_path)
    with hang_guard(60.0):
        res = dde("run", "spec.yaml", "-q")
    assert res.exit_code == code, res.output
    for w in words:
        assert w in res.output, res.output
    assert "internal error" not in res.output and "Traceback" not in res.output
    assert not (tmp_path / "results").exists()
    assert not (tmp_path / "pwned").exists()


def test_a_1e6_term_model_file_is_refused_by_its_size(dde, tmp_path, monkeypatch):
    materialize(tmp_path, model(potential="+".join(["y"] * 1_000_000)))
    monkeypatch.chdir(tmp_path)
    res = dde("run", "spec.yaml", "-q")
    assert res.exit_code == 2
    assert "model.file: model file larger than 1000000 bytes" in res.output
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("case", [c for c in CASES if c[0] in BIG] + [
    ("terms-1e6", model(potential="+".join(["y"] * 1_000_000)), 2, ["larger than"])],
    ids=lambda c: c[0])
def test_refused_in_bounded_time_and_memory(case, tmp_path):
    name, content, code, words = case
    materialize(tmp_path, content)
    log, report = tmp_path / "output.txt", tmp_path / "report.json"
    with open(log, "wb") as sink:
        subprocess.run([sys.executable, "-c", TRAMPOLINE, str(report), "run", "spec.yaml",
                        "-q"], cwd=tmp_path, stdout=sink, stderr=sink, check=True,
                       env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(REPO),
                            "OPENBLAS_NUM_THREADS": "1"})
    child = json.loads(report.read_text())
    text = log.read_bytes().decode(errors="replace")
    assert child["code"] == code, (name, text[-600:])
    for w in words:
        assert w in text, (name, text[-600:])
    assert not (tmp_path / "results").exists()
    assert child["maxrss"] < MAX_RSS_KB, (name, child["maxrss"])

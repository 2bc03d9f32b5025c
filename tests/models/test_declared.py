"""Models declared in YAML (pipeline/models/declared.py, docs/models-in-yaml.md).

* every thesis model re-declared in pipeline/models/files/ gives the Python model's
  equations (M, C q̇, g, b, A, B, H, N, every ODE formulation's right-hand side and gear's
  residual at 100 random states, to 1e-12 relative: they are in fact bit-identical) and
  trajectories
  (10 s, to 1e-10); the cart-pole file gives the example plugin's equations;
* a model's identity (code_version, spec_hash) covers its content and the code that
  reads it, never its file's path;
* a spec names a model file beside it, by ``file:`` or inline (``define:``), and the
  resolved spec runs on its own with the same hash.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml

from dde.errors import SpecError
from dde.mechanics import derive, formulate
from dde.models import MODELS
from dde.run.assemble import build, resolve
from dde.simulate import simulate
from dde.spec import load_spec
from dde.terrain import terrain_from_spec
from tests.helpers import spec

REPO = Path(__file__).resolve().parents[2]
FILES = REPO / "pipeline" / "models" / "files"
PAIRS = ["pendulum", "rolling_disk", "diff_drive", "flexible_wheel_2d"]
TERRAINS = {"flexible_wheel_2d": [
    {"type": "flat"},
    {"type": "gaussian", "amplitude": 0.3, "center": [3.0, 0.0], "sigma": [1.0, 1.0]},
    {"type": "sinusoid", "amplitude": 0.1, "wavelength": 2.0}]}
ODE_METHODS = ("differentiated", "baumgarte", "lambda_dot", "yun_sarkar")
STATES = 100
RTOL = 1e-12


def _cases():
    for m in PAIRS:
        for t in TERRAINS.get(m, [None]):
            yield pytest.param(m, t, id=f"{m}-{(t or {}).get('type', 'none')}")


def _pieces(system) -> ca.Function:
    """M, C q̇, g, ∂D/∂q̇, b, A, B, H, N of ``system`` as one function of (q, q̇, p)."""
    e = derive(system)
    g, dD = e.gravity(), ca.gradient(system.dissipation, system.qd)
    return ca.Function("pieces", [system.q, system.qd, system.p],
                       [e.M, e.bias - g - dD, g, dD, e.damping_matrix(), e.A,
                        ca.SX(e.Bu), e.H, e.N, e.energy])


def _close(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(a)))) if a.size else 0.0


@pytest.mark.parametrize(("model", "terrain"), list(_cases()))
def test_redeclared_model_has_the_python_equations(model, terrain):
    terr = terrain_from_spec(terrain) if terrain else None
    py, ym = MODELS[model].build(terr), MODELS[f"{model}_yaml"].build(terr)
    assert py.coordinate_names == ym.coordinate_names
    assert py.parameter_names == ym.parameter_names
    assert py.input_names == ym.input_names
    assert [(c.name, c.unit) for c in py.holonomic + py.nonholonomic] == \
        [(c.name, c.unit) for c in ym.holonomic + ym.nonholonomic]
    assert [(p.default, p.unit, p.positive) for p in py.parameters] == \
        [(p.default, p.unit, p.positive) for p in ym.parameters]
    fa, fb = _pieces(py), _pieces(ym)
    rng = np.random.default_rng(7)
    p0 = np.array(py.parameter_vector())
    rhs = {}
    for method in (*ODE_METHODS, "gear"):
        a, b = formulate(derive(py), method), formulate(derive(ym), method)
        if method == "gear":  # the implicit residual F(x, ẋ, u, p), ẋ folded into u
            rhs[method] = (ca.Function("a", [a.x, ca.vertcat(a.xdot, a.u), a.p], [a.residual]),
                           ca.Function("b", [b.x, ca.vertcat(b.xdot, b.u), b.p],
                                       [b.residual]), a.nx, a.nx + a.nu, a.p.numel())
            continue
        rhs[method] = (ca.Function("a", [a.x, a.u, a.p], [a.rhs]),
                       ca.Function("b", [b.x, b.u, b.p], [b.rhs]), a.nx, a.nu, a.p.numel())
    worst = 0.0
    for _ in range(STATES):
        q, qd = rng.normal(size=py.n), rng.normal(size=py.n)
        p = p0 * rng.uniform(0.5, 1.5, size=p0.size) + (p0 == 0) * rng.uniform(0, 1, p0.size)
        for x, y in zip(fa(q, qd, p), fb(q, qd, p), strict=True):
            worst = max(worst, _close(x, y))
        for f, g_, nx, nu, n_p in rhs.values():
            x = np.concatenate([q, qd, rng.normal(size=nx - 2 * py.n)])
            u, pp = rng.normal(size=nu), np.concatenate([p, rng.uniform(1, 5, n_p - p.size)])
            worst = max(worst, _close(f(x, u, pp), g_(x, u, pp)))
    assert worst <= RTOL, worst


TRAJECTORIES = {
    "pendulum": {"initial": {"q": {"x": 0.6, "y": -0.8}, "qdot": {"x": 0.3}}},
    "rolling_disk": {"initial": {"qdot": {"phi": 1.0}},
                     "controller": {"type": "constant",
                                    "inputs": {"tau_theta": 0.1, "tau_phi": 0.2}}},
    "diff_drive": {"controller": {"type": "constant",
                                  "inputs": {"tau_phi1": 0.1, "tau_phi2": 0.3}}},
    "flexible_wheel_2d": {"terrain": TERRAINS["flexible_wheel_2d"][1],
                          "controller": {"type": "constant", "inputs": {"tau_theta": 1.0}},
                          "model": {"params": {"material_no_slip": 1.0}}},
}


@pytest.mark.parametrize("model", PAIRS)
def test_redeclared_model_has_the_python_trajectory(model, hang_guard):
    sections = dict(TRAJECTORIES[model])
    params = sections.pop("model", {}).get("params", {})
    runs = []
    for name in (model, f"{model}_yaml"):
        raw = spec(name, 10.0, 0.01, solver={"rtol": 1e-10, "atol": 1e-12,
                                              "compile": "never"}, **sections)
        raw["model"]["params"] = params
        with hang_guard(120.0):
            runs.append(simulate(build(raw).experiment))
    a, b = runs
    assert a.complete and b.complete
    assert a.state_names == b.state_names and a.input_names == b.input_names
    assert np.max(np.abs(a.state - b.state)) <= 1e-10 * max(1.0, np.max(np.abs(a.state)))
    assert np.max(np.abs(a.energy - b.energy)) <= 1e-10 * max(1.0, np.max(np.abs(a.energy)))


def test_cart_pole_file_is_the_example_plugin():
    path = REPO / "examples" / "plugin" / "dde_cartpole" / "model.py"
    spec_ = importlib.util.spec_from_file_location("_dde_cartpole_model", path)
    module = importlib.util.module_from_spec(spec_)
    sys.modules[spec_.name] = module
    try:
        spec_.loader.exec_module(module)
        py = module.build()
    finally:
        sys.modules.pop(spec_.name, None)
    ym = MODELS["cart_pole"].build(None)
    assert py.parameter_names == ym.parameter_names
    fa, fb = _pieces(py), _pieces(ym)
    rng = np.random.default_rng(3)
    for _ in range(STATES):
        q, qd, p = rng.normal(size=2), rng.normal(size=2), rng.uniform(0.5, 2.0, size=5)
        for x, y in zip(fa(q, qd, p), fb(q, qd, p), strict=True):
            assert _close(x, y) <= RTOL


def test_every_shipped_file_is_registered_with_its_origin():
    from dde.models.declared import DeclaredModel

    for path in sorted(FILES.glob("*.yaml")):
        entry = MODELS[path.stem]
        assert isinstance(entry, DeclaredModel)
        assert entry.source == f"pipeline/models/files/{path.name}"
        assert MODELS.origin(path.stem) == "dde"


# ---- identity -----------------------------------------------------------------------------
def _data(name="pendulum_yaml") -> dict:
    return yaml.safe_load((FILES / f"{name}.yaml").read_text())


def test_code_version_covers_the_content_and_the_reading_code(monkeypatch):
    from dde.mechanics import expressions
    from dde.models import declared

    a = declared.entry_from_data(_data(), "a.yaml")
    edited = _data()
    edited["parameters"]["m"]["default"] = 2.0
    b = declared.entry_from_data(edited, "a.yaml")
    assert a.code_version() == declared.entry_from_data(_data(), "elsewhere.yaml").code_version()
    assert a.code_version() != b.code_version()
    before = a.code_version()
    from dde import identity

    real = identity._source
    for module in (expressions, declared):
        suffix = module.__file__

        def changed(path, suffix=suffix):
            return real(path) + (b"\n# edited\n" if str(path) == suffix else b"")

        identity.clear_caches()  # (keys are computed once per process: the code is fixed)
        monkeypatch.setattr(identity, "_source", changed)
        assert a.code_version() != before, module.__name__
        monkeypatch.setattr(identity, "_source", real)
        identity.clear_caches()
    assert a.code_version() == before


def _write(folder: Path, name: str, data: dict) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True))
    return path


def _spec(folder: Path, model: dict, name: str = "robot-run") -> Path:
    return _write(folder, f"{name}.yaml", {"name": name, "model": model,
                                            "horizon": {"t_end": 0.2, "dt": 0.01}})


def test_file_beside_and_inline_models_share_one_hash(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the files are found from the spec's folder, not the cwd
    data = {**_data(), "name": "robot"}
    _write(tmp_path / "specs" / "models", "robot.yaml", data)
    hashes = {}
    for kind, model in (("file", {"file": "models/robot.yaml"}), ("beside", {"name": "robot"}),
                        ("define", {"define": data})):
        raw = load_spec(_spec(tmp_path / "specs", model))
        assert raw["model"]["define"] == data
        b = resolve(raw)
        assert b.resolved["model"]["name"] == "robot"
        assert "file" not in b.resolved["model"]
        hashes[kind] = b.spec_hash
    assert len(set(hashes.values())) == 1, hashes

    # a copy elsewhere: the same hash (the path is not part of it); an edit: another
    _write(tmp_path / "other" / "models", "robot.yaml", data)
    assert resolve(load_spec(_spec(tmp_path / "other", {"name": "robot"}))).spec_hash == \
        hashes["file"]
    edited = {**data, "potential": "m*g*y + 0*m*g*x"}
    _write(tmp_path / "other" / "models", "robot.yaml", edited)
    assert resolve(load_spec(_spec(tmp_path / "other", {"name": "robot"}))).spec_hash != \
        hashes["file"]


def test_resolved_spec_runs_on_its_own_with_the_same_hash(tmp_path):
    _write(tmp_path / "models", "robot.yaml", {**_data(), "name": "robot"})
    raw = load_spec(_spec(tmp_path, {"file": "models/robot.yaml", "params": {"l": 2.0}}))
    h = resolve(raw).spec_hash
    alone = _write(tmp_path / "elsewhere", "alone.yaml", raw)
    again = load_spec(alone)
    assert resolve(again).spec_hash == h
    assert resolve(again).resolved["initial"]["q"] == {"x": 0.0, "y": -2.0}


def test_extends_reads_the_base_model_file_from_the_base_folder(tmp_path):
    _write(tmp_path / "base" / "models", "robot.yaml", {**_data(), "name": "robot"})
    _spec(tmp_path / "base", {"file": "models/robot.yaml"}, "base")
    child = _write(tmp_path, "child.yaml", {"extends": "base/base.yaml", "name": "child",
                                            "model": {"params": {"m": 3.0}}})
    raw = load_spec(child)
    assert raw["model"]["define"]["name"] == "robot"
    assert resolve(raw).resolved["model"]["params"]["m"] == 3.0
    # a child naming another model drops the base's file
    other = _write(tmp_path, "other.yaml", {"extends": "base/base.yaml", "name": "other",
                                            "model": {"name": "pendulum"}})
    raw = load_spec(other)
    assert "define" not in raw["model"] and "file" not in raw["model"]
    assert resolve(raw).resolved["model"] == {"name": "pendulum", "params": {
        "m": 1.0, "g": 9.81, "l": 1.0, "c": 0.0}}


def test_overrides_switch_the_model(tmp_path):
    _write(tmp_path / "models", "robot.yaml", {**_data(), "name": "robot"})
    _write(tmp_path / "models", "cart.yaml", {**_data("cart_pole"), "name": "cart"})
    path = _spec(tmp_path, {"file": "models/robot.yaml"})
    assert load_spec(path, ["model.file=models/cart.yaml"])["model"]["define"]["name"] == "cart"
    raw = load_spec(path, ["model.name=pendulum"])
    assert raw["model"] == {"name": "pendulum"}


def test_a_registered_name_and_a_file_beside_are_ambiguous(tmp_path):
    _write(tmp_path / "models", "pendulum.yaml", _data())
    with pytest.raises(SpecError, match="ambiguous"):
        load_spec(_spec(tmp_path, {"name": "pendulum"}))


def test_a_model_file_outside_the_spec_tree_is_refused(tmp_path):
    (tmp_path / "spec").mkdir()
    _write(tmp_path / "outside", "robot.yaml", _data())
    with pytest.raises(SpecError, match="model.file: must name a model file inside"):
        load_spec(_spec(tmp_path / "spec", {"file": "../outside/robot.yaml"}))


def test_registered_models_keep_their_resolved_model_section():
    """A model by name dumps as before (no define key): its spec_hash is not moved."""
    b = resolve(spec("pendulum"))
    assert set(b.resolved["model"]) == {"name", "params"}


def test_the_define_name_must_agree_with_the_name():
    with pytest.raises(SpecError, match="calls itself"):
        resolve({**spec("x"), "model": {"name": "robot", "define": _data()}})


# ---- hooks: initial, scene, metrics --------------------------------------------------------
def test_scene_metrics_and_recording_of_a_model_file(tmp_path):
    from dde.io.recording import check_result_recording, result_scene
    from dde.run.job import JobOptions, prepare, run_one

    raw = spec("double_pendulum", 1.0, 0.01, solver={"compile": "never"},
               initial={"q": {"x1": 0.4794255386042030, "y1": -0.8775825618903728,
                              "x2": 0.4794255386042030, "y2": -1.8775825618903728}})
    raw["model"] = {"name": "double_pendulum", "define": _data("double_pendulum")}
    res = run_one(prepare(raw, JobOptions()), out=tmp_path / "out")
    traj = res.trajectory
    assert traj.complete
    assert res.summary["theta1_max"] == pytest.approx(0.5, abs=1e-6)  # released at rest
    assert 0.1 < res.summary["theta2_max"] < 1.0  # the second rod starts vertical, swings
    scene = result_scene(tmp_path / "out" / "trajectory.h5")
    assert [s.path for s in scene.segments] == ["robot/rod1", "robot/rod2"]
    assert [p.path for p in scene.points] == ["robot/bob1", "robot/bob2"]
    bob2 = scene.points[1].positions[:, 0, :]
    np.testing.assert_allclose(bob2[:, 0], traj.column("x2"))
    np.testing.assert_allclose(bob2[:, 2], traj.column("y2"))  # plane xz
    assert check_result_recording(tmp_path / "out") == []


def test_initial_values_are_expressions_of_the_parameters():
    b = resolve({**spec("flexible_wheel_2d_yaml"), "model": {
        "name": "flexible_wheel_2d_yaml", "params": {"k": 200.0, "m": 2.0}}})
    assert b.resolved["initial"]["q"] == {"r": pytest.approx(1.0 - 2.0 * 9.81 / 200.0)}

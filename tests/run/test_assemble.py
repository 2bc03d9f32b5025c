"""build.py: what joins the spec_hash."""

from __future__ import annotations

import inspect

from pipeline.controllers import CONTROLLERS
from pipeline.run import assemble as build_mod
from pipeline.spec import hashing


def _hash_with_edit(monkeypatch, cls, edited_module: str) -> str:
    real = inspect.getsource

    def edited(obj):
        src = real(obj)
        return src + "\n# edited\n" if getattr(obj, "__name__", "") == edited_module else src

    monkeypatch.setattr(hashing.inspect, "getsource", edited)
    return hashing.source_hash(cls)


def test_an_edit_of_a_base_controller_module_changes_the_hash(monkeypatch):
    rough = CONTROLLERS["rough_dubins"]
    before = hashing.source_hash(rough)
    for module in ("pipeline.controllers.rough_dubins", "pipeline.controllers.sfeir_dubins",
                   "pipeline.controllers.pd", "pipeline.controllers.base"):
        assert _hash_with_edit(monkeypatch, rough, module) != before, module
        monkeypatch.undo()


def test_an_unrelated_module_leaves_the_hash(monkeypatch):
    pd = CONTROLLERS["pd"]
    before = hashing.source_hash(pd)
    assert _hash_with_edit(monkeypatch, pd, "pipeline.controllers.sfeir_dubins") == before


PENDULUM = {"name": "h", "model": {"name": "pendulum"}, "horizon": {"t_end": 1.0, "dt": 0.1}}


def _spec_hash_with_file_edit(monkeypatch, filename: str) -> str:
    """The pendulum spec's hash when the pipeline file ``filename`` reads as edited."""
    from pathlib import Path

    real = Path.read_bytes

    def edited(self):
        data = real(self)
        return data + b"\n# edited\n" if self.name == filename else data

    monkeypatch.setattr(Path, "read_bytes", edited)
    build_mod.engine_version.cache_clear()
    try:
        return build_mod.resolve(PENDULUM).spec_hash
    finally:
        monkeypatch.undo()
        build_mod.engine_version.cache_clear()


def test_an_engine_edit_changes_every_spec_hash(monkeypatch):
    """Results are keyed by the code that made them: editing an integrator (or any
    engine module) must not let an old result count as up to date."""
    before = build_mod.resolve(PENDULUM).spec_hash
    assert _spec_hash_with_file_edit(monkeypatch, "integrators.py") != before
    assert build_mod.resolve(PENDULUM).spec_hash == before


def test_a_plugin_edit_reruns_only_its_own_specs(monkeypatch):
    """Controller plugins are hashed per spec (class and bases), not with the engine:
    editing ctrl_lqr.py must not change the hash of a pendulum spec without LQR."""
    before = build_mod.resolve(PENDULUM).spec_hash
    assert _spec_hash_with_file_edit(monkeypatch, "ctrl_lqr.py") == before


def test_a_planner_edit_changes_its_controllers_hash_only(monkeypatch):
    """A controller planned at build time is hashed with its planner's modules: editing
    the Dubins timing of sfeir_dubins reruns rough_dubins (which reuses its probe), and
    leaves a pd spec alone."""
    real = inspect.getsource

    def hashes(edited_module=None):
        def edited(obj):
            src = real(obj)
            return src + "\n# edited\n" if getattr(obj, "__name__", "") == edited_module else src

        monkeypatch.setattr(hashing.inspect, "getsource", edited)
        try:
            return {k: build_mod._controller_code(k) for k in ("rough_dubins", "pd")}
        finally:
            monkeypatch.undo()

    before = hashes()
    after = hashes("pipeline.planners.sfeir_dubins")
    assert after["rough_dubins"] != before["rough_dubins"]
    assert after["pd"] == before["pd"]

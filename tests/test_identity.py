"""Identity by rule (pipeline/identity.py): a result's key covers every module its code
imports — a plugin's helpers, the optimization kind's correction — and nothing that
cannot change it (a figure, the standard library)."""

from __future__ import annotations

import contextlib
import textwrap

import pytest

from dde import identity


@contextlib.contextmanager
def edited(*suffixes: str):
    """Source files ending with ``suffixes`` read as edited (a comment appended)."""
    real = identity._source

    def source(path):
        return real(path) + (b"\n# edited\n" if str(path).endswith(suffixes) else b"")

    identity.clear_caches()
    identity._source = source
    try:
        yield
    finally:
        identity._source = real
        identity.clear_caches()


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """A plugin package: its model imports a helper (one inside a function), and the
    package holds a module the model never imports."""
    pkg = tmp_path / "myplug"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "helpers.py").write_text("import numpy\nK = 2.0\n")
    (pkg / "deep.py").write_text("K = 3.0\n")
    (pkg / "unused.py").write_text("K = 4.0\n")
    (pkg / "model.py").write_text(textwrap.dedent("""
        import json
        from myplug import helpers
        from dde.mechanics import SystemBuilder

        def build(terrain=None):
            from .deep import K
            return K
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    identity.clear_caches()
    yield "myplug.model"
    identity.clear_caches()


def test_the_closure_follows_the_package_and_dde_but_not_libraries(plugin):
    found = identity.closure([plugin])
    assert {"myplug", "myplug.model", "myplug.helpers", "myplug.deep"} <= set(found)
    assert "myplug.unused" not in found
    assert "dde.mechanics" in found and "dde.mechanics.system" in found
    assert not [m for m in found if m.split(".")[0] in ("numpy", "json", "casadi")]


def test_an_edit_of_any_imported_module_of_a_plugin_changes_its_key(plugin):
    before = identity.code_key([plugin])
    for f in ("myplug/helpers.py", "myplug/deep.py", "myplug/model.py",
              "pipeline/mechanics/system.py"):
        with edited(f):
            assert identity.code_key([plugin]) != before, f
    with edited("myplug/unused.py"):
        assert identity.code_key([plugin]) == before
    assert identity.code_key([plugin]) == before


def test_a_plugin_model_registered_without_module_is_hashed_by_its_code(plugin):
    import importlib

    from dde.models.registry import ModelEntry

    build = importlib.import_module(plugin).build
    entry = ModelEntry("plug", build, "a plugin model", "—")  # no module=
    assert entry.module_name() == plugin
    before = entry.code_version()
    with edited("myplug/helpers.py"):
        assert entry.code_version() != before


def test_the_optimization_key_covers_the_kind_and_not_the_figures():
    from dde.optimize.kind import problem_key

    before = problem_key("0" * 16, {"intervals": 8})
    for f in ("optimize/correction.py", "optimize/solve.py", "control/collocation/solver.py",
              "control/collocation/blocks.py", "control/collocation/defects.py",
              "spec/optimize.py", "controllers/table.py", "run/single.py"):
        with edited(f):
            assert problem_key("0" * 16, {"intervals": 8}) != before, f
    for f in ("figures/ext_optimal.py", "reproduce/report.py", "cli/optimize.py",
              "batch/sweep.py"):
        with edited(f):
            assert problem_key("0" * 16, {"intervals": 8}) == before, f


def test_the_reader_finds_imports_in_every_statement_body():
    src = textwrap.dedent("""
        import a.b
        try:
            from c import d
        except ImportError:
            from e import f
        class K:
            def m(self):
                if True:
                    with open("x"):
                        from .g import h
        x = "import not_an_import"
    """)
    statements = identity.import_statements(src)
    assert sorted(statements) == sorted([("", 0, ("a.b",)), ("c", 0, ("d",)),
                                         ("e", 0, ("f",)), ("g", 1, ("h",))])
    found = identity.resolve_imports(statements, "pkg.mod", False, lambda m: True)
    assert found == {"a.b", "c.d", "e.f", "pkg.g.h"}

"""The floors of the package (docs/architecture.md): imports only go down, no circles.

Every ``import`` statement of every module is read, those inside functions included
(they are real dependencies, only deferred), and checked against the floor order.
"""

from __future__ import annotations

import functools
from pathlib import Path

import pytest

from dde.identity import file_imports

ROOT = Path(__file__).resolve().parents[1] / "pipeline"  # the folder of the package dde

# bottom up; a room may import only rooms on lower floors (and its own modules)
FLOORS: list[set[str]] = [
    {"version", "errors", "identity"},
    {"registry", "config", "threads"},
    {"mechanics", "terrain", "paths"},  # the kernel
    {"simulate", "control"},
    {"models"},  # components
    {"controllers"},
    {"planners"},
    {"analysis", "spec"},
    {"io"},  # pipeline
    {"figures"},
    {"run"},  # one run of any kind
    {"optimize"},  # the optimization kind
    {"batch"},  # many runs of any kind
    {"reproduce"},  # the thesis build
    {"cli", "bench"},  # faces
    {"<face>"},  # pipeline/__init__.py: the public API
]
FLOOR = {room: i for i, rooms in enumerate(FLOORS) for room in rooms}


def _module_name(path: Path) -> str:
    parts = ("dde", *path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _room(module: str) -> str:
    parts = module.split(".")
    return "<face>" if len(parts) == 1 else parts[1]


def _exists(module: str) -> bool:
    rel = Path(*module.split(".")[1:])
    return (ROOT / rel).with_suffix(".py").is_file() or (ROOT / rel / "__init__.py").is_file()


def _imports(path: Path) -> set[str]:
    """The pipeline modules one file imports (at the top or inside functions), read by the
    package's own import reader (dde.identity.file_imports, which also keys results)."""
    module = _module_name(path)
    found = file_imports(path.read_text(), module, path.name == "__init__.py", _exists)
    return {m for m in found if m.split(".")[0] == "dde"}


@functools.cache
def _graph() -> dict[str, frozenset[str]]:
    """The package's import graph, read once per test process (three tests read it)."""
    return {_module_name(p): frozenset(_imports(p) - {_module_name(p)}) for p in ROOT.rglob("*.py")}


def test_every_room_has_a_floor():
    rooms = {_room(m) for m in _graph()}
    assert rooms <= set(FLOOR), f"rooms without a floor: {sorted(rooms - set(FLOOR))}"


def test_imports_only_go_down():
    upward = []
    for module, deps in _graph().items():
        for dep in deps:
            a, b = _room(module), _room(dep)
            if a != b and FLOOR[b] >= FLOOR[a]:
                upward.append(f"{module} -> {dep} ({a} on floor {FLOOR[a]}, {b} on {FLOOR[b]})")
    assert not upward, "imports that do not go down:\n" + "\n".join(sorted(upward))


def test_no_import_circles():
    graph = _graph()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not circles, f"import circles: {circles}"


def test_the_checker_reads_function_level_and_relative_imports(tmp_path):
    """The graph is not vacuous: an import inside a function, a relative import and a
    ``from package import submodule`` are all arrows."""
    pkg = tmp_path / "dde"
    (pkg / "models").mkdir(parents=True)
    (pkg / "run").mkdir()
    for f in ("__init__.py", "models/__init__.py", "run/__init__.py", "run/single.py",
              "models/common.py"):
        (pkg / f).write_text("")
    (pkg / "models" / "x.py").write_text(
        "from . import common\n"
        "def f():\n    from dde.run import single\n")
    global ROOT
    saved, ROOT = ROOT, pkg
    try:
        assert _imports(pkg / "models" / "x.py") == {"dde.models.common",
                                                      "dde.run.single"}
    finally:
        ROOT = saved
    assert FLOOR["run"] > FLOOR["models"]  # so that arrow would be refused


def test_no_flat_modules_beyond_the_base():
    flat = sorted(p.stem for p in ROOT.glob("*.py") if p.stem != "__init__")
    assert flat == ["config", "errors", "identity", "registry", "threads", "version"]


@pytest.mark.parametrize("package", sorted(
    _module_name(p) for p in ROOT.rglob("__init__.py")
    if "__all__" in p.read_text()))
def test_every_exported_name_resolves(package):
    """A package's public names (lazy ones included) exist: a module moved to another
    floor leaves no dangling export behind."""
    import importlib

    mod = importlib.import_module(package)
    missing = []
    for name in getattr(mod, "__all__", []):
        try:
            getattr(mod, name)
        except (AttributeError, ImportError) as exc:
            missing.append(f"{name}: {exc}")
    assert not missing, missing

"""The identity of code, by rule: a result is keyed by the source of every module that
can change it — the modules its code imports, read from their import statements with
the ``ast`` module (those inside functions included), transitively.

:func:`module_imports` is the one import reader (``tests/test_architecture.py`` checks
the floors with it too); :func:`closure` follows it from a few root modules through the
packages that hold them (dde's own ``pipeline``, a plugin's package), never into the
standard library or third-party packages (their versions are recorded apart); and
:func:`code_key` hashes the source of that closure. A kind's key covers its own modules
(``dde.optimize.*`` for an optimization, the correction included); a model's, a
controller's or a planner's covers its module and every module of its package that it
imports (a plugin's helpers included). A module only loaded by name at run time (the
registries' discovery of ``pipeline/models/``) is not an import: each spec adds the code
of the entries it uses (docs/architecture.md, "Identity").
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
import os
from collections.abc import Callable, Iterable
from pathlib import Path

DDE_PACKAGE = __name__.rpartition(".")[0] or "dde"


def _import_statements(tree: ast.Module) -> Iterable[ast.Import | ast.ImportFrom]:
    """Every import statement of a module, in function, class and block bodies too (an
    import is a statement: only statement bodies are walked, not expressions)."""
    todo = list(tree.body)
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
            continue
        for name in ("body", "orelse", "finalbody", "handlers", "cases"):
            part = getattr(node, name, None)
            if isinstance(part, list):
                todo.extend(part)


def import_statements(source: str) -> list[tuple[str, int, tuple[str, ...]]]:
    """The import statements of a module's source as ``(module, level, names)``: ``import
    a.b`` is ``("", 0, ("a.b",))``, ``from ..x import y, z`` is ``("x", 2, ("y", "z"))``."""
    out = []
    for node in _import_statements(ast.parse(source)):
        if isinstance(node, ast.Import):
            out.append(("", 0, tuple(a.name for a in node.names)))
        else:
            out.append((node.module or "", node.level, tuple(a.name for a in node.names)))
    return out


def resolve_imports(statements, module: str, is_package: bool,
                    exists: Callable[[str], bool]) -> set[str]:
    """The modules the :func:`import_statements` of ``module`` name, relative imports
    resolved. ``from pkg import sub`` depends on the submodule ``pkg.sub`` where
    ``exists(pkg.sub)``, else (``from pkg import name``) on ``pkg``. Only names for which
    ``exists`` holds are returned."""
    package = module if is_package else module.rpartition(".")[0]
    found: set[str] = set()
    for base, level, names in statements:
        if not base and not level:  # import a, b.c
            found.update(names)
            continue
        if level:
            root = package.rsplit(".", level - 1)[0] if level > 1 else package
            base = f"{root}.{base}" if base else root
        for name in names:
            found.add(f"{base}.{name}" if exists(f"{base}.{name}") else base)
    return {m for m in found if exists(m)}


def file_imports(source: str, module: str, is_package: bool,
                 exists: Callable[[str], bool]) -> set[str]:
    """The modules that the source ``source`` of ``module`` imports, at the top or inside
    functions (:func:`import_statements`, then :func:`resolve_imports`)."""
    return resolve_imports(import_statements(source), module, is_package, exists)


def _cache_folder() -> Path:
    env = os.environ.get("DDE_CACHE_DIR")
    return (Path(env) if env else Path.home() / ".cache" / "dde") / "imports"


@functools.cache
def _statements_of(digest: str, path: Path) -> tuple:
    """The import statements of the source with SHA-256 ``digest`` at ``path``: parsed once
    per content and kept on disk (``<cache>/imports/<digest>.json``: parsing every
    module of a closure costs more than the run's own start-up)."""
    import json

    file = _cache_folder() / f"{digest}.json"
    try:
        return tuple((b, int(lv), tuple(n)) for b, lv, n in json.loads(file.read_text()))
    except (OSError, ValueError, TypeError):
        pass
    found = import_statements(_source(path).decode())
    try:  # best effort: an unwritable cache only costs the parse next time
        file.parent.mkdir(parents=True, exist_ok=True)
        tmp = file.with_name(f".{file.name}.{os.getpid()}")
        tmp.write_text(json.dumps(found))
        os.replace(tmp, file)
    except OSError:
        pass
    return tuple(found)


@functools.cache
def _package_dirs(top: str) -> tuple[Path, ...]:
    """The folders of top-level package ``top`` (dde's own without importing anything;
    another one's by its import spec, which runs only its top-level ``__init__``)."""
    if top == DDE_PACKAGE:
        return (Path(__file__).resolve().parent,)
    try:
        spec = importlib.util.find_spec(top)
    except (ImportError, ValueError, AttributeError):
        return ()
    if spec is None:
        return ()
    if spec.submodule_search_locations is None:  # a single-module distribution
        return (Path(spec.origin).parent,) if spec.origin else ()
    return tuple(Path(p) for p in spec.submodule_search_locations)


@functools.cache
def _locate(name: str) -> tuple[Path, bool] | None:
    """(source file, is a package) of module ``name``, found on disk without importing
    it; None where there is no such Python source."""
    top, *rest = name.split(".")
    for folder in _package_dirs(top):
        if not rest:
            if (folder / "__init__.py").is_file():
                return folder / "__init__.py", True
            if (folder / f"{top}.py").is_file():
                return folder / f"{top}.py", False
            continue
        base = folder.joinpath(*rest)
        if (base / "__init__.py").is_file():
            return base / "__init__.py", True
        if base.with_suffix(".py").is_file() and base.name.isidentifier():
            return base.with_suffix(".py"), False
    return None


def module_file(name: str) -> Path | None:
    """The source file of module ``name`` (None: not found, or not Python source)."""
    found = _locate(name)
    return found[0] if found else None


def _is_package(name: str) -> bool:
    found = _locate(name)
    return bool(found and found[1])


@functools.cache
def _read(path: Path, stamp: tuple[int, int]) -> bytes:
    return path.read_bytes()


def _source(path: Path) -> bytes:
    st = os.stat(path)
    return _read(path, (st.st_mtime_ns, st.st_size))


def module_imports(name: str, within: frozenset[str]) -> set[str]:
    """The modules of the top-level packages ``within`` that module ``name`` imports."""
    path = module_file(name)
    if path is None:
        return set()

    def exists(m: str) -> bool:
        return m.split(".")[0] in within and module_file(m) is not None

    digest = hashlib.sha256(_source(path)).hexdigest()[:32]
    return resolve_imports(_statements_of(digest, path), name, _is_package(name), exists) \
        - {name}


def closure(roots: Iterable[str], packages: Iterable[str] = ()) -> list[str]:
    """Every module the ``roots`` import, directly or through another one, within dde's
    own package, the roots' own top-level packages and ``packages``; the roots included,
    sorted. The package ``__init__`` of each module found is included too (Python runs it
    before the module)."""
    roots = [r for r in roots if r]
    within = frozenset({DDE_PACKAGE, *packages, *(r.split(".")[0] for r in roots)})
    seen: set[str] = set()
    todo = list(roots)
    while todo:
        name = todo.pop()
        if name in seen or module_file(name) is None:
            continue
        seen.add(name)
        parent = name.rpartition(".")[0]
        if parent and parent not in seen:
            todo.append(parent)
        todo.extend(module_imports(name, within) - seen)
    return sorted(seen)


def code_key(roots: Iterable[str], packages: Iterable[str] = ()) -> str:
    """Hash of the source of :func:`closure` (module names and bytes), 16 hex digits:
    computed once per process for the same roots (the code the process runs)."""
    return _code_key(tuple(sorted(set(roots))), tuple(sorted(set(packages))))


@functools.cache
def _code_key(roots: tuple[str, ...], packages: tuple[str, ...]) -> str:
    h = hashlib.sha256()
    for name in closure(roots, packages):
        h.update(name.encode() + b"\0")
        h.update(_source(module_file(name)))  # type: ignore[arg-type]
    return h.hexdigest()[:16]


def clear_caches() -> None:
    """Forget every key, located module and parsed import list of this process (tests
    that edit source files)."""
    for f in (_code_key, _statements_of, _locate, _package_dirs, _read):
        f.cache_clear()


def object_modules(obj) -> list[str]:
    """The modules defining ``obj`` (a class: it and its bases; a function or any object:
    its module), outside the standard library and builtins."""
    import inspect
    import sys

    classes = obj.__mro__ if isinstance(obj, type) else (obj,)
    out = []
    for c in classes:
        module = inspect.getmodule(c)
        if module is None or module.__name__.split(".")[0] in sys.stdlib_module_names \
                or module.__name__ == "builtins":
            continue
        if module.__name__ not in out:
            out.append(module.__name__)
    return out

"""Where a spec may read files from: ``extends`` and heightmap ``file:`` paths are
confined to the folder tree of the spec being run, the working directory's tree (not
when it is the filesystem root or the home folder) and the shipped experiments
(docs/reliability.md, "Confinement of the files a spec reads").

A path out of those trees (``../../etc/passwd``, an absolute path elsewhere, a symbolic
link pointing out) is refused before the file is opened, with a message naming the
field; nothing of such a file is ever read, so never echoed.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

from dde.errors import SpecError
from dde.spec import thesis

SHIPPED_SPECS = (thesis.CHECKOUT, thesis.PACKAGED)  # the thesis specs (checkout, wheel)

SPEC_FOLDERS: set[Path] = set()
"""The folders of the specs this process loaded (:func:`dde.spec.load_spec`): a
spec built later from its raw dict (a sweep point, ``resolve``) may still read files
from its own folder tree."""


FOLDERS_VARIABLE = "DDE_SPEC_FOLDERS"
"""The same folders in the environment, for the worker processes this one spawns (a
sweep's local pool): they build each point from its raw dict."""


def remember_spec_folder(folder: Path) -> None:
    """Record the folder of a spec this process loaded (see :data:`SPEC_FOLDERS`), also
    in the environment its worker processes inherit."""
    SPEC_FOLDERS.add(Path(folder).resolve())
    os.environ[FOLDERS_VARIABLE] = os.pathsep.join(str(f) for f in sorted(SPEC_FOLDERS))


def _inherited() -> list[Path]:
    """The spec folders of the parent process (:data:`FOLDERS_VARIABLE`), absolute only."""
    return [Path(f) for f in os.environ.get(FOLDERS_VARIABLE, "").split(os.pathsep)
            if f and Path(f).is_absolute()]


def _cwd_root() -> list[Path]:
    cwd = Path.cwd().resolve()
    if cwd == Path(cwd.anchor) or cwd == Path.home().resolve():
        return []
    return [cwd]


def allowed_roots(origin: Path | None) -> list[Path]:
    """The folder tree of the spec ``origin`` (the working directory when None), the
    working directory's tree and the shipped experiments folder."""
    top = (origin.parent if origin else Path.cwd()).resolve()
    roots = [top]
    roots += [c for c in _cwd_root() if c not in roots]
    return [*roots, *(r.resolve() for r in SHIPPED_SPECS)]


def known_roots() -> list[Path]:
    """The roots for a spec whose file is not known here: the working directory's tree,
    the folders of the specs this process loaded, the shipped experiments."""
    roots = _cwd_root()
    roots += [f for f in sorted({*SPEC_FOLDERS, *_inherited()}) if f not in roots]
    return [*roots, *(r.resolve() for r in SHIPPED_SPECS)]


def inside(path: Path, roots: Iterable[Path]) -> bool:
    return any(path == r or path.is_relative_to(r) for r in roots)


def confine(value: str | os.PathLike, field: str, base_dir: Path, roots: list[Path],
            what: str) -> Path:
    """``value`` resolved against ``base_dir`` (``~`` expanded, symbolic links resolved),
    or :class:`SpecError` naming ``field`` when it lies outside ``roots``; ``what`` says
    what the field names ("a spec", "a heightmap file")."""
    from dde.spec.load import short

    try:
        p = (Path(base_dir) / os.path.expanduser(os.fspath(value))).resolve()
    except (OSError, RuntimeError, ValueError):
        raise SpecError(field, "cannot resolve the path", short(value)) from None
    if not inside(p, roots):
        raise SpecError(field, f"must name {what} inside the folder of the spec being run, "
                        "the working directory or the shipped experiments; it points "
                        "outside", short(value), [str(r) for r in roots])
    return p


def heightmap_files(terrain: Any, path: str = "terrain") -> Iterator[tuple[str, Any]]:
    """``(field path, file value)`` of every heightmap ``file:`` in a terrain spec tree."""
    if isinstance(terrain, Mapping):
        if terrain.get("type") == "heightmap" and terrain.get("file") is not None:
            yield f"{path}.file", terrain["file"]
        for k, v in terrain.items():
            if isinstance(v, (Mapping, list)):
                yield from heightmap_files(v, f"{path}.{k}")
    elif isinstance(terrain, list):
        for i, v in enumerate(terrain):
            yield from heightmap_files(v, f"{path}[{i}]")


def check_heightmap_paths(terrain, roots: list[Path], base_dir: Path | None = None) -> None:
    """Every heightmap ``file:`` of a terrain spec tree inside ``roots`` (relative paths
    are relative to the working directory, as the terrain reads them)."""
    for field, file in heightmap_files(terrain):
        if isinstance(file, (str, os.PathLike)) and os.fspath(file).strip():
            confine(file, field, base_dir or Path.cwd(), roots, "a heightmap file")

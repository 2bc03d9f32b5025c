"""The thesis experiments by name: ``thesis:<name>`` stands for a spec shipped with dde.

The specs live in the repository's top-level ``experiments/`` folder; a built wheel
carries a copy as package data (``pipeline/_experiments/``, see ``setup.py``), so an
installed dde runs them from any folder: ``dde run thesis:fig-4.4-wheel2d-bump``.
``<name>`` is the spec's ``name:`` (``drift-disk-driven-gear``) or its path inside
``experiments/`` without ``.yaml`` (``drift/disk-driven-gear``). ``extends:
thesis:<name>`` works the same way in a spec of one's own.
"""

from __future__ import annotations

import difflib
import functools
import os
import re
from pathlib import Path

from dde.errors import SpecError

PREFIX = "thesis:"
PACKAGED = Path(__file__).resolve().parents[1] / "_experiments"  # in an installed wheel
CHECKOUT = Path(__file__).resolve().parents[2] / "experiments"  # in a source checkout
_NAME = re.compile(r"^name:\s*['\"]?([A-Za-z0-9][A-Za-z0-9._-]*)", re.M)


def experiments_root() -> Path:
    """The folder of the shipped specs: the package's copy, else the checkout's."""
    for root in (PACKAGED, CHECKOUT):
        if (root / "fig-4.2-wheel2d-flat.yaml").is_file():
            return root
    raise SpecError("spec", "this dde installation has no thesis experiments (neither "
                    f"{PACKAGED} nor {CHECKOUT} exists); reinstall dde", PREFIX)


def is_runnable(path: Path, root: Path) -> bool:
    """A single-run spec: not a base (``_*.yaml``), not a sweep (``sweeps/``)."""
    rel = path.relative_to(root)
    return not path.name.startswith("_") and rel.parts[0] != "sweeps"


@functools.cache
def _catalog(root: Path) -> dict[str, Path]:
    out: dict[str, Path] = {}
    for path in sorted(root.rglob("*.yaml")):
        rel = path.relative_to(root).with_suffix("").as_posix()
        match = _NAME.search(path.read_text(encoding="utf-8"))
        if match:
            out.setdefault(match.group(1), path)
        out.setdefault(rel, path)
    return out


def catalog() -> dict[str, Path]:
    """Every shipped spec by name and by relative path (bases and sweeps included: a
    spec of one's own may extend them)."""
    return dict(_catalog(experiments_root()))


def experiments() -> list[tuple[str, Path]]:
    """The runnable thesis experiments (what ``dde reproduce`` runs): (name, path)."""
    root = experiments_root()
    seen: dict[Path, str] = {}
    for name, path in _catalog(root).items():
        if is_runnable(path, root) and "/" not in name and path not in seen:
            seen[path] = name
    return sorted(((n, p) for p, n in seen.items()), key=lambda item: item[0])


def resolve(spec: str | os.PathLike[str]) -> Path:
    """``thesis:<name>`` → the shipped spec's path; any other path unchanged."""
    text = os.fspath(spec)
    if not text.startswith(PREFIX):
        return Path(spec)
    name = text[len(PREFIX):].removesuffix(".yaml")
    known = catalog()
    if name in known:
        return known[name]
    close = difflib.get_close_matches(name, list(known), n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(PREFIX + c for c in close)}?" if close else ""
    raise SpecError("spec", f"no thesis experiment named {name!r}{hint} (dde list "
                    "experiments lists them)", text)

"""Composing a spec: ``extends`` (deep merge of a base spec) and ``key=value`` overrides."""

from __future__ import annotations

import copy
from pathlib import Path

import yaml

from dde.errors import SpecError
from dde.spec import model_file, thesis
from dde.spec.confine import (
    allowed_roots,
    check_heightmap_paths,
    inside,
    remember_spec_folder,
)
from dde.spec.load import MAX_DEPTH, _one_line, load_value, load_yaml, short
from dde.spec.schema import Spec

MAX_EXTENDS_DEPTH = 8


def deep_merge(base: dict, top: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in top.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def resolve_extends(data: dict, origin: Path | None, depth: int = 0,
                    roots: list[Path] | None = None) -> dict:
    """``data`` merged over the spec it ``extends`` (recursively).

    The spec to extend must lie inside :func:`allowed_roots` of the first spec (symlinks
    resolved): a path out of the tree (``../../etc/passwd``, an absolute path elsewhere)
    is refused before it is opened, and nothing of such a file is ever quoted.
    """
    parent = data.get("extends")
    if parent is None:
        return data
    roots = roots if roots is not None else allowed_roots(origin)
    if depth >= MAX_EXTENDS_DEPTH:
        raise SpecError("extends", f"chain longer than {MAX_EXTENDS_DEPTH} (a cycle?)", parent)
    if not isinstance(parent, str) or not parent.strip():
        raise SpecError("extends", "must be a path to another spec", short(parent))
    base_dir = origin.parent if origin else Path.cwd()
    try:
        ppath = (base_dir / thesis.resolve(parent)).resolve()  # extends: thesis:<name> too
    except (OSError, RuntimeError, ValueError):
        raise SpecError("extends", "cannot resolve the path", short(parent)) from None
    if not inside(ppath, roots):
        raise SpecError("extends", "must name a spec inside the folder of the spec being "
                        "run (or a shipped experiment); it points outside", short(parent),
                        [str(r) for r in roots])
    if ppath.suffix.lower() not in (".yaml", ".yml"):
        raise SpecError("extends", "must name a .yaml spec", short(parent))
    if not (ppath.exists() or ppath.is_symlink()):
        raise SpecError("extends", f"spec to extend not found: {ppath}", short(parent))
    try:
        base = load_yaml(ppath)
    except SpecError as exc:
        raise SpecError("extends", f"{ppath.name}: {exc}") from None
    base = resolve_extends(base, ppath, depth + 1, roots)
    model_file.absolutize(base, ppath.parent)  # its model file, relative to its own folder
    child = {k: v for k, v in data.items() if k != "extends"}
    model_file.merge_kind(base, child)
    merged = deep_merge(base, child)
    merged.pop("extends", None)
    return merged


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """``key.sub=value`` overrides (value parsed as YAML, safely)."""
    out = copy.deepcopy(data)
    for item in overrides:
        if "=" not in item:
            raise SpecError(_one_line(item, 120), "override must look like section.key=value")
        key, _, value = item.partition("=")
        parts = key.strip().split(".")
        where = _one_line(key, 120)
        if not all(parts):
            raise SpecError(where, "override key has an empty part")
        try:
            parsed = load_value(value) if value.strip() else ""
        except SpecError as exc:
            raise SpecError(where, str(exc).split(": ", 1)[-1]) from None
        except yaml.YAMLError:
            parsed = value  # not YAML: the text itself
        except RecursionError:
            raise SpecError(where, f"nesting too deep (more than {MAX_DEPTH} levels)") from None
        except Exception as exc:  # noqa: BLE001 - whatever the safe constructors throw
            raise SpecError(where, f"cannot read the value: {type(exc).__name__}: "
                            f"{_one_line(str(exc))}", short(value)) from None
        node = out
        for i, part in enumerate(parts[:-1]):
            nxt = node.get(part)
            if nxt is None:
                if i == 0 and part not in Spec.model_fields:
                    raise SpecError(where, "override of a key that does not exist", part,
                                    sorted(Spec.model_fields))
                nxt = node[part] = {}
            if not isinstance(nxt, dict):
                raise SpecError(".".join(parts[: i + 1]), "is not a section", short(nxt))
            node = nxt
        if len(parts) == 1 and parts[0] not in Spec.model_fields:
            raise SpecError(where, "override of a key that does not exist", parts[0],
                            sorted(Spec.model_fields))
        node[parts[-1]] = parsed
    return out


def load_spec(path: str | Path, overrides: list[str] | None = None) -> dict:
    """Raw spec dict after ``extends`` and overrides (validate with the runner)."""
    path = thesis.resolve(path)  # thesis:<name>: a spec shipped with dde
    data = load_yaml(path)
    origin = Path(path).resolve()
    data = resolve_extends(data, origin)
    roots = allowed_roots(origin)
    model_file.inline(data, origin.parent, roots)  # a model file, read into model.define
    data = apply_overrides(data, overrides or [])
    model_file.reinline(data, overrides or [], origin.parent, roots)
    # heightmap files confined like extends, before any of them is opened
    check_heightmap_paths(data.get("terrain"), allowed_roots(origin))
    remember_spec_folder(origin.parent)
    return data


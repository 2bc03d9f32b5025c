"""A spec's model of kind file or define (docs/models-in-yaml.md).

``model: {file: models/robot.yaml}`` names a model file relative to the spec's folder,
confined like ``extends`` (:mod:`dde.spec.confine`); ``model: {name: robot}`` with no
registered model ``robot`` reads ``models/robot.yaml`` beside the spec. When the spec is
loaded (:func:`inline`), the file is read with the spec loader (size, aliases, plain data)
into ``model.define``: a loaded spec carries its model whole, so a sweep point or a Dask
worker never reads the file again, ``dde show --resolved`` prints a spec that runs on its
own, and the spec_hash covers the model's content, not its path.

:func:`model_entry` is how ``run/assemble.resolve`` turns a model section into a
:class:`~dde.models.registry.ModelEntry`.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from dde.errors import SpecError
from dde.mechanics.expressions import ExpressionLimits
from dde.spec.confine import confine, known_roots
from dde.spec.load import parse_yaml, read_spec_bytes, short

MODELS_FOLDER = "models"  # model files beside the specs: <spec folder>/models/<name>.yaml
KINDS = ("name", "file", "define")  # what a model section may say the model is
_ENTRIES: dict[str, Any] = {}  # DeclaredModel per (content, limits): parsed once per process
MAX_ENTRIES = 256


def read_file(value: Any, field: str, base_dir: Path, roots: list[Path]) -> dict:
    """The mapping of the model file ``value`` (relative to ``base_dir``), confined to
    ``roots`` and read with the spec loader."""
    if not isinstance(value, str) or not value.strip():
        raise SpecError(field, "must be the path of a model file (.yaml)", short(value))
    path = confine(value, field, base_dir, roots, "a model file")
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise SpecError(field, "must name a .yaml model file", short(value))
    if not (path.exists() or path.is_symlink()):
        raise SpecError(field, f"model file not found: {path}", short(value))
    raw = read_spec_bytes(path, "model file", field)  # a regular file of at most 1 MB
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise SpecError(field, f"{path.name}: the model file is not UTF-8 text") from None
    try:
        return parse_yaml(text)
    except SpecError as exc:
        where = f"{exc.path}: " if exc.path else ""
        raise SpecError(field, f"{path.name}: {where}{exc.message.replace('spec ', 'model ')}",
                        exc.value) from None


def absolutize(data: dict, base_dir: Path) -> None:
    """A relative ``model.file`` of a spec in ``base_dir`` made absolute, in place (for a
    base spec merged by ``extends``: its file is relative to its own folder)."""
    model = data.get("model") if isinstance(data, dict) else None
    if isinstance(model, dict) and isinstance(model.get("file"), str):
        file = Path(model["file"]).expanduser()
        if not file.is_absolute():
            model["file"] = str((base_dir / file).resolve())


def merge_kind(base: dict, child: dict) -> None:
    """Before ``extends`` merges ``child`` over ``base``: a child that says which model it
    runs (name, file or define) replaces the base's model, keeping only its params."""
    cm, bm = child.get("model"), base.get("model")
    if isinstance(cm, dict) and isinstance(bm, dict) and any(k in cm for k in KINDS):
        base["model"] = {k: v for k, v in bm.items() if k not in KINDS}


def inline(data: dict, base_dir: Path, roots: list[Path]) -> dict:
    """``data`` with its model file read into ``model.define`` (in place; also returned):
    ``model.file``, or ``models/<name>.yaml`` beside the spec for a name no model is
    registered under. A registered name with such a file beside the spec is ambiguous
    (SpecError: say ``file:`` to run the file)."""
    model = data.get("model") if isinstance(data, dict) else None
    if not isinstance(model, dict) or model.get("define") is not None:
        return data
    if model.get("file") is not None:
        model["define"] = read_file(model["file"], "model.file", base_dir, roots)
        return data
    name = model.get("name")
    if not isinstance(name, str) or not name or "/" in name or name.startswith("."):
        return data
    for suffix in (".yaml", ".yml"):
        beside = base_dir / MODELS_FOLDER / f"{name}{suffix}"
        if beside.is_file():
            from dde.models import MODELS

            if name in MODELS:
                raise SpecError("model.name", f"ambiguous: {name!r} is a registered model and "
                                f"{beside} is a model file beside the spec; run the file "
                                f"with model: {{file: {MODELS_FOLDER}/{name}{suffix}}}, or "
                                "rename it", name)
            rel = f"{MODELS_FOLDER}/{name}{suffix}"
            model["file"] = rel
            model["define"] = read_file(rel, "model.name", base_dir, roots)
            return data
    return data


def reinline(data: dict, overrides: list[str], base_dir: Path, roots: list[Path]) -> dict:
    """After overrides: one that changed which model the spec runs (``model.name=...``,
    ``model.file=...``) drops the model read before and reads the new one."""
    keys = [o.partition("=")[0].strip() for o in overrides]
    model = data.get("model")
    if not isinstance(model, dict):
        return data
    if "model.name" in keys:
        model.pop("define", None)
        if "model.file" not in keys:
            model.pop("file", None)
    elif "model.file" in keys:
        model.pop("define", None)
    elif not any(k.startswith("model.define") for k in keys):
        return data
    return inline(data, base_dir, roots)


def expression_limits(spec_limits: Any) -> ExpressionLimits:
    return ExpressionLimits(
        chars=int(getattr(spec_limits, "expression_chars", ExpressionLimits.chars)),
        nodes=int(getattr(spec_limits, "expression_nodes", ExpressionLimits.nodes)),
        depth=int(getattr(spec_limits, "expression_depth", ExpressionLimits.depth)))


def model_entry(section: Any, spec_limits: Any = None, base_dir: Path | None = None):
    """The :class:`ModelEntry` of a validated model section: the registered model
    ``name`` (KeyError when there is none), else the model of ``define`` (a model file
    read into it, or ``file`` read now, relative to ``base_dir``: the folder of the
    spec, the working directory for a spec dict that was not loaded from a file)."""
    from dde.models import get_model
    from dde.models.declared import entry_from_data

    data, file = section.define, section.file
    if data is None and file is not None:
        data = read_file(file, "model.file", Path(base_dir) if base_dir else Path.cwd(),
                         known_roots())
    if data is None:
        return get_model(section.name)
    limits = expression_limits(spec_limits)
    own = data.get("name") if isinstance(data, dict) else None
    if own is not None and own != section.name:
        raise SpecError("model.name", f"the model file calls itself {own!r}", section.name,
                        [own])
    where = file if file else "model.define"
    if file and not file.endswith((".yaml", ".yml")):
        where = "model.file"
    key = hashlib.sha256(json.dumps([data, section.name, where, limits.__dict__],
                                    sort_keys=True, default=str).encode()).hexdigest()
    entry = _ENTRIES.get(key)
    if entry is None:
        entry = entry_from_data(data, where, where, section.name, limits=limits)
        if len(_ENTRIES) >= MAX_ENTRIES:
            _ENTRIES.pop(next(iter(_ENTRIES)))
        _ENTRIES[key] = entry
    return entry

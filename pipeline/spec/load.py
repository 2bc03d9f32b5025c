"""Reading spec YAML safely: the safe loader (YAML 1.2 floats, no alias bombs), size and
nesting limits, and the plain-data check every spec passes before validation."""

from __future__ import annotations

import math
import os
import re
import stat
import sys
from pathlib import Path
from typing import Any

import yaml

from dde.errors import SpecError

MAX_SPEC_BYTES = 1_000_000
MAX_ALIASES = 100
MAX_NODES = 200_000  # after alias expansion (billion laughs)
_FLOAT_12 = re.compile(
    r"^[-+]?(?:\d[\d_]*\.?[\d_]*|\.\d[\d_]*)(?:[eE][-+]?\d+)?$|^[-+]?\.(?:inf|Inf|INF)$"
    r"|^\.(?:nan|NaN|NAN)$"
)


class _SpecConstruction:
    """What the spec loader builds differently from PyYAML's safe constructor: a key
    given twice is an error (YAML would keep the second silently)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for key_node, _ in node.value:
                if (not isinstance(key_node, yaml.ScalarNode)
                        or key_node.tag == "tag:yaml.org,2002:merge"):
                    continue
                key = key_node.value
                if key in seen:
                    raise SpecError(key, f"key given twice (lines {seen[key] + 1} and "
                                    f"{key_node.start_mark.line + 1}): keep one")
                seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


def _float_or_int(loader, node):
    text = loader.construct_scalar(node).replace("_", "")
    if re.fullmatch(r"[-+]?\d+", text):
        return int(text)
    return loader.construct_yaml_float(node)


def spec_loader(parser: type) -> type:
    """The spec loader on ``parser`` (``yaml.CSafeLoader`` or ``yaml.SafeLoader``): safe,
    reads YAML 1.2 floats such as ``1e-9`` as numbers (PyYAML's 1.1 rules read them as
    strings) and refuses a key given twice. Aliases and nesting are bounded before it
    runs (:func:`refuse_before_composing`)."""
    loader = type("SpecLoader", (_SpecConstruction, parser), {
        "yaml_implicit_resolvers": {
            k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:float"]
            for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()},
        "yaml_constructors": dict(yaml.SafeLoader.yaml_constructors)})
    loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))
    loader.add_constructor("tag:yaml.org,2002:float", _float_or_int)
    return loader


# libyaml's parser when PyYAML has it (every PyYAML wheel does; 6x faster than the
# pure-Python one on the shipped specs), else PyYAML's own: one parser per installation,
# for spec files, overrides and sweep values alike
_PARSER = yaml.CSafeLoader if getattr(yaml, "__with_libyaml__", False) else yaml.SafeLoader
_SafeLoader = spec_loader(_PARSER)


def load_value(text: str):
    """One YAML value with the spec's loader (used by overrides and sweep values); a
    text that is not YAML raises :class:`yaml.YAMLError`, one nested or aliased beyond
    the limits :class:`SpecError`."""
    refuse_before_composing(text)
    return _load(text)


def _load(text: str):
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:  # a lone surrogate (a command-line byte that is not UTF-8)
        raise yaml.YAMLError("not UTF-8 text") from None
    return yaml.load(text, Loader=_SafeLoader)  # noqa: S506 - SafeLoader subclass


def read_spec_bytes(path: str | Path, what: str = "spec file",
                    field: str = "") -> bytes:
    """The bytes of a spec file: a regular file (no directory, device, FIFO or socket:
    checked on the open descriptor, which is opened non-blocking so that a FIFO never
    blocks), at most ``MAX_SPEC_BYTES`` (checked before reading, and while reading)."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise SpecError(field, f"{what} not found: {path}") from None
    except IsADirectoryError:
        raise SpecError(field, f"{what} is a directory: {path}") from None
    except OSError as exc:
        raise SpecError(field, f"cannot open the {what} {path}: "
                        f"{exc.strerror or type(exc).__name__}") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise SpecError(field, f"{what} is a directory: {path}")
        if not stat.S_ISREG(st.st_mode):
            raise SpecError(field, f"{what} must be a regular file, not a "
                            f"{_file_kind(st.st_mode)}: {path}")
        if st.st_size > MAX_SPEC_BYTES:
            raise SpecError(field, f"{what} larger than {MAX_SPEC_BYTES} bytes: {path}")
        os.set_blocking(fd, True)
        with os.fdopen(fd, "rb", closefd=True) as fh:
            fd = -1
            raw = fh.read(MAX_SPEC_BYTES + 1)
    finally:
        if fd >= 0:
            os.close(fd)
    if len(raw) > MAX_SPEC_BYTES:  # it grew while being read
        raise SpecError(field, f"{what} larger than {MAX_SPEC_BYTES} bytes: {path}")
    return raw


def _file_kind(mode: int) -> str:
    for test, name in ((stat.S_ISFIFO, "FIFO"), (stat.S_ISCHR, "character device"),
                       (stat.S_ISBLK, "block device"), (stat.S_ISSOCK, "socket")):
        if test(mode):
            return name
    return "special file"


def load_yaml(path: str | Path) -> dict:
    raw = read_spec_bytes(path)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise SpecError("", "spec file is not UTF-8 text") from None
    return parse_yaml(text)


PARSE_MEMO_ENTRIES = 256  # specs parsed once per process (dde reproduce reads each
PARSE_MEMO_TEXT = 64_000  # spec and base 2-3 times); larger texts are parsed every time
_PARSED: dict[str, dict] = {}


def parse_yaml(text: str) -> dict:
    """The spec mapping of ``text`` (SpecError naming the line for malformed YAML). The
    same text is parsed once per process (the memo holds at most ``PARSE_MEMO_ENTRIES``
    texts of at most ``PARSE_MEMO_TEXT`` characters); each call gets its own copy."""
    import copy

    if text in _PARSED:
        return copy.deepcopy(_PARSED[text])
    data = _parse_yaml(text)
    if len(text) <= PARSE_MEMO_TEXT:
        if len(_PARSED) >= PARSE_MEMO_ENTRIES:
            _PARSED.pop(next(iter(_PARSED)))
        _PARSED[text] = copy.deepcopy(data)
    return data


MAX_EVENT_DEPTH = 64  # refused before composing; 13-64 levels: check_values names the path


def refuse_before_composing(text: str) -> None:
    """SpecError for a document nested more than ``MAX_EVENT_DEPTH`` levels deep or with
    more than ``MAX_ALIASES`` aliases, read from the parser's event stream before the
    document is composed, stopping at the first event past a limit. Nesting: PyYAML's
    pure-Python scanner is quadratic in the depth of flow collections (``a: [[[[...``
    1000 levels deep took 0.9 s to be refused) and composing recurses. Aliases: a
    billion-laughs document is refused before any expansion. The events come from libyaml
    when PyYAML has it (0.1 ms for a spec; its scanner refuses 1000 levels itself), else
    from the pure-Python parser. A document the event parser cannot read otherwise is
    left to the loader, whose error is the one reported."""
    opening = (yaml.MappingStartEvent, yaml.SequenceStartEvent)
    closing = (yaml.MappingEndEvent, yaml.SequenceEndEvent)
    depth = aliases = 0
    try:
        for event in yaml.parse(text, Loader=_PARSER):
            if isinstance(event, opening):
                depth += 1
                if depth > MAX_EVENT_DEPTH:
                    raise SpecError("", f"nesting too deep (more than {MAX_DEPTH} levels)")
            elif isinstance(event, closing):
                depth -= 1
            elif isinstance(event, yaml.AliasEvent):
                aliases += 1
                if aliases > MAX_ALIASES:
                    raise SpecError("", f"more than {MAX_ALIASES} YAML aliases "
                                    "(refusing expansion)")
    except SpecError:
        raise
    except yaml.YAMLError as exc:
        if "maximum nesting depth" in str(exc):  # libyaml's own limit (1000 levels)
            raise SpecError("", f"nesting too deep (more than {MAX_DEPTH} levels)") from None
    except Exception:  # noqa: BLE001, S110 - the loader below reports what it is
        pass


def _parse_yaml(text: str) -> dict:
    refuse_before_composing(text)
    try:
        data = _load(text)
    except SpecError:
        raise
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise SpecError("", f"malformed YAML{where}: {_one_line(problem)}") from None
    except RecursionError:
        raise SpecError("", f"nesting too deep (more than {MAX_DEPTH} levels)") from None
    except Exception as exc:  # noqa: BLE001 - whatever the safe constructors throw
        # a scalar they cannot build: an integer of more than 4300 digits, an
        # impossible !!timestamp, a malformed !!int / !!float, !!bool maybe ...
        raise SpecError("", f"malformed YAML value: {type(exc).__name__}: "
                        f"{_one_line(str(exc))}") from None
    if data is None:
        raise SpecError("", "spec is empty")
    if not isinstance(data, dict):
        raise SpecError("", "spec must be a mapping of sections", type(data).__name__)
    check_values(data)
    return data


def _one_line(text: str, limit: int = 200) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


class _Clipped:
    """A value whose repr is cut short (error messages must stay readable)."""

    def __init__(self, text: str):
        self.text = text

    def __repr__(self) -> str:
        return self.text


def short(value: Any, limit: int = 200) -> Any:
    """``value``, or a stand-in with a truncated repr when its repr is long."""
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - a repr that fails is replaced, never raised
        return _Clipped(f"<{type(value).__name__}>")
    return value if len(text) <= limit else _Clipped(text[: limit - 1] + "…")


MAX_DEPTH = 12
MAX_KEY = 200
_PLAIN_SCALARS = (str, bool, int, float, type(None))


def check_values(obj, path: str = "", depth: int = 0, budget: list[int] | None = None) -> None:
    """Everything in a spec is plain data: mappings with string keys, lists, strings,
    finite numbers, booleans and null; at most 12 levels and 200 000 nodes.

    Run on the parsed YAML and again on the merged dict (extends, overrides, sweeps)
    before validation, so that dates, sets, bytes, NaN, giant integers or strings
    that are not UTF-8 never reach the model and controller code. Nodes count after
    alias expansion, but a mapping or list met again (a YAML alias is the same object)
    is not walked again: its node count and height are known, so an alias bomb is
    refused after its few distinct nodes, not after 200 000.
    """
    budget = [MAX_NODES] if budget is None else budget
    _check_node(obj, path, depth, budget, {})


def _check_node(obj, path: str, depth: int, budget: list[int], passed: dict) -> int:
    """:func:`check_values` of one node; returns its height (1 for a scalar).
    ``passed``: id of each mapping or list that passed -> (nodes, height)."""
    if isinstance(obj, (dict, list)) and id(obj) in passed:
        nodes, height = passed[id(obj)]
        if depth + height - 1 <= MAX_DEPTH:  # nothing below it too deep: it passes again
            budget[0] -= nodes
            if budget[0] < 0:
                raise _too_many_nodes()
            return height
    before = budget[0]
    budget[0] -= 1
    if budget[0] < 0:
        raise _too_many_nodes()
    if depth > MAX_DEPTH:
        raise SpecError(path, f"nesting too deep (more than {MAX_DEPTH} levels)")
    below = 0
    if isinstance(obj, dict):
        for k, v in obj.items():
            if not isinstance(k, str):
                raise SpecError(path, "keys must be strings", short(k))
            if len(k) > MAX_KEY:
                raise SpecError(path, f"key longer than {MAX_KEY} characters", short(k))
            sub = f"{path}.{k}" if path else k
            _check_text(k, sub, "key")
            below = max(below, _check_node(v, sub, depth + 1, budget, passed))
    elif isinstance(obj, list):
        if len(obj) > 100_000:
            raise SpecError(path, "list too long")
        for i, v in enumerate(obj):
            below = max(below, _check_node(v, f"{path}[{i}]", depth + 1, budget, passed))
    elif isinstance(obj, str):
        _check_text(obj, path, "string")
    elif isinstance(obj, float):
        if not math.isfinite(obj):
            raise SpecError(path, "must be a finite number", obj)
    elif isinstance(obj, int) and not isinstance(obj, bool):
        if abs(obj) > sys.float_info.max:
            raise SpecError(path, "number out of range", short(obj))
    elif not isinstance(obj, _PLAIN_SCALARS):
        raise SpecError(path, "values must be strings, numbers, booleans, null, lists or "
                        f"mappings, not {type(obj).__name__}", short(obj))
    if isinstance(obj, (dict, list)):
        passed[id(obj)] = (before - budget[0], below + 1)
    return below + 1


def _too_many_nodes() -> SpecError:
    return SpecError("", f"spec expands to more than {MAX_NODES} nodes (YAML alias bomb?)")


def _check_text(text: str, path: str, what: str) -> None:
    if "\x00" in text:
        raise SpecError(path, f"{what} contains a NUL character", short(text))
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise SpecError(path, f"{what} is not valid UTF-8 text", short(text)) from None



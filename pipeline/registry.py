"""One registry type for every pluggable kind: models, controllers, terrains,
formulations, solvers and figures.

A :class:`Registry` maps names to entries. It is filled in three ways, in this order,
the first time it is read:

1. entries registered by the modules that define them (``REGISTRY.register(...)``);
2. the ``discover`` hook of the registry (dde's own package: every module of
   ``pipeline/models/`` for models, ...), run once;
3. Python entry points of the registry's ``group`` (``dde.models``, ``dde.controllers``,
   ``dde.terrains``): a separate package adds a robot, a controller or a terrain with

   .. code-block:: toml

      [project.entry-points."dde.models"]
      cart_pole = "dde_cartpole.model:ENTRY"

   The object an entry point names is registered under the entry point's name (a
   module whose import registers its entries is fine too). An entry point naming a
   module that registers nothing is offered to the registry's ``from_module`` hook:
   for models, the model file ``<name>.yaml`` the package ships
   (``dde.models.declared.entry_from_package``).

A plugin that fails to import never breaks dde: the failure is kept in
:attr:`Registry.broken` (shown by ``dde list``), and asking for that name raises a
:class:`LookupError` that quotes it. So does a plugin typed wrong at the door: a
registry's ``check`` (e.g. :func:`instance_of`) is applied to what each entry point
yields, and an int where a model entry belongs is ``BROKEN PLUGIN``, never an entry.
"""

from __future__ import annotations

import difflib
import os
import re
import sys
from collections.abc import Callable, Iterator
from typing import Any, Generic, TypeVar

T = TypeVar("T")
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")


class Registry(Generic[T]):
    """Named entries of one kind (``kind`` is used in messages: "model", "terrain type")."""

    def __init__(self, kind: str, group: str | None = None,
                 discover: Callable[[], None] | None = None,
                 check: Callable[[Any], str] | None = None):
        self.kind = kind
        self.group = group
        self._discover = discover
        self._check = check  # what an entry point must yield: "" or why it is not that
        self._entries: dict[str, T] = {}
        self._origin: dict[str, str] = {}
        self.broken: dict[str, str] = {}
        self._loaded = discover is None and group is None
        # (module, entry point name) -> entry or None: what an entry point naming a
        # module that registered nothing stands for (set by the kind's own package)
        self.from_module: Callable[[Any, str], T | None] | None = None

    # ---- filling -----------------------------------------------------------------------
    def register(self, name: str, entry: T, origin: str = "dde") -> T:
        """Add ``entry`` under ``name`` (a later registration of the same name replaces it)."""
        if not isinstance(name, str) or not _NAME.fullmatch(name):
            raise ValueError(f"{self.kind} name must be letters, digits, '_', '-' or '.', "
                             f"got {name!r}")
        self._entries[name] = entry
        self._origin[name] = origin
        return entry

    def register_deferred(self, name: str, make: Callable[[], T], origin: str = "dde") -> None:
        """Add an entry made by ``make()`` when it is first read (its name is known now:
        a model file dde ships is parsed only by the processes that use it)."""
        self.register(name, _Deferred(make), origin)  # type: ignore[arg-type]

    def _entry(self, name: str) -> T:
        entry = self._entries[name]
        if isinstance(entry, _Deferred):
            entry = self._entries[name] = entry.make()
        return entry

    def load(self) -> None:
        """Run the discovery hook and load entry points (once per process)."""
        if self._loaded:
            return
        self._loaded = True
        if self._discover is not None:
            self._discover()
        if self.group:
            self._load_entry_points()

    def _load_entry_points(self) -> None:
        for ep in _entry_points(self.group):
            try:
                obj = ep.load()
            except Exception as exc:  # noqa: BLE001 - a broken plugin is reported, not fatal
                self.broken[ep.name] = f"{ep.value}: {type(exc).__name__}: {exc}"
                continue
            if ep.name in self._entries:
                continue  # registered itself on import
            if _is_module(obj):
                if self.from_module is None:
                    continue
                try:
                    obj = self.from_module(obj, ep.name)
                except Exception as exc:  # noqa: BLE001 - a broken plugin file is reported
                    self.broken[ep.name] = f"{ep.value}: {type(exc).__name__}: {exc}"
                    continue
                if obj is None:
                    continue
            why = self._check(obj) if self._check is not None else ""
            if why:  # typed at the door: listed as broken, never registered
                self.broken[ep.name] = f"{ep.value}: {why}"
                continue
            try:
                self.register(ep.name, obj, origin=ep.value)
            except ValueError as exc:
                self.broken[ep.name] = f"{ep.value}: {exc}"

    # ---- reading -----------------------------------------------------------------------
    def get(self, name: str) -> T:
        """The entry ``name``; :class:`LookupError` naming the valid ones otherwise."""
        self.load()
        try:
            return self._entry(name)
        except (KeyError, TypeError):
            pass
        if name in self.broken:
            raise LookupError(f"{self.kind} {name!r} failed to load: {self.broken[name]}")
        raise LookupError(f"unknown {self.kind} {name!r}{self.suggest(name)}")

    def suggest(self, name: Any) -> str:
        """"; did you mean 'x'?" for a near miss, else ""."""
        if not isinstance(name, str):
            return ""
        close = difflib.get_close_matches(name, self.names(), n=1, cutoff=0.6)
        return f"; did you mean {close[0]!r}?" if close else ""

    def names(self) -> list[str]:
        self.load()
        return sorted(self._entries)

    def origin(self, name: str) -> str:
        """``dde`` for dde's own entries, the entry point's target for plugins."""
        self.load()
        return self._origin[name]

    def items(self) -> list[tuple[str, T]]:
        """(name, entry) in registration order (dde's own first, then plugins)."""
        self.load()
        return [(name, self._entry(name)) for name in list(self._entries)]

    def __contains__(self, name: object) -> bool:
        self.load()
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        self.load()
        return len(self._entries)

    def __getitem__(self, name: str) -> T:
        self.load()
        return self._entry(name)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {len(self._entries)} entries)"


def instance_of(cls: type, what: str) -> Callable[[Any], str]:
    """A registry ``check``: entries must be instances of ``cls`` (named ``what``)."""
    def check(obj: Any) -> str:
        return "" if isinstance(obj, cls) else f"yields {_kind(obj)}, not {what}"
    return check


def subclass_of(cls: type, what: str) -> Callable[[Any], str]:
    """A registry ``check``: entries must be subclasses of ``cls`` (named ``what``)."""
    def check(obj: Any) -> str:
        ok = isinstance(obj, type) and issubclass(obj, cls)
        return "" if ok else f"yields {_kind(obj)}, not {what}"
    return check


def with_attributes(what: str, *names: str) -> Callable[[Any], str]:
    """A registry ``check``: entries must have the attributes ``names`` (an interface)."""
    def check(obj: Any) -> str:
        missing = [n for n in names if not hasattr(obj, n)]
        return "" if not missing else (f"yields {_kind(obj)}, not {what} (no "
                                       f"{', '.join(missing)})")
    return check


def _kind(obj: Any) -> str:
    name = obj.__name__ if isinstance(obj, type) else type(obj).__name__
    article = "an" if name[:1].lower() in "aeiou" else "a"
    return f"the class {name}" if isinstance(obj, type) else f"{article} {name}"


_SCANNED: dict[str, Any] = {}  # the last scan of every distribution's entry points


def _entry_points(group: str) -> Any:
    """The entry points of ``group``. Every installed distribution's entry points are
    read in one scan, shared by the registries of this process (a scan reads every
    ``entry_points.txt`` on ``sys.path`` whatever the group: 5 ms, five times over
    before), and read again when ``sys.path`` or a distribution on it changed (a plugin
    installed meanwhile: :func:`_path_state`)."""
    from importlib.metadata import entry_points

    state = _path_state()
    if _SCANNED.get("state") != state:
        _SCANNED.update(state=state, entry_points=entry_points())
    return _SCANNED["entry_points"].select(group=group)


def _path_state() -> tuple:
    """``sys.path`` with, for each folder, the distributions it holds and when each was
    written (an install, an upgrade or a reinstall of the same version all move it;
    the folder's own time also moves when Python writes a ``__pycache__`` there)."""
    state = []
    for entry in sys.path:
        try:
            with os.scandir(entry or ".") as found:
                dists = frozenset((d.name, d.stat().st_mtime_ns) for d in found
                                  if d.name.endswith(_DISTS))
        except (OSError, ValueError):
            dists = None
        state.append((entry, dists))
    return tuple(state)


_DISTS = (".dist-info", ".egg-info")


class _Deferred:
    """An entry not made yet (:meth:`Registry.register_deferred`)."""

    def __init__(self, make: Callable[[], Any]):
        self.make = make


def _is_module(obj: Any) -> bool:
    import types

    return isinstance(obj, types.ModuleType)


def import_package_modules(package: str, skip: tuple[str, ...] = ()) -> None:
    """Import every module of ``package`` (but ``skip``): the discovery hook of dde's
    own registries, so that a new model, controller or figure is just a new file."""
    import importlib
    import pkgutil

    pkg = importlib.import_module(package)
    for mod in sorted(m.name for m in pkgutil.iter_modules(pkg.__path__)):
        if mod not in skip and not mod.startswith("_"):
            importlib.import_module(f"{package}.{mod}")

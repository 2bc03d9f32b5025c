"""The kinds of run a spec can be: which top-level section makes a spec a job of which kind
(docs/architecture.md, "Run kinds").

A kind is an object registered in :data:`KINDS` (entry point group ``dde.kinds``; dde's
own ``simulation`` and ``optimization`` kinds are declared there the same way a plugin
declares its own). This floor only needs three things of a kind: its ``section`` (the
top-level spec key that marks its specs, None for the default kind that claims every
other spec), ``claims(raw)`` and ``validate_section(value, path)``, so that
:func:`dde.spec.validate_structure` checks every kind's section in the same pass as
the rest of the spec. The lifecycle of a job of any kind is :mod:`dde.run.job`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from dde.errors import SpecError
from dde.registry import Registry, with_attributes

KINDS: Registry[Any] = Registry("run kind", group="dde.kinds", check=with_attributes(
    "a run kind", "name", "section", "priority", "claims", "validate_section", "quick",
    "prepare", "check", "warm", "execute", "describe"))


def kinds() -> list[Any]:
    """Every registered kind, in registration order (dde's own first)."""
    out = [kind for _, kind in KINDS.items()]
    if not out:  # pragma: no cover - an uninstalled checkout: no entry points
        raise RuntimeError("no run kinds are registered (entry point group dde.kinds): "
                           "install dde (pip install -e .) so that its entry points exist")
    return out


def sections() -> dict[str, Any]:
    """Top-level spec section -> the kind it marks (the default kind has none)."""
    return {k.section: k for k in kinds() if getattr(k, "section", None)}


def kind_of(raw: Mapping[str, Any]) -> Any:
    """The kind that claims the raw spec ``raw``: the one kind with a section that
    claims it, else the default kind (the one without a section: a simulation).
    Two kinds claiming one spec is a :class:`SpecError` naming both sections."""
    claimed = [k for k in kinds() if getattr(k, "section", None) and k.claims(raw)]
    if len(claimed) > 1:
        names = [k.section for k in claimed]
        raise SpecError(names[1], f"a spec is one kind of run; it has the sections of "
                        f"{len(claimed)} kinds ({', '.join(names)}): keep one", names)
    if claimed:
        return claimed[0]
    default = [k for k in kinds() if not getattr(k, "section", None)]
    if not default:  # pragma: no cover - dde's own simulation kind is always there
        raise RuntimeError("no default run kind registered")
    return default[0]

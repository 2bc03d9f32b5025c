"""Designs cached by content, like compiled code (issue 29).

A design (the frozen-LQR gains of 461 algebraic Riccati equations and Kalman
decompositions along a Monte-Carlo path, say) is a deterministic function of its
numeric inputs and of the code that computes it. :func:`cached` keys the result by the
SHA-256 of both — every input array's dtype, shape and bytes, and the source of the
design's modules (:func:`dde.identity.code_key`) — and keeps it as an ``.npz`` file in
``~/.cache/dde/designs`` (``$DDE_CACHE_DIR/designs`` when that is set), written
atomically. A hit returns the stored arrays, bit for bit the ones the computation gave,
so a trajectory designed from the cache is the one designed without it; a changed input
or a changed line of the design's code is a new key. ``DDE_NO_DESIGN_CACHE=1`` turns it
off (every design computed).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np


def design_cache_dir() -> Path:
    env = os.environ.get("DDE_CACHE_DIR")
    base = Path(env) if env else Path.home() / ".cache" / "dde" / "compiled"
    return base.parent / "designs" if not env else base / "designs"


def enabled() -> bool:
    return not os.environ.get("DDE_NO_DESIGN_CACHE")


def design_key(kind: str, inputs: Mapping[str, object], code: str) -> str:
    h = hashlib.sha256(f"{kind}\0{code}".encode())
    for name in sorted(inputs):
        v = inputs[name]
        a = np.ascontiguousarray(np.asarray(v if v is not None else np.zeros(0)))
        h.update(f"\0{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()[:32]


def cached(kind: str, inputs: Mapping[str, object], compute: Callable[[], dict],
           modules: tuple[str, ...]) -> tuple[dict[str, np.ndarray], bool]:
    """(the design's arrays, whether they came from the cache): ``compute()`` → a dict of
    arrays, run only when no file holds the design of these ``inputs`` by the current
    source of ``modules``."""
    if not enabled():
        return {k: np.asarray(v) for k, v in compute().items()}, False
    from dde.identity import code_key

    key = design_key(kind, inputs, code_key(list(modules)))
    folder = design_cache_dir()
    file = folder / f"{kind}-{key}.npz"
    try:
        with np.load(file, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}, True
    except (OSError, ValueError, KeyError):
        pass
    out = {k: np.asarray(v) for k, v in compute().items()}
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".npz.tmp")
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **out)
        os.replace(tmp, file)
    except OSError:  # a read-only or full disk: the design is still returned
        pass
    return out, False

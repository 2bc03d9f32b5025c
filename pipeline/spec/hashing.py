"""Hashing a resolved spec: the canonical JSON form and the ``spec_hash``."""

from __future__ import annotations

import hashlib
import json
import math

from dde.errors import SpecError


def canonical_json(obj) -> str:
    def clean(o):
        if isinstance(o, float):
            if math.isnan(o) or math.isinf(o):
                raise SpecError("", "non-finite number in spec", o)
            return float(repr(o)) if o != int(o) or abs(o) > 2**52 else float(o)
        if isinstance(o, dict):
            return {k: clean(v) for k, v in sorted(o.items())}
        if isinstance(o, list):
            return [clean(v) for v in o]
        return o

    return json.dumps(clean(obj), sort_keys=True, separators=(",", ":"))


def spec_hash(resolved: dict, code_version: str) -> str:
    h = hashlib.sha256()
    h.update(canonical_json(resolved).encode())
    h.update(code_version.encode())
    return h.hexdigest()[:16]

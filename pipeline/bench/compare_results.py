"""Compare the trajectories of two results folders bit for bit (``/state`` of every HDF5).

    python -m dde.bench.compare_results RESULTS_A RESULTS_B

Used to show that a change that should not move a trajectory does not: every
``trajectory.h5`` under A (runs and sweep points, matched by their run folder's name;
sweep points by their swept values, since their folders are named by a spec_hash that
covers the code) must exist under B with an identical ``/time`` and ``/state``.
Exit 0 if all are identical, 1 otherwise (each difference printed).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import h5py
import numpy as np


def _key(h5: Path, root: Path) -> str:
    """Run name, or ``<sweep>/<swept values>`` for a sweep point."""
    rel = h5.relative_to(root)
    if len(rel.parts) >= 4 and rel.parts[1] == "runs":
        with h5py.File(h5, "r") as f:
            spec = f.attrs.get("spec", "")
        import hashlib

        import yaml

        # the whole resolved spec (not the spec_hash folder name: it changes with the
        # code): points that differ in any key (a controller's goal, a bound) stay apart
        doc = yaml.safe_load(spec) if spec else {}
        digest = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:12]
        return f"{rel.parts[0]}/{digest}"
    return str(rel.parent)


def collect(root: Path) -> dict[str, Path]:
    return {_key(p, root): p for p in sorted(root.rglob("trajectory.h5"))
            if not any(part.startswith(".") for part in p.relative_to(root).parts)}


def compare(a: Path, b: Path) -> list[str]:
    """Differences between the trajectories of two results folders (empty: identical)."""
    left, right = collect(a), collect(b)
    problems = [f"missing in {b}: {k}" for k in sorted(set(left) - set(right))]
    problems += [f"missing in {a}: {k}" for k in sorted(set(right) - set(left))]
    for key in sorted(set(left) & set(right)):
        with h5py.File(left[key], "r") as fa, h5py.File(right[key], "r") as fb:
            for name in ("time", "state"):
                xa, xb = np.asarray(fa[name]), np.asarray(fb[name])
                if xa.shape != xb.shape:
                    problems.append(f"{key} /{name}: shape {xa.shape} vs {xb.shape}")
                elif not np.array_equal(xa, xb, equal_nan=True):
                    diff = float(np.nanmax(np.abs(xa - xb)))
                    problems.append(f"{key} /{name}: max |difference| {diff:.3g}")
    return problems


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    args = ap.parse_args(argv)
    problems = compare(args.a, args.b)
    n = len(collect(args.a))
    for p in problems:
        print(p)
    print(f"{n} trajectories in {args.a}; {len(problems)} differences")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())

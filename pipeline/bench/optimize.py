"""``python -m dde.bench.optimize`` (part of ``make bench``): the time ``dde optimize``
needs for the Sfeir Table 5.2 problem (issue 20 target: solved in ≤ 30 s), split into
building the problem, the guess run, IPOPT and the replay by ``dde run``.

Run in a temporary folder (nothing is written to results/); ``--quick`` uses the
spec's QUICK mesh.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

SPEC = Path(__file__).resolve().parents[2] / "experiments" / "ext-optimal-sfeir-table-5.2.yaml"
TARGET_S = 30.0


def bench(spec: Path = SPEC, quick: bool = False) -> dict:
    from dde.optimize.api import optimize
    from dde.spec import load_spec

    raw = load_spec(spec)
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        try:
            t0 = time.perf_counter()
            res = optimize(raw, out=Path(tmp) / "opt", force=True, quick=quick)
            wall = time.perf_counter() - t0
        finally:
            os.chdir(cwd)
    i = res.info
    return {"problem": spec.stem + (" (quick)" if quick else ""), "status": i["status"],
            "iterations": i["iterations"], "variables": i["n_variables"],
            "ipopt_s": round(i["solve_s"], 2), "optimize_wall_s": round(wall, 2),
            "replay_position_error_m": i.get("replay_position_error", float("nan"))}


def main(argv: list[str] | None = None) -> int:
    from dde.io.summary import to_markdown

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    import pandas as pd

    row = bench(quick=args.quick)
    print(to_markdown(pd.DataFrame([row])))
    print(f"\nSfeir Table 5.2 optimization (IPOPT) ≤ {TARGET_S:g} s: "
          f"{'met' if row['ipopt_s'] <= TARGET_S else 'NOT met'} ({row['ipopt_s']} s; "
          f"whole dde optimize incl. guess run and replay {row['optimize_wall_s']} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""``python -m dde.bench.optimize`` (part of ``make bench``): the shipped optimizations
against the ``dde run`` of their own replays, measured in one run (issue 29's criteria):

- the Table 5.2 optimum: IPOPT's solve (``solve_s``: the NLP and, where it runs, the
  mesh refinement) ≤ 2 × one ``dde run`` of its replay; the replay ends ≤ 1e-3 m from
  the goal without any correction;
- minimum time: T ≤ 191.09 s (issue 20's upper bound + 0.05 s), replay endpoint
  ≤ 1e-3 m without correction and inside |d| ≤ 0.525552 m, its solve (the fixed-T warm
  start, the free-T NLP, the refinement) ≤ 3 × the Table 5.2 solve;
- the Fig. 5.13 bump window: its solve ≤ 3 × one ``dde run`` of its replay.

Each ``dde run`` of a replay is timed in this process (``dde.run``, forced: the whole
run, building the table controller included), right after its optimization, so that
the ratios share the machine's load. Run in a temporary folder (nothing is written to
results/); ``--quick`` uses the specs' QUICK meshes; ``--only table-5.2`` etc. picks
problems.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"
SPEC = EXPERIMENTS / "ext-optimal-sfeir-table-5.2.yaml"
MIN_TIME = EXPERIMENTS / "ext-optimal-sfeir-min-time.yaml"
BUMP = EXPERIMENTS / "ext-optimal-rough-bump.yaml"
TABLE_RATIO, MIN_TIME_RATIO, BUMP_RATIO = 2.0, 3.0, 3.0
T_LIMIT = 191.04 + 0.05  # s: issue 20's minimum time (an upper bound) + 0.05 s
D_BOUND = 0.525552  # m
MISS = 1e-3  # m


def _one(spec: Path, tmp: Path, key: str, quick: bool, overrides: list[str] | None = None
         ) -> dict:
    """Optimize ``spec`` into tmp/key and time one ``dde run`` of its replay."""
    import numpy as np

    from dde.optimize.api import optimize
    from dde.run.api import load_result, run

    t0 = time.perf_counter()
    res = optimize(spec, overrides, out=tmp / key, force=True, quick=quick)
    wall = time.perf_counter() - t0
    t0 = time.perf_counter()
    run(tmp / key / "replay.yaml", out=tmp / f"{key}-replay-again", force=True)
    replay_s = time.perf_counter() - t0
    i = res.info
    tr = load_result(tmp / key / "replay").trajectory()
    return {"problem": key + (" (quick)" if quick else ""), "status": i["status"],
            "T_s": i["t_final"], "intervals": i.get("intervals"),
            "iterations": i.get("iterations_total", i["iterations"]),
            "variables": i["n_variables"], "solve_s": round(i["solve_s"], 2),
            "dde_run_replay_s": round(replay_s, 2),
            "ratio": round(i["solve_s"] / replay_s, 2), "optimize_wall_s": round(wall, 2),
            "replay_miss_m": i.get("replay_position_error",
                                   i.get("replay_terminal_error_max", float("nan"))),
            "replay_max_abs_d_m": float(np.max(np.abs(tr.column("d")))),
            "replay_effort": i.get("replay_effort"), "objective": i["objective"]}


def bench(quick: bool = False, only: list[str] | None = None) -> list[dict]:
    only = only or ["table-5.2", "min-time", "bump"]
    rows = []
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        os.chdir(tmp)
        try:
            if "table-5.2" in only or "min-time" in only:
                rows.append(_one(SPEC, tmp, "table-5.2", quick))
            if "min-time" in only:
                rows.append(_one(MIN_TIME, tmp, "min-time", quick))
            if "bump" in only:
                rows.append(_one(BUMP, tmp, "bump", quick))
        finally:
            os.chdir(cwd)
    return rows


def verdicts(rows: list[dict]) -> list[str]:
    by = {r["problem"].split(" ")[0]: r for r in rows}
    out = []

    def line(ok: bool, text: str) -> None:
        out.append(f"{'met    ' if ok else 'NOT met'}  {text}")

    t = by.get("table-5.2")
    if t:
        line(t["ratio"] <= TABLE_RATIO and t["replay_miss_m"] <= MISS,
             f"Table 5.2: solve {t['solve_s']} s ≤ {TABLE_RATIO:g} × dde run of its replay "
             f"{t['dde_run_replay_s']} s (× {t['ratio']}); replay endpoint "
             f"{t['replay_miss_m']:.3g} m ≤ {MISS:g} m")
    m = by.get("min-time")
    if m and t:
        ratio = m["solve_s"] / t["solve_s"]
        line(m["T_s"] <= T_LIMIT and m["replay_miss_m"] <= MISS
             and m["replay_max_abs_d_m"] <= D_BOUND + 1e-9 and ratio <= MIN_TIME_RATIO,
             f"minimum time: T = {m['T_s']:.5g} s ≤ {T_LIMIT:g} s; replay endpoint "
             f"{m['replay_miss_m']:.3g} m ≤ {MISS:g} m; max |d| {m['replay_max_abs_d_m']:.6g} "
             f"m ≤ {D_BOUND} m; solve {m['solve_s']} s ≤ {MIN_TIME_RATIO:g} × the Table 5.2 "
             f"solve (× {ratio:.3g})")
    b = by.get("bump")
    if b:
        line(b["ratio"] <= BUMP_RATIO, f"Fig. 5.13 bump window: solve {b['solve_s']} s ≤ "
             f"{BUMP_RATIO:g} × dde run of its replay {b['dde_run_replay_s']} s "
             f"(× {b['ratio']})")
    return out


def main(argv: list[str] | None = None) -> int:
    from dde.io.summary import to_markdown

    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", action="append", choices=["table-5.2", "min-time", "bump"])
    args = ap.parse_args(argv)
    import pandas as pd

    rows = bench(quick=args.quick, only=args.only)
    print(to_markdown(pd.DataFrame(rows)))
    print(f"\nload average at the end: {' '.join(open('/proc/loadavg').read().split()[:3])}"
          if Path("/proc/loadavg").is_file() else "")
    for v in verdicts(rows):
        print(v)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

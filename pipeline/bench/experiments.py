"""``make bench`` (part): whole-process ``dde run`` per experiment, cold and warm, with the
split of its time, into ``results/bench.md``.

    python -m dde.bench.experiments [--all] [--out results/bench.md]

One experiment per model and controller type by default (``--all``: every spec in
experiments/). Each runs as a user types it: a new process, ``dde run SPEC`` with the
recording, no environment variable of dde's. *Cold* is an empty compile cache of its
own (``DDE_CACHE_DIR``) and a fresh process; *warm* is a second process on the same
cache (libraries built in the background by the cold run, if the cost model started
any, are waited for first: that is the steady state a user reaches). The split comes
from the run's own ``run.json`` (``timings``). Verdicts: cold ≤ 1.3 × warm for every
experiment; fig-5.14 without recording ≤ 2.5 s; fig-5.13 with recording ≤ 2.5 s warm
and ≤ 3 s cold; each recording ≤ 1.5 × its HDF5 and its writing ≤ 25 % of the whole
process (issue 18), and the first also over every result already in ``results/`` (a full
``make reproduce``: every thesis experiment, sizes only, nothing rerun).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPRESENTATIVE = [  # one per model and controller type
    "drift/pendulum-free-lambda_dot.yaml",  # pendulum, constant
    "fig-3.3-diffdrive-lqr.yaml",  # diff_drive, lqr (frozen)
    "fig-4.2-wheel2d-flat.yaml",  # flexible_wheel_2d, pd
    "fig-4.4-wheel2d-bump.yaml",  # terrain: gaussian
    "fig-4.6-disk3d-gaussian.yaml",  # flexible_disk_3d
    "fig-5.6-sfeir-dubins-corrected.yaml",  # sfeir_flat, sfeir_dubins (planner)
    "fig-5.13-rough-bump-uncorrected.yaml",  # rough_terrain_vehicle, bump_correction
    "fig-5.11-rough-dubins-flat.yaml",  # rough_dubins (planner)
    "fig-5.14-simplified3d-line.yaml",  # simplified_3d, lqr frozen on a line
    "fig-5.14-simplified3d-line-riccati.yaml",  # lqr riccati
]
SPLIT = ("startup_s", "resolve_s", "derive_s", "formulate_s", "design_s", "close_loop_s",
         "compile_s", "integrate_s", "simulate_s", "write_hdf5_s", "write_recording_s",
         "write_table_s")


def _dde(spec: Path, out: Path, cache: Path, extra: list[str]) -> tuple[float, dict]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("DDE_", "OPENBLAS",
                                                                      "OMP_", "MKL_"))}
    env["DDE_CACHE_DIR"] = str(cache)
    cmd = [sys.executable, "-c", "from dde.cli.main import main; main()", "run",
           str(spec), "--out", str(out), "--force", "-q", *extra]
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    timings = json.loads((out / "run.json").read_text()).get("timings", {})
    rrd, h5 = out / "recording.rrd", out / "trajectory.h5"
    if rrd.is_file() and h5.is_file():
        timings["rrd/h5"] = rrd.stat().st_size / h5.stat().st_size
    return wall, timings


def _wait_for_builds(cache: Path, limit_s: float = 900.0) -> None:
    t0 = time.perf_counter()
    while list(cache.glob("dde_*.pending")) and time.perf_counter() - t0 < limit_s:
        time.sleep(0.5)


def bench_experiment(spec: Path, extra: list[str] | None = None) -> dict:
    extra = extra or []
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"
        cold, t_cold = _dde(spec, Path(tmp) / "cold", cache, extra)
        _wait_for_builds(cache)
        warm, t_warm = _dde(spec, Path(tmp) / "warm", cache, extra)
    row = {"experiment": spec.stem + (" " + " ".join(extra) if extra else ""),
           "cold_s": cold, "warm_s": warm, "cold/warm": cold / warm}
    row.update({f"warm {k.removesuffix('_s')}": t_warm.get(k, float("nan")) for k in SPLIT})
    row["cold compile"] = t_cold.get("compile_s", float("nan"))
    row["rrd/h5"] = t_warm.get("rrd/h5", float("nan"))
    row["recording share"] = t_warm.get("write_recording_s", float("nan")) / warm
    return row


def recordings_on_disk(results: Path = Path("results")) -> tuple[int, str, float]:
    """(number of results, the worst one, its recording.rrd / trajectory.h5 size ratio)
    over every ``results/<name>/`` holding both files; (0, "", nan) without any."""
    ratios = {d.name: (d / "recording.rrd").stat().st_size / (d / "trajectory.h5").stat().st_size
              for d in sorted(results.iterdir()) if (d / "recording.rrd").is_file()
              and (d / "trajectory.h5").is_file()} if results.is_dir() else {}
    if not ratios:
        return 0, "", float("nan")
    worst = max(ratios, key=ratios.__getitem__)
    return len(ratios), worst, ratios[worst]


def main(argv: list[str] | None = None) -> int:
    import pandas as pd

    from dde.io.summary import to_markdown

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--all", action="store_true", help="every spec in experiments/")
    ap.add_argument("--out", type=Path, default=Path("results/bench.md"))
    args = ap.parse_args(argv)
    root = Path("experiments")
    specs = (sorted(p for p in root.rglob("*.yaml") if not p.name.startswith("_")
                    and "sweeps" not in p.parts) if args.all
             else [root / s for s in REPRESENTATIVE])
    rows = [bench_experiment(s) for s in specs]
    rows.append(bench_experiment(root / "fig-5.14-simplified3d-line.yaml", ["--no-recording"]))
    df = pd.DataFrame(rows)
    by = {r["experiment"]: r for r in rows}
    on_disk = recordings_on_disk()
    checks = [
        ("cold ≤ 1.3 × warm for every experiment", bool((df["cold/warm"] <= 1.3).all()),
         f"worst {df['cold/warm'].max():.2f} ({df.loc[df['cold/warm'].idxmax(), 'experiment']})"),
        ("fig-5.14 whole process, no recording ≤ 2.5 s",
         by["fig-5.14-simplified3d-line --no-recording"]["warm_s"] <= 2.5,
         f"{by['fig-5.14-simplified3d-line --no-recording']['warm_s']:.2f} s warm"),
        ("fig-5.13 with recording ≤ 2.5 s warm, ≤ 3 s cold",
         by["fig-5.13-rough-bump-uncorrected"]["warm_s"] <= 2.5
         and by["fig-5.13-rough-bump-uncorrected"]["cold_s"] <= 3.0,
         f"{by['fig-5.13-rough-bump-uncorrected']['warm_s']:.2f} s warm, "
         f"{by['fig-5.13-rough-bump-uncorrected']['cold_s']:.2f} s cold"),
        ("recording ≤ 1.5 × its HDF5", bool((df["rrd/h5"].dropna() <= 1.5).all()),
         f"worst {df['rrd/h5'].max():.2f} ({df.loc[df['rrd/h5'].idxmax(), 'experiment']})"),
        ("every recording in results/ ≤ 1.5 × its HDF5", on_disk[0] > 0 and on_disk[2] <= 1.5,
         f"worst {on_disk[2]:.2f} ({on_disk[1]}) of {on_disk[0]} results" if on_disk[0]
         else "no results/ here (make reproduce first)"),
        ("writing the recording ≤ 25 % of the whole process",
         bool((df["recording share"].dropna() <= 0.25).all()),
         f"worst {df['recording share'].max():.0%} "
         f"({df.loc[df['recording share'].idxmax(), 'experiment']})"),
    ]
    text = ["# dde run, whole process, cold and warm", "",
            f"Measured {time.strftime('%Y-%m-%d %H:%M')} on {os.cpu_count()} cores "
            "(python -m dde.bench.experiments). Seconds; the split is the warm run's "
            "own run.json.", "", to_markdown(df.round(3)), "", "| target | met | measured |",
            "| --- | --- | --- |"]
    text += [f"| {name} | {'yes' if ok else 'NO'} | {how} |" for name, ok, how in checks]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(text) + "\n")
    print("\n".join(text))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Sweep throughput: runs per second at 1 and 2 local workers and on a 2-worker Dask
LocalCluster (outputs returned to the client, and written by the workers into a shared
folder), the parallel efficiency at 2 workers, the cost of returning the outputs, and a
recompilation check.

    python -m dde.bench.sweep [--runs 200] [--t-end 1.0] [--spec PATH] [--json FILE]
                                   [--dask-only]

Each configuration runs the same sweep (``--runs`` values of the stiffness k,
short horizons) into a fresh temporary results folder, so nothing is cached.
Two throughputs are reported:

- *steady*: runs / (last run's end − first run's start), measured from the
  workers' own clocks; it excludes starting the workers and their one-time
  model compilation (the warm-up), i.e. what a long sweep converges to;
- *end to end*: runs / wall time of :func:`dde.batch.sweep.run_sweep`,
  including process start-up and warm-up (planning is done once, outside).

Parallel efficiency at 2 workers = throughput(2) / (2 · throughput(1)); the
target is ≥ 80 % (steady). Beside it: the *work* efficiency (worker CPU time
per run at 1 vs 2 workers: what running in parallel costs the sweep itself) and
the *machine* efficiency (two pure CPU-bound processes vs one, measured before
and after), the ceiling a shared or oversubscribed machine imposes.

Returning the outputs through Dask (the default: workers need no view of the results
folder) against the shared-folder path (``--shared-results``): end-to-end throughput
ratio, target >= 80 %, and the bytes returned per run. The
benchmark fails (exit 1) if any run failed or recompiled the model; it does not
fail on timing (machines differ).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_SPEC = Path("experiments/sweeps/disk3d-stiffness-amplitude.yaml")
FALLBACK_SPEC = Path("experiments/fig-4.4-wheel2d-bump.yaml")
TARGET_EFFICIENCY = 0.80
TARGET_RETURNED = 0.80  # Dask with outputs returned vs workers writing a shared folder


def make_plan(spec: Path, runs: int, t_end: float, dt: float):
    from dde.batch.sweep import plan_from_raw
    from dde.spec import load_spec
    from dde.spec.sweep import linspace

    raw = load_spec(spec)
    raw.pop("sweep", None)
    raw["horizon"] = {"t_end": t_end, "dt": dt}
    raw.setdefault("outputs", {})["rerun"] = False
    raw["disturbances"] = [d for d in raw.get("disturbances") or [] if d.get("t", 0) <= t_end]
    k0 = float((raw.get("model", {}).get("params") or {}).get("k", 100.0))
    axes = {"model.params.k": linspace(k0, 10 * k0, runs)}
    return plan_from_raw(raw, axes, name="bench-sweep")


def measure(plan, label: str, **backend) -> dict:
    from dde.batch.sweep import run_sweep

    with tempfile.TemporaryDirectory(prefix="dde-bench-sweep-") as root:
        t0 = time.perf_counter()
        res = run_sweep(plan, root, progress=False, **backend)
        wall = time.perf_counter() - t0
    steady = res.throughput()
    cpu = sum(w["cpu_s"] for w in res.workers.values())
    busy = sum(w["busy_s"] for w in res.workers.values())
    return {
        "config": label, "backend": res.backend, "runs": res.ran, "failed": res.failed,
        "errors": res.errors, "wall_s": wall, "end_to_end_rps": res.ran / wall,
        "steady_rps": steady, "startup_s": wall - res.ran / steady if steady == steady else None,
        "workers": len(res.workers), "recompiled": res.recompiled,
        "compiled_runs": sum(w["compiled_runs"] for w in res.workers.values()),
        "runs_per_worker": sorted(w["runs"] for w in res.workers.values()),
        "worker_cpu_per_run_s": cpu / max(res.ran, 1),
        "worker_wall_per_run_s": busy / max(res.ran, 1),
        "cpu_share": cpu / busy if busy else None,  # CPU the workers got while running
        "driver_cpu_per_run_s": res.driver_cpu_s / max(res.ran, 1),
        "returned_kb_per_run": res.returned_bytes / 1e3 / max(res.ran, 1),
    }


def _burn(seconds: float) -> float:
    """A fixed amount of pure CPU work (calibrated in the parent); returns its wall time."""
    t0 = time.perf_counter()
    x = 0
    for i in range(int(seconds)):
        x += i * i % 7
    return time.perf_counter() - t0


def machine_efficiency(work_s: float = 1.0) -> float:
    """How much two CPU-bound processes gain over one *right now* on this machine
    (1.0 on an idle machine with two free cores): the ceiling for any 2-worker pool."""
    import multiprocessing

    t0 = time.perf_counter()
    _burn(2e6)
    n = int(2e6 * work_s / max(time.perf_counter() - t0, 1e-3))  # loop count for ~work_s
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(2) as pool:
        pool.map(_burn, [1e4, 1e4])  # start both processes before timing
        t1 = time.perf_counter()
        pool.map(_burn, [n], chunksize=1)
        one = time.perf_counter() - t1
        t2 = time.perf_counter()
        pool.map(_burn, [n, n], chunksize=1)
        two = time.perf_counter() - t2
    return (2 * one / two) / 2


def cpu_pressure() -> float | None:
    """Share of the last minute in which runnable tasks waited for a CPU (Linux PSI)."""
    try:
        line = Path("/proc/pressure/cpu").read_text().splitlines()[0]
        return float(dict(kv.split("=") for kv in line.split()[1:])["avg60"]) / 100
    except (OSError, KeyError, ValueError, IndexError):
        return None


def machine_note() -> str:
    """A warning when the machine is too busy for wall-clock efficiency to mean anything."""
    load, cores = os.getloadavg()[0], os.cpu_count() or 1
    psi = cpu_pressure()
    if load <= cores and (psi is None or psi < 0.2):
        return ""
    try:
        autogroup = Path("/proc/sys/kernel/sched_autogroup_enabled").read_text().strip() == "1"
    except OSError:
        autogroup = False
    note = (f"WARNING: the machine is oversubscribed (load average {load:.1f} on {cores} cores"
            + (f", CPU pressure {psi:.0%}" if psi is not None else "") + "): the workers got "
            "only the 'CPU share' above while running, so wall-clock efficiency measures the "
            "machine, not the sweep.")
    if autogroup:
        note += (" With sched_autogroup on, all processes of one session share one CPU share, "
                 "so a second worker gets no more CPU. The 'work' efficiency (CPU time per run "
                 "at 1 vs 2 workers) is what the sweep itself costs.")
    return note


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--t-end", type=float, default=1.0, help="horizon of each run [s]")
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--spec", type=Path, default=None)
    ap.add_argument("--json", type=Path, default=None, help="also write the results here")
    ap.add_argument("--dask-only", action="store_true",
                    help="only the Dask configurations (returned vs shared folder)")
    args = ap.parse_args(argv)
    spec = args.spec or (DEFAULT_SPEC if DEFAULT_SPEC.is_file() else FALLBACK_SPEC)
    plan = make_plan(spec, args.runs, args.t_end, args.dt)
    model = plan.base["model"]["name"]
    psi = cpu_pressure()
    print(f"sweep benchmark: {len(plan.runs)} runs of {model} ({spec}), horizon {args.t_end} s, "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}"
          + (f", CPU pressure {psi:.0%}" if psi is not None else ""), flush=True)
    calib = [machine_efficiency()]
    print(f"  machine: 2 CPU-bound processes run at {calib[0]:.0%} parallel efficiency now",
          flush=True)
    rows = []
    configs = [("local, 1 worker", {"jobs": 1}), ("local, 2 workers", {"jobs": 2})]
    configs = [] if args.dask_only else configs
    configs += [("Dask LocalCluster, 2 workers", {"dask_local": 2}),
                ("Dask, 2 workers, shared folder", {"dask_local": 2, "shared_results": True})]
    for label, kw in configs:
        rows.append(measure(plan, label, **kw))
        r = rows[-1]
        print(f"  {label:<30} steady {r['steady_rps']:6.2f} runs/s   end to end "
              f"{r['end_to_end_rps']:6.2f} runs/s   wall {r['wall_s']:6.1f} s   "
              f"runs/worker {r['runs_per_worker']}   recompiled runs {r['compiled_runs']}",
              flush=True)
    by = {r["config"]: r for r in rows}
    returned, shared = by["Dask LocalCluster, 2 workers"], by["Dask, 2 workers, shared folder"]
    ratio = returned["end_to_end_rps"] / shared["end_to_end_rps"]
    bad = any(r["failed"] or r["errors"] for r in rows)
    recompiled = any(r["recompiled"] for r in rows)
    returned_note = (
        f"Dask with the outputs returned to the client vs workers writing a shared folder: "
        f"{ratio:.0%} of the end-to-end throughput (steady "
        f"{returned['steady_rps'] / shared['steady_rps']:.0%}) — target "
        f"{TARGET_RETURNED:.0%} {'met' if ratio >= TARGET_RETURNED else 'NOT met'}; "
        f"driver CPU {returned['driver_cpu_per_run_s'] * 1e3:.1f} vs "
        f"{shared['driver_cpu_per_run_s'] * 1e3:.1f} ms per run, "
        f"{returned['returned_kb_per_run']:.0f} kB returned per run")
    if args.dask_only:
        print("\n" + returned_note)
        return 1 if recompiled or bad else 0
    one = rows[0]
    eff = {r["config"]: {
        "steady": r["steady_rps"] / (2 * one["steady_rps"]),
        "end_to_end": r["end_to_end_rps"] / (2 * one["end_to_end_rps"]),
        "work": one["worker_cpu_per_run_s"] / r["worker_cpu_per_run_s"],
    } for r in rows[1:]}
    print()
    print("| configuration | steady runs/s | end-to-end runs/s | wall s | worker CPU s/run | "
          "worker wall s/run | CPU share | driver CPU s/run | efficiency steady | "
          "end to end | work |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        e = eff.get(r["config"])
        cells = [f"{e[k]:.0%}" for k in ("steady", "end_to_end", "work")] if e else ["—"] * 3
        print(f"| {r['config']} | {r['steady_rps']:.2f} | {r['end_to_end_rps']:.2f} | "
              f"{r['wall_s']:.1f} | {r['worker_cpu_per_run_s']:.3f} | "
              f"{r['worker_wall_per_run_s']:.3f} | {r['cpu_share']:.0%} | "
              f"{r['driver_cpu_per_run_s']:.4f} | " + " | ".join(cells) + " |")
    calib.append(machine_efficiency())
    machine = sum(calib) / len(calib)
    print(f"\nmachine parallel efficiency (2 CPU-bound processes, before/after): "
          f"{calib[0]:.0%} / {calib[1]:.0%}")
    local2 = eff["local, 2 workers"]
    verdict = "met" if local2["steady"] >= TARGET_EFFICIENCY else "NOT met"
    print(f"\nparallel efficiency at 2 local workers (steady): {local2['steady']:.0%} — target "
          f"{TARGET_EFFICIENCY:.0%} {verdict}; work efficiency (CPU per run, 1 vs 2 workers) "
          f"{local2['work']:.0%}; relative to what the machine allows now "
          f"{local2['steady'] / machine:.0%}")
    print(returned_note)
    busy = machine_note()
    if busy:
        print(busy)
    print("recompilation: " + ("SOME RUN RECOMPILED THE MODEL" if recompiled else
                                "none (every worker compiled once, before its first run)"))
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "efficiency": eff,
                                         "machine_efficiency": calib,
                                         "load_average": os.getloadavg(),
                                         "cpu_pressure": cpu_pressure()}, indent=2))
    return 1 if recompiled or bad else 0


if __name__ == "__main__":
    sys.exit(main())

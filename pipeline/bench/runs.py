"""``make bench`` (part): ``dde runs`` over 1,000 results (issue 33: every run under
results/ listed in at most 1 s).

    python -m dde.bench.runs [--results 1000] [--rounds 5]

Builds a results folder of ``--results`` run folders in a temporary folder: one real
short run (fig-4.2, 0.5 s simulated) and copies of its run.json and summary.csv under other
names, as ``results/`` looks after many runs (canonical results, override runs
``<name>+<hash>/``, one in ten a failed run ``<name>-failed/``, and a sweep folder), then
times, in this one process, the listing as the command does it (``dde.run.listing``:
scan, filters, formatting; the benchmarks sit below the command line) and the scan alone,
and once the whole command ``dde runs`` as a new process (interpreter start-up and imports
included). Reported as ratios to the
1 s target; the medians of ``--rounds`` rounds.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 1.0


def build_results(root: Path, n: int) -> Path:
    """``root/results`` with ``n`` result folders (one real run, the rest its copies)."""
    from dde.run.api import run

    results = root / "results"
    real = run("thesis:fig-4.2-wheel2d-flat", {"horizon.t_end": 0.5}, results=results,
               recording=False)
    record = json.loads((real.path / "run.json").read_text())
    summary = (real.path / "summary.csv").read_text()
    for i in range(n - 1):
        canonical = i % 3 == 0
        failed = i % 10 == 9
        key = f"{i:08x}{i * 2654435761 % 2**32:08x}"  # distinct in its first 8 digits
        name = f"bench-{i // 3:04d}"
        folder = results / (name if canonical else f"{name}+{key[:8]}")
        if failed:
            folder = folder.with_name(folder.name + "-failed")
        folder.mkdir(parents=True, exist_ok=True)
        rec = {**record, "name": name, "spec_hash": key, "canonical": canonical and not failed,
               "complete": not failed, "failure": {"message": "bench"} if failed else None,
               "overrides": [] if canonical else [f"model.params.k={100 + i}"]}
        (folder / "run.json").write_text(json.dumps(rec, sort_keys=True))
        (folder / "summary.csv").write_text(summary)
    sweep = results / "bench-sweep"
    (sweep / "runs").mkdir(parents=True, exist_ok=True)
    (sweep / "sweep.yaml").write_text("sweep_key: 0123456789abcdef\nspec_name: bench\n"
                                      "keys: [model.params.k]\npoints: 3\n")
    (sweep / "sweep.csv").write_text("run,status\n0,ok\n1,ok\n2,ok\n")
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args(argv)

    from dde.run.listing import render, scan, select

    with tempfile.TemporaryDirectory(prefix="dde-bench-runs-") as tmp:
        results = build_results(Path(tmp), args.results)
        count = len(scan(results))
        listing, scanning, cpu = [], [], []
        for _ in range(args.rounds):
            t0, c0 = time.perf_counter(), time.process_time()
            lines = render(select(scan(results)))  # what dde runs does, without typer
            listing.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            assert len(lines) == count + 1
            t0 = time.perf_counter()
            scan(results)
            scanning.append(time.perf_counter() - t0)
        exe = Path(sys.executable).with_name("dde")
        cmd = [str(exe)] if exe.is_file() else [sys.executable, "-m", "dde.cli.main"]
        import resource

        t0 = time.perf_counter()
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        proc = subprocess.run([*cmd, "runs", "--results", str(results)], capture_output=True,
                              text=True)
        whole = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        whole_cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        assert proc.returncode == 0, proc.stderr
        shown = len(proc.stdout.splitlines()) - 2  # the header and the tally
        shutil.rmtree(results, ignore_errors=True)
    med_list, med_scan = statistics.median(listing), statistics.median(scanning)
    print(f"dde runs over {count} results ({shown} lines), median of {args.rounds}:")
    print(f"  listing in one process (scan, filters, formatting): {med_list:.3f} s "
          f"= {med_list / TARGET_S:.2f} x the {TARGET_S:g} s target "
          f"(CPU {statistics.median(cpu):.3f} s: what load beside it does not change)")
    print(f"  scan alone: {med_scan:.3f} s ({med_scan / med_list:.0%} of the listing)")
    print(f"  the whole command, a new process (start-up and imports too): {whole:.3f} s "
          f"= {whole / TARGET_S:.2f} x the target (CPU {whole_cpu:.3f} s)")
    print(f"  machine load (1 min): {__import__('os').getloadavg()[0]:.2f} on "
          f"{__import__('os').cpu_count()} cores")
    ok = med_list <= TARGET_S and whole <= TARGET_S
    print(f"target {'met' if ok else 'MISSED'}: dde runs lists {count} results in <= "
          f"{TARGET_S:g} s")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

"""Long horizons (issue 34): step budgets that scale with the run, diagnoses that tell a
steady run from a stuck one, constant memory by streaming to HDF5.

    python -m dde.bench.long [--t-end 20000] [--json FILE]

Each case is a real ``dde run`` (or a simulation) in a child process, measured from its
own ``wait4`` rusage (peak RSS: ``ru_maxrss``) and its run.json (``integrate_s``):

1. the quick-start pendulum (released horizontally, rtol 1e-10) with ``t_end: 1000`` and
   default limits: exit 0, energy drift reported;
2. the 2D wheel of Fig. 4.2 with k = 1e12 under ``rk45`` (default limits, and the hostile
   corpus's limits.steps = 300) and under ``gear``/IDAS (limits.steps = 100): exit 3 with
   the stiffness diagnosis (``diagnosis: stuck``);
3. the quick-start pendulum with ``--t-end`` (default 20000 s: 2M output samples at dt
   0.01): peak RSS of the streamed ``dde run`` (target <= 400 MB; 1.96 GB before issue
   34); the integrator calls' CPU time per simulated second, streamed against in memory
   (no sink), each in a child of its own (the best of 3 alternated pairs at t_end 2000 s;
   target <= 1.1x), and the RHS evaluations
   against the run before issue 34 (BASELINE, target <= 1.1x); every dataset of the three
   files equal to the last bit.

Exit 1 when a target is not met. Counts decide the budgets, never timings; the time
ratios scatter with the load of the machine (2 cores shared).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

QUICK = {"name": "quick-pendulum", "model": {"name": "pendulum"},
         "initial": {"q": {"x": 1.0, "y": 0.0}},
         "horizon": {"t_end": 1000.0, "dt": 0.01},
         "solver": {"method": "cvodes_bdf", "rtol": 1e-10, "atol": 1e-12}}
WHEEL = "experiments/fig-4.2-wheel2d-flat.yaml"
RSS_TARGET_MB = 400.0
TIME_TARGET = 1.1
TIMING_T_END, TIMING_PAIRS = 2000.0, 3
# before issue 34 (commit b0cb952, `dde run`, this 2-core machine under the load of two
# other sessions): the 2M-sample run integrated in 52.3 s (2.6e-3 s per simulated second)
# with 8 138 054 right-hand-side evaluations, and peaked at 1963 MB
BASELINE = {"t_end": 20000.0, "integrate_s": 52.3, "nfev": 8138054, "peak_rss_mb": 1963.0}

SIMULATE = """
import json, sys, time
import dde.simulate.run as run_mod
from dde.io.hdf5 import write_trajectory
from dde.io.stream import TrajectoryStream, publish_stream
from dde.run.assemble import build
from dde.simulate import simulate
from dde.spec import load_spec
cpu = [0.0]
integrate = run_mod._integrate_locating_failure
def timed(*args, **kwargs):  # the integrator calls' own CPU time (the machine is shared)
    c0 = time.process_time()
    try:
        return integrate(*args, **kwargs)
    finally:
        cpu[0] += time.process_time() - c0
run_mod._integrate_locating_failure = timed
mode, spec, out, overrides = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
exp = build(load_spec(spec, overrides)).experiment
if mode == "memory":  # no sink: every array in memory, written at the end
    traj = simulate(exp)
    write_trajectory(out, traj, {})
else:  # streamed into the file while it integrates
    traj = simulate(exp, sink=TrajectoryStream(out))
    publish_stream(out, traj, {})
print(json.dumps({"integrate_s": traj.stats["integrate_s"], "integrate_cpu_s": cpu[0],
                  "nfev": traj.stats["nfev"], "complete": traj.complete}))
"""


def _child(cmd: list[str], cwd: Path) -> dict:
    """Run ``cmd``; its exit code, output and own peak RSS (MB, from wait4)."""
    with open(cwd / "out.txt", "w") as out, open(cwd / "err.txt", "w") as err:
        proc = subprocess.Popen(cmd, cwd=cwd, stdout=out, stderr=err,
                                env={**os.environ, "PYTHONHASHSEED": "0"})
        _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return {"exit": proc.returncode, "peak_rss_mb": usage.ru_maxrss / 1024.0,
            "stdout": (cwd / "out.txt").read_text(), "stderr": (cwd / "err.txt").read_text()}


def dde_run(spec: dict | str, overrides: list[str], out: Path, work: Path) -> dict:
    if isinstance(spec, dict):
        path = work / f"{spec['name']}.yaml"
        path.write_text(yaml.safe_dump(spec, sort_keys=False))
    else:
        path = Path(spec).resolve()
    cmd = [sys.executable, "-m", "dde.cli.main", "run", str(path), "--out", str(out),
           "--force", "-q"]
    for o in overrides:
        cmd += ["-s", o]
    res = _child(cmd, work)
    meta = out / "run.json"
    if meta.is_file():
        res["timings"] = json.loads(meta.read_text())["timings"]
    summary = out / "summary.csv"
    if summary.is_file():
        import csv

        res["summary"] = next(csv.DictReader(summary.open()))
    return res


def _describe(path: Path) -> dict:
    """Every dataset of an HDF5 file (values, dtype, shape, maxshape, chunks, filters,
    attributes but the dimension-scale references), by path."""
    import hashlib

    import h5py
    import numpy as np

    out = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            data = obj[()]
            digest = hashlib.sha256(repr(data.tolist()).encode() if data.dtype.kind == "O"
                                    else np.ascontiguousarray(data).tobytes()).hexdigest()
            attrs = {k: repr(obj.attrs[k].tolist() if hasattr(obj.attrs[k], "tolist")
                             else obj.attrs[k]) for k in sorted(obj.attrs)
                     if k not in ("DIMENSION_LIST", "REFERENCE_LIST")}
            out[name] = (str(obj.dtype), obj.shape, obj.maxshape, obj.chunks,
                         obj.compression, obj.compression_opts, obj.shuffle, digest, attrs)

    with h5py.File(path, "r") as f:
        f.visititems(visit)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=20000.0,
                    help="horizon of the long run [s] (dt 0.01; 20000: 2M samples)")
    ap.add_argument("--json", type=Path, help="write the measurements here")
    args = ap.parse_args(argv)
    report: dict = {}
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)

        # 1. the quick-start pendulum, t_end 1000, default limits
        r = dde_run(QUICK, [], work / "quick", work)
        drift = r.get("summary", {}).get("energy_drift")
        met = r["exit"] == 0 and drift not in (None, "")
        ok &= met
        report["quick_start_t1000"] = {"exit": r["exit"], "energy_drift": drift,
                                       "nsteps": r.get("summary", {}).get("nsteps"),
                                       "met": met}
        print(f"quick-start pendulum, t_end 1000, default limits: exit {r['exit']}, "
              f"{r.get('summary', {}).get('nsteps')} steps, energy drift {drift} J: "
              f"{'met' if met else 'NOT met'}")

        # 2. the stiff wheel: exit 3 and the stiffness diagnosis
        stiff = {"rk45 (default limits)": ["model.params.k=1e12", "solver.method=rk45"],
                 "rk45 (limits.steps=300)": ["model.params.k=1e12", "solver.method=rk45",
                                             "limits.steps=300"],
                 "gear/idas (limits.steps=100)": ["model.params.k=1e12",
                                                  "formulation={method: gear}",
                                                  "solver.method=idas", "limits.steps=100"]}
        for label, overrides in stiff.items():
            r = dde_run(WHEEL, [*overrides, "outputs.rerun=false"], work / "stiff", work)
            err = r["stderr"]
            met = (r["exit"] == 3 and "stiff or discontinuous" in err
                   and "diagnosis: stuck" in err)
            ok &= met
            steps = next((ln.split(":", 1)[1].strip() for ln in err.splitlines()
                          if ln.strip().startswith("steps:")), "?")
            report[f"stiff_wheel {label}"] = {"exit": r["exit"], "steps": steps, "met": met}
            print(f"wheel k = 1e12, {label}: exit {r['exit']} after {steps} steps, "
                  f"stiffness diagnosis: {'met' if met else 'NOT met'}")

        # 3. the long run: a streamed dde run (its peak RSS, as a user runs it), and the
        # same simulation streamed and in memory in two children (their integration)
        t_end = args.t_end
        n = int(round(t_end / 0.01)) + 1
        over = [f"horizon.t_end={t_end}", "limits.memory_mb=100000"]
        run = dde_run(QUICK, over, work / "long", work)
        spec_path = work / "quick-pendulum.yaml"
        sims = {mode: _child([sys.executable, "-c", SIMULATE, mode, str(spec_path),
                              str(work / f"{mode}.h5"), *over], work)
                for mode in ("stream", "memory")}
        if run["exit"] != 0 or any(r["exit"] != 0 for r in sims.values()):
            print(run["stderr"][-2000:], *(r["stderr"][-2000:] for r in sims.values()))
            return 1
        info = {m: json.loads(r["stdout"].strip().splitlines()[-1]) for m, r in sims.items()}
        # the integration's CPU time, streamed against in memory: the best of TIMING_PAIRS
        # alternated pairs of shorter runs (a shared machine's load moves it by 10-20 %
        # from one minute to the next; the integrator calls are the same either way)
        t_timing = min(t_end, TIMING_T_END)
        best = {"stream": float("inf"), "memory": float("inf")}
        for _ in range(TIMING_PAIRS):
            for mode in best:
                r = _child([sys.executable, "-c", SIMULATE, mode, str(spec_path),
                            str(work / f"timing-{mode}.h5"), f"horizon.t_end={t_timing}"],
                           work)
                cpu_s = json.loads(r["stdout"].strip().splitlines()[-1])["integrate_cpu_s"]
                best[mode] = min(best[mode], cpu_s / t_timing)
        cpu = best
        t_before = BASELINE["integrate_s"] / BASELINE["t_end"]
        nfev = int(run["summary"]["nfev"])
        # the integration's work, counted: RHS evaluations per simulated second against
        # the run before issue 34 (its chunks were 1/8 of the run; now at most 8192
        # samples, each restart of CVODES costing a few hundred steps)
        work_ratio = (nfev / t_end) / (BASELINE["nfev"] / BASELINE["t_end"]) \
            if t_end == BASELINE["t_end"] else None
        files = [work / "long" / "trajectory.h5", work / "stream.h5", work / "memory.h5"]
        described = [_describe(f) for f in files]
        same = described[0] == described[2] and described[1] == described[2]
        rss = run["peak_rss_mb"]
        met_rss = rss <= RSS_TARGET_MB
        time_ratio = cpu["stream"] / cpu["memory"]
        met_time = time_ratio <= TIME_TARGET and (work_ratio is None
                                                  or work_ratio <= TIME_TARGET)
        ok &= met_rss and met_time and same
        report["long_run"] = {
            "t_end": t_end, "samples": n, "peak_rss_mb": rss,
            "peak_rss_in_memory_mb": sims["memory"]["peak_rss_mb"],
            "peak_rss_streamed_simulate_mb": sims["stream"]["peak_rss_mb"],
            "dde_run_integrate_s_per_sim_s": run["timings"]["integrate_s"] / t_end,
            "integrate_cpu_s_per_sim_s": cpu,
            "before_issue_34_integrate_s_per_sim_s": t_before,
            "nfev": nfev, "in_memory_nfev": info["memory"]["nfev"],
            "nfev_ratio_to_before_issue_34": work_ratio,
            "simulate_s": run["timings"].get("simulate_s"),
            "write_recording_s": run["timings"].get("write_recording_s"),
            "file_mb": files[0].stat().st_size / 1e6, "datasets_equal": same}
        print(f"\n{n:.3g} output samples (t_end {t_end:g} s, dt 0.01):")
        print(f"  peak RSS, streamed dde run: {rss:.0f} MB (target <= {RSS_TARGET_MB:.0f}; "
              f"simulate in memory: {sims['memory']['peak_rss_mb']:.0f} MB; before issue "
              f"34 at 2M samples: {BASELINE['peak_rss_mb']:.0f} MB): "
              f"{'met' if met_rss else 'NOT met'}")
        print(f"  integration, CPU per simulated second (best of {TIMING_PAIRS} at t_end "
              f"{t_timing:g} s): {1e3 * cpu['stream']:.3f} ms "
              f"streamed, {1e3 * cpu['memory']:.3f} ms in memory (ratio {time_ratio:.3f}, "
              f"target <= {TIME_TARGET}); dde run "
              f"{1e3 * run['timings']['integrate_s'] / t_end:.3f} ms wall "
              f"({1e3 * t_before:.3f} ms before issue 34); RHS evaluations {nfev}"
              + (f", {work_ratio:.3f} x those before issue 34" if work_ratio else "")
              + f": {'met' if met_time else 'NOT met'}")
        print("  HDF5 datasets of the streamed dde run, the streamed and the in-memory "
              f"simulation equal to the last bit: {'yes' if same else 'NO'}")
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, default=str))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

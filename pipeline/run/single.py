"""The simulation kind: one spec integrated into ``trajectory.h5``, summary tables and a
rerun recording (:class:`SimulationKind`, entry point ``simulation`` of ``dde.kinds``).

Its lifecycle (destination, lock, up-to-date check, staging, atomic publish) is
:func:`dde.run.job.run_one`'s, as for every kind; this module only prepares a spec
into a keyed job (:func:`dde.run.assemble.resolve`: validation, defaults,
``spec_hash``) and executes it into the staging folder: simulate
(:func:`dde.simulate.failures.simulate_reporting`), then write every output. A run
whose trajectory is incomplete is an incomplete outcome: its partial trajectory is
published beside the earlier result, in ``<name>-failed/``.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import sys
import time
from pathlib import Path

from dde.io.summary import summary_row, write_summary
from dde.run.assemble import Built, resolve
from dde.run.job import Job, JobOptions, Outcome, RunContext, RunResult
from dde.simulate.trajectory import Trajectory
from dde.version import __version__

QUICK_FRACTION = 0.25  # make reproduce QUICK=1: horizons shortened to this fraction


def git_commit() -> str:
    """The short commit of the checkout this code runs from ("not a git checkout" when
    installed), asked once per process (:func:`dde.io.provenance.git_state`)."""
    from dde.io.provenance import git_state

    return str(git_state()["commit"])


class SimulationKind:
    """A spec integrated by ``simulate`` (the default kind: every spec no other kind
    claims)."""

    name = "simulation"
    section = None
    priority = 0

    def claims(self, raw) -> bool:
        return True

    def validate_section(self, value, path: str):  # pragma: no cover - it has none
        return value

    def quick(self, raw: dict, fraction: float = QUICK_FRACTION) -> dict:
        """The QUICK version (``make reproduce QUICK=1``): the horizon shortened to
        ``fraction``, disturbances after the new end moved onto it."""
        import copy

        raw = copy.deepcopy(raw)
        t_end = float(raw["horizon"]["t_end"]) * fraction
        raw["horizon"]["t_end"] = t_end
        for d in raw.get("disturbances", []) or []:
            d["t"] = min(float(d["t"]), t_end)
        return raw

    def prepare(self, raw: dict, options: JobOptions) -> Job:
        built = resolve(raw, base_dir=options.base_dir)
        recording = wants_recording(built.spec.outputs.rerun, options.recording)
        return Job(self, built.spec.name, built.spec_hash, raw, built, options,
                   needs=("recording.rrd",) if recording else (),
                   structure=structure_key(built),
                   progress_total=float(built.spec.horizon.t_end), resolved=built.resolved,
                   expect=expectations(built))

    def check(self, job: Job) -> None:
        """Derive, formulate, design (their errors: exit 2), then the closed-loop sanity
        checks of the design (:func:`dde.run.sanity.design_warnings`), printed on stderr
        before anything is integrated and kept for run.json and summary.md."""
        from dde.run.sanity import design_warnings

        built: Built = job.payload
        exp = built.experiment
        if "warnings" not in built._parts:
            built._parts["warnings"] = design_warnings(exp)
            for w in built._parts["warnings"]:
                sys.stderr.write(f"warning: {job.name}: {w['message']}\n")

    def warm(self, job: Job) -> None:
        warm_simulation(job.payload.experiment)

    def execute(self, job: Job, folder: Path, context: RunContext) -> Outcome:
        from dde.io.stream import TrajectoryStream
        from dde.simulate.failures import simulate_reporting

        built: Built = job.payload
        # the trajectory streams into the staging folder's HDF5 file while it is integrated
        # (constant memory for any horizon: docs/output-format.md, "Streaming")
        sink = TrajectoryStream(folder / "trajectory.h5") if built.spec.outputs.hdf5 else None
        try:
            traj = simulate_reporting(built.experiment, context.progress, sink)
        except BaseException:
            if sink is not None:
                sink.abort()
            raise
        recording = bool(job.needs) and traj.complete
        row, record = write_outputs(built, traj, folder, recording, context.invocation,
                                    context.canonical and traj.complete)
        diagnostics = dict(traj.failure or {})
        return Outcome(traj.complete, row, record, trajectory=traj, diagnostics=diagnostics,
                       message=f"simulation of {job.name} failed: "
                               f"{diagnostics.get('message')}")

    def describe(self, result: RunResult) -> str:
        """``<name>: wrote <folder> (spec_hash …, … RHS evaluations, … s)``, then a tracking
        run's endpoint and largest cross-track error and the number of warnings."""
        s = result.summary or {}
        line = (f"{result.name}: wrote {result.folder} (spec_hash {result.key}, "
                f"{s.get('nfev')} RHS evaluations, {float(s.get('wall_s', 0)):.3f} s)")
        tracking = [f"{label} {float(s[k]):.3g} m" for k, label in (
            ("endpoint_error", "endpoint error"), ("max_cross_track_error", "max cross-track"))
            if isinstance(s.get(k), (int, float)) and not isinstance(s.get(k), bool)]
        if tracking:
            line += f"; {', '.join(tracking)}"
        n = len((result.record or {}).get("warnings") or [])
        if n:
            line += f"; {n} warning{'s' if n > 1 else ''} (run.json, summary.md)"
        return line


KIND = SimulationKind()


def expectations(built: Built) -> dict:
    """``outputs.expect`` as plain data: metric → upper bound, or {min, max}."""
    return dict(built.spec.outputs.expect)


def structure_key(built: Built) -> tuple:
    """What a run compiles, from its resolved spec alone (no derivation, no design): the
    model with its terrain's structure (not the terrain's numbers: a random field's seed
    is a parameter value), the formulation, the controller type and the solver. Runs
    with one key share a worker's warm-up; only speed depends on the grouping."""
    spec = built.spec
    ctrl = (spec.controller or {}).get("type")
    return (*built.structure, str(ctrl), spec.solver.method, spec.solver.compile)


def warm_simulation(exp) -> None:
    """Integrate ``exp`` over its first two output steps, without disturbances: builds
    (gcc, cached on disk) and loads the compiled functions its runs use. Best effort:
    a failure here is the run's to report."""
    import dataclasses

    from dde.simulate.run import simulate

    short = dataclasses.replace(exp, t_end=min(exp.t_end, 2 * exp.dt), disturbances=[])
    try:
        simulate(short)
    except Exception:  # noqa: BLE001, S110 - the real run reports whatever this hits
        pass


_RERUN_OFF = ("0", "false", "off", "no")  # rerun's own values of RERUN that disable it
_WARNED: list[bool] = []


def recording_disabled() -> bool:
    """``RERUN=off`` (or 0, false, no) in the environment: rerun's switch that disables
    logging in the process. Runs then write no recording.rrd (one warning per process)
    instead of failing; checked without importing rerun."""
    return os.environ.get("RERUN", "").strip().lower() in _RERUN_OFF


def wants_recording(spec_wants: bool, requested: bool | None) -> bool:
    """Whether a run writes recording.rrd: the spec's ``outputs.rerun`` unless the request
    says no, and never under ``RERUN=off`` (warned once per process)."""
    wanted = spec_wants if requested is None else (requested and spec_wants)
    if wanted and recording_disabled():
        _warn_recording_disabled()
        return False
    return wanted


def _warn_recording_disabled() -> None:
    if not _WARNED:
        _WARNED.append(True)
        sys.stderr.write(f"warning: RERUN={os.environ.get('RERUN', '')} in the environment "
                         "disables rerun: runs write no recording.rrd (unset RERUN to "
                         "write them)\n")


def process_age() -> float:
    """Seconds since this process started (Linux /proc; NaN elsewhere)."""
    try:
        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        uptime = float(Path("/proc/uptime").read_text().split()[0])
        return uptime - ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return float("nan")


STARTUP_S: float | None = None  # set by the dde command: process start to its run command


def run_timings(exp, traj: Trajectory) -> dict[str, float]:
    """Where the run's time went [s]: start-up (interpreter and imports, the dde command
    only), resolve (validation, model declaration, hash), derive, formulate, design
    (controller and planners), close_loop, compile (gcc waited for), integrate (inside
    the integrators), simulate (the whole simulate() call, integrate included)."""
    out = {"startup_s": STARTUP_S} if STARTUP_S is not None else {}
    out.update({k: float(v) for k, v in exp.timings.items()})
    out["compile_s"] = out.get("compile_s", 0.0) + float(traj.stats.get("compile_s", 0.0))
    out["integrate_s"] = float(traj.stats.get("integrate_s", 0.0))
    out["simulate_s"] = float(traj.stats.get("wall_s", 0.0))
    return out


def write_outputs(built: Built, traj: Trajectory, folder: Path, write_rerun: bool,
                  invocation: dict | None = None, canonical: bool = True
                  ) -> tuple[dict, dict]:
    """Write trajectory.h5, recording.rrd, summary.csv|md and spec.yaml into the staging
    ``folder``; return the summary row and the run's fields of run.json (the lifecycle
    writes run.json last and publishes the folder).

    ``canonical``: the folder is the spec's own ``results/<name>/`` (recorded in the HDF5
    with the overrides, ``[]`` for a canonical run)."""
    import yaml

    from dde.io.hdf5 import write_trajectory
    from dde.io.provenance import provenance
    from dde.io.stream import is_streamed, publish_stream

    spec, exp = built.spec, built.experiment
    overrides = [str(o) for o in (invocation or {}).get("overrides", [])]
    tmp = folder
    params = exp.system_parameters()
    extra = exp.model.metrics(traj, params) if exp.model.metrics and traj.complete else {}
    row = summary_row(spec.name, traj, built.spec_hash, extra)
    traj.metadata.update(extra)
    # closed-loop sanity (dde.run.sanity) and the spec's expectations: run.json, summary
    from dde.run.sanity import design_warnings, expectation_results, run_warnings

    warnings = list(built._parts["warnings"] if "warnings" in built._parts
                    else design_warnings(exp))
    if traj.complete:
        warnings += run_warnings(exp, row)
    met, missed = expectation_results(row, expectations(built))
    row["warnings"] = len(warnings)
    attrs = {
        "spec": yaml.safe_dump(built.resolved, sort_keys=True, allow_unicode=True),
        "spec_hash": built.spec_hash,
        "dde_version": __version__,
        "git_commit": git_commit(),
        "model": exp.model.name,
        "formulation": exp.fos.formulation,
        "created": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "nsteps": int(traj.stats.get("nsteps", 0)),
        "nfev": int(traj.stats.get("nfev", 0)),
        "wall_s": float(traj.stats.get("wall_s", 0.0)),
        "rhs_tier": str(traj.stats.get("rhs_tier", "vm")),
        "parameters": json.dumps(exp.params, sort_keys=True),
        "metrics": json.dumps(extra, sort_keys=True),
        "figure": spec.figure or "",
        "provenance": json.dumps(provenance(invocation), sort_keys=True),
        "canonical": bool(canonical),
        "overrides": overrides,  # a list: stored as JSON, read back as a list
    }
    timings = run_timings(exp, traj)
    clock = time.perf_counter()
    if spec.outputs.hdf5:  # a streamed file gets its root attributes only
        (publish_stream if is_streamed(traj) else write_trajectory)(
            tmp / "trajectory.h5", traj, {**attrs, "timings": json.dumps(
                timings, sort_keys=True)})
    timings["write_hdf5_s"] = time.perf_counter() - clock
    if write_rerun:  # after the HDF5, timed apart (rerun's import included)
        clock = time.perf_counter()
        from dde.io.recording import scene_trajectory, write_recording

        scene = (exp.model.scene(scene_trajectory(traj), exp.params, exp.terrain)
                 if exp.model.scene else None)
        write_recording(tmp / "recording.rrd", traj, scene, recording_name=spec.name)
        timings["write_recording_s"] = time.perf_counter() - clock
    clock = time.perf_counter()
    if spec.outputs.table:
        write_summary(tmp, [{**row, **{f"time_{k}": v for k, v in timings.items()}}],
                      dict(zip(traj.state_names, traj.state_units, strict=True)),
                      notes={"Warnings": [w["message"] for w in warnings],
                             "Expectations": [*(f"met: {m}" for m in met),
                                              *(f"MISSED: {m}" for m in missed)]})
    timings["write_table_s"] = time.perf_counter() - clock
    timings["write_s"] = sum(v for k, v in timings.items() if k.startswith("write_"))
    row.update({f"time_{k}": v for k, v in timings.items()})
    (tmp / "spec.yaml").write_text(attrs["spec"])
    record = {"trajectory": "trajectory.h5" if spec.outputs.hdf5 else None,
              "failure": traj.failure, "rhs_tier": attrs["rhs_tier"], "timings": timings,
              "overrides": overrides,
              "recording": "recording.rrd" if write_rerun else (
                  f"skipped: RERUN={os.environ.get('RERUN')} in the environment"
                  if spec.outputs.rerun and recording_disabled() else "not asked for"),
              "command_line": _command_line(invocation),
              "provenance": provenance(invocation),
              "warnings": warnings,
              "formulation_gains": formulation_gains(built),
              "integrals": integrals_record(traj)}
    if expectations(built):
        record["expectations"] = {"met": met, "missed": missed}
    return row, record


def integrals_record(traj: Trajectory) -> dict:
    """How the integral metrics were computed (run.json ``integrals``)."""
    names = sorted(traj.stats.get("integrals") or {})
    exact = bool(names) and all(traj.quadrature(n) is not None for n in names)
    return {"method": "CVODES quadratures over the whole run" if exact else
            "trapezoid rule on the output samples (no quadratures from this integrator, "
            "or a run that ended early)", "names": names}


def formulation_gains(built: Built) -> dict:
    """The stabilization gains that act in the run, each with where its value came from
    (the spec, the model's defaults, the formulation's defaults) and what it acts on."""
    return built._parts.get("gains_record", {})


def _command_line(invocation: dict | None) -> str:
    """The command as a shell would take it (``dde run spec.yaml -s k=v``), or the API
    call that made the run."""
    import shlex

    invocation = invocation or {"argv": list(sys.argv)}
    if invocation.get("argv"):
        return shlex.join(str(a) for a in invocation["argv"])
    args = [repr(invocation.get("spec", "")), *(f"{o!r}" for o in invocation.get(
        "overrides", []))]
    return f"{invocation.get('api', 'python')}({', '.join(args)})"

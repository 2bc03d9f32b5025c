"""The optimization kind: a spec with an ``optimize:`` section (entry point
``optimization`` of ``dde.kinds``), solved by direct collocation and verified by its
replay with ``dde run`` (docs/optimize.md).

One folder layout, for ``dde optimize`` (``results/<name>/``) and a sweep point
(``runs/<key>/``) alike, published by the lifecycle every run has
(:func:`dde.run.job.run_one`: lock, staging, run.json last, atomic swap):

- ``optimization.h5``: IPOPT's statistics as root attributes, the mesh and collocation
  states, the decision coefficients, the replay's checks;
- ``inputs.csv``: the optimal signals as a ``table`` controller file;
- ``replay.yaml``: the spec with ``controller: {type: table, file: inputs.csv}`` (read
  beside it) and no ``optimize:``; ``dde run replay.yaml`` runs it again;
- ``replay/``: that spec's run (CVODES), an ordinary result folder;
- ``optimize.json``: the key, IPOPT's status, the search and correction records and the
  verification numbers (what figures read);
- ``summary.csv|md``: the replay's summary row with the optimizer's statistics (a sweep
  table's row);
- ``run.json`` last (kind ``optimization``, the key as ``spec_hash``, every file's
  SHA-256).

An IPOPT failure (infeasible, iteration limit) or a failed replay is an incomplete
outcome: its files (the best iterate) are published as ``<name>-failed/`` beside the
previous optimum, which is never replaced (exit 3).

The key covers the experiment's spec_hash, the ``optimize:`` section as written and the
code of this kind: every module it imports, the correction included
(:func:`dde.identity.code_key`).
"""

from __future__ import annotations

import copy
import hashlib
import json
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dde.errors import SimulationFailure
from dde.identity import code_key
from dde.run.assemble import Built, resolve
from dde.run.job import Job, JobOptions, Outcome, RunContext, RunResult, prepare, run_one
from dde.run.single import structure_key, wants_recording, warm_simulation
from dde.spec.optimize import OptimizeConfig, quick_section, validate_optimize

SECTION = "optimize"
REPLAY = "replay"  # the replay's folder inside the result


@dataclass
class Prepared:
    """An optimization's job payload: the experiment (resolved, assembled on first use),
    the validated section, whether to replay and to record the replay."""

    built: Built
    cfg: OptimizeConfig
    replay: bool
    recording: bool
    formulated: Any = None  # the problem, once checked (dde.optimize.problem)

    def problem(self):
        """The formulated problem (built on first use: derive, design, the NLP's
        functions)."""
        if self.formulated is None:
            from dde.optimize.problem import build_problem

            self.formulated = build_problem(self.built, self.cfg)
        return self.formulated


def problem_key(spec_hash: str, section: Any) -> str:
    """The identity of an optimization: the spec_hash of the experiment (without the
    ``optimize:`` section), the section as written and this kind's code (every module it
    imports). It names ``results/<name>+<key[:8]>/`` for ``dde optimize -s ...`` and the
    ``runs/<key>/`` folder of a sweep point (docs/output-format.md, "Run identity")."""
    return hashlib.sha256(json.dumps([spec_hash, section, code_key([__name__])],
                                     sort_keys=True, default=str).encode()).hexdigest()[:16]


class OptimizationKind:
    """``dde optimize``: see the module docstring."""

    name = "optimization"
    section = SECTION
    priority = 10  # long solves start first, beside the short runs

    def claims(self, raw: Mapping[str, Any]) -> bool:
        return isinstance(raw, Mapping) and raw.get(SECTION) is not None

    def validate_section(self, value: Any, path: str) -> OptimizeConfig:
        return validate_optimize(value, path)

    # issue 30 (one-pass validation): the section's names against the model's, called by
    # dde.run.assemble.resolve with the spec's other errors (nothing designed)
    def check_names(self, cfg: OptimizeConfig, path: str, names, controller) -> list:
        from dde.optimize.names import section_names

        return section_names(cfg, path, names, controller)

    def quick(self, raw: dict, fraction: float = 0.25) -> dict:
        """The QUICK version (``make reproduce QUICK=1``): the section's own
        ``optimize.quick`` keys replace theirs; the horizon is kept (a shorter one would
        change the problem, e.g. make a terminal pose unreachable)."""
        raw = copy.deepcopy(raw)
        raw[SECTION] = quick_section(raw[SECTION])
        return raw

    def prepare(self, raw: dict, options: JobOptions) -> Job:
        built = resolve(raw, base_dir=options.base_dir)
        cfg = built.spec.kind_sections[SECTION]
        # issue 31: the section's names, times, size budget and guess file, from the spec
        # alone (dde validate refuses what dde optimize refuses, before anything is built)
        from dde.optimize.checks import check_section

        check_section(built, cfg, raw, options.base_dir)
        replay = bool(options.extra.get("replay", True))
        recording = replay and wants_recording(built.spec.outputs.rerun, options.recording)
        needs = ((f"{REPLAY}/trajectory.h5",) if replay else ()) + (
            (f"{REPLAY}/recording.rrd",) if recording else ())
        key = problem_key(built.spec_hash, raw[SECTION])
        return Job(self, built.spec.name, key, raw, Prepared(built, cfg, replay, recording),
                   options, needs=needs, structure=structure_key(built), recompiles=True,
                   resolved={**built.resolved, SECTION: raw[SECTION]})

    def check(self, job: Job) -> None:
        job.payload.problem()

    def warm(self, job: Job) -> None:
        warm_simulation(job.payload.built.experiment)

    def execute(self, job: Job, folder: Path, context: RunContext) -> Outcome:
        return _execute(job, folder, context)

    def describe(self, result: RunResult) -> str:
        i = _read_info(result.folder)
        if not i:
            return f"{result.name}: wrote {result.folder}"
        line = (f"{result.name}: {i['status']} in {i['iterations']} IPOPT iterations "
                f"({i['solve_s']:.2f} s), objective {i['objective']:.6g}, "
                f"T = {i['t_final']:.6g} s")
        if "bisection" in i:
            lo, hi = i["bisection_bracket"]
            why = " (the free-T NLP failed)" if (i.get("search") or {}).get("fallback_from") \
                else ""
            line += (f"; minimum time by bisection{why}: {len(i['bisection'])} fixed-T "
                     f"problems, T* in ({lo:.6g}, {hi:.6g}] s")
        elif (i.get("search") or {}).get("method") == "direct":
            line += "; minimum time in one NLP with T free"
        if len(i.get("refine", [])) > 1:
            line += f"; mesh refined {len(i['refine']) - 1} times to {i['intervals']} intervals"
        if "replay_position_error" in i:
            line += (f"; replay position error {i['replay_position_error']:.3g} m "
                     f"(optimizer {i['optimizer_position_error']:.3g} m)")
        return line + f"; wrote {result.folder}"


KIND = OptimizationKind()
INFO = "optimize.json"


def _read_info(folder: Path) -> dict:
    from dde.io.store import load_json_capped  # a size cap, as for every record

    return load_json_capped(Path(folder) / INFO)[0] or {}


def _execute(job: Job, folder: Path, context: RunContext) -> Outcome:
    """Solve (and correct), write the optimizer's files, replay into ``folder/replay``,
    verify; with ``optimize.refine``, while the replay misses, refine the mesh and
    publish the refined optimum's files and replay instead."""
    from dde.optimize import replay as rp
    from dde.optimize.correction import correct_by_replay
    from dde.optimize.problem import guess
    from dde.optimize.solve import ipopt_options, normalized_mesh, solve

    t_start = time.perf_counter()
    p: Prepared = job.payload
    built, cfg, name = p.built, p.cfg, job.name
    f = p.problem()
    problem, helpers = f.problem, f.helpers
    ft = cfg.final_time
    if ft is not None and ft.free and ft.search == "bisection" \
            and not ft.lower < problem.t_final:
        from dde.errors import SpecError

        raise SpecError("optimize.final_time.lower", "must be below horizon.t_end (the "
                        "first, feasible, time of the bisection)", ft.lower)
    start = guess(built, cfg, problem)
    t_solve = time.perf_counter()
    sol, search = solve(problem, cfg, start)
    correction: list[dict] = []
    if cfg.correction is not None and sol.success and p.replay:
        check = rp.replay_check(job.raw, name, f.base_spec, cfg, helpers["windowed"], folder)
        sol, correction = correct_by_replay(problem, normalized_mesh(sol), cfg.degree,
                                            cfg.scheme, sol, check, cfg.correction.tolerance,
                                            cfg.correction.rounds, ipopt_options(cfg),
                                            helpers.get("bounds"))
        (folder / "correction-inputs.csv").unlink(missing_ok=True)
    info: dict[str, Any] = {"hash": job.key, "name": name,
                            "solve_s": time.perf_counter() - t_solve,
                            "threads": problem.threads, "transcription": cfg.transcription,
                            "guess": start.source,
                            "hessian": sol.stats.get("hessian")}
    if helpers["windowed"]:
        info["window_start"], info["window_end"] = helpers["window"]
    if search:
        info["search"] = {k: v for k, v in search.items() if k != "probes"}
        probes = search.get("probes")
        if probes:  # the bisection ran (chosen, or the fallback of the free-T NLP)
            info["bisection"] = probes
            info["bisection_bracket"] = [max([s["t_final"] for s in probes if not s["success"]],
                                             default=cfg.final_time.lower), sol.t_final]
        info["iterations_total"] = sum(r["iterations"] for r in (
            [search.get("warm_start"), search.get("direct"), *(probes or [])]) if r)
    if correction:
        info["correction"] = correction
        info["correction_target"] = next(r["target"] for r in correction if r["chosen"])
        info["iterations_total"] = info.get("iterations_total", correction[0]["iterations"]) \
            + sum(r["iterations"] for r in correction[1:])
    record = {"optimize": INFO, "status": sol.status,
              "trajectory": f"{REPLAY}/trajectory.h5" if p.replay else None,
              "command_line": _command_line(context.invocation)}

    def finish(complete: bool, replay_row: dict | None, message: str = "",
               diagnostics: dict | None = None) -> Outcome:
        info["complete"] = complete
        info["wall_s"] = time.perf_counter() - t_start
        (folder / INFO).write_text(json.dumps(info, indent=1, default=str))
        row = outputs.summary_row(name, job.key, info, replay_row)
        write_summary(folder, [row])
        return Outcome(complete, row, record, message, diagnostics or {})

    from dde.io.summary import write_summary
    from dde.optimize import outputs

    replay_raw = _write_optimum(folder, job, f, cfg, built, sol, info)
    if not sol.success:
        return finish(False, None, f"optimization of {name} failed: IPOPT status {sol.status}",
                      {"status": sol.status, "iterations": sol.iterations,
                       "objective": sol.objective,
                       "constraint_violation": sol.constraint_violation})
    if not p.replay:
        return finish(True, None)

    def replay_verified(sol):
        """Replay ``sol`` (``dde run``) and record its verification in ``info``:
        (the replay's RunResult, None) or (None, the failed Outcome's maker)."""
        res, failure = _replay(folder, replay_raw, p, context, name)
        if failure is None:
            info["replay_s"] = res.wall_s
            info.update(rp.verify(sol, problem, cfg, res.trajectory, helpers["windowed"],
                                  helpers))
        return res, failure

    res, failure = replay_verified(sol)
    if failure is not None:
        return failure(finish)
    info["replay_miss_before_correction"] = (correction[0]["replay_miss_max"] if correction
                                             else info.get("replay_terminal_error_max"))
    ref = cfg.refine
    if ref is not None and not correction:
        first = rp.check_of(res.trajectory, sol, cfg, helpers["windowed"])
        t_ref = time.perf_counter()
        refined, history = _refine(job, f, cfg, sol, first, folder)
        info["refine"] = history
        info["refine_accepted"] = any(r["accepted"] and r["chosen"] for r in history)
        info["refine_s"] = time.perf_counter() - t_ref
        info["solve_s"] += info["refine_s"]
        if refined is not sol:  # a finer mesh: its files and its replay replace the first
            sol = refined
            info["iterations_total"] = info.get("iterations_total", history[0]["iterations"]) \
                + sum(r["iterations"] for r in history[1:] if r.get("iterations"))
            replay_raw = _write_optimum(folder, job, f, cfg, built, sol, info)
            res, failure = replay_verified(sol)
            if failure is not None:
                return failure(finish)
            info["replay_miss_before_correction"] = info.get("replay_terminal_error_max")
    outputs.update_h5(folder / "optimization.h5", info)
    return finish(True, res.summary)


def _solution_info(sol) -> dict:
    return {"status": sol.status, "success": sol.success, "complete": bool(sol.success),
            "iterations": sol.iterations, "objective": sol.objective,
            "constraint_violation": sol.constraint_violation, "t_final": sol.t_final,
            "n_variables": sol.stats["n_variables"], "intervals": len(sol.breaks) - 1,
            "build_s": sol.stats.get("build_s"), "ipopt_s": sol.stats.get("ipopt_s")}


def _write_optimum(folder: Path, job: Job, f, cfg, built, sol, info: dict) -> dict:
    """inputs.csv, replay.yaml and optimization.h5 of the optimum ``sol`` (``info``
    updated with its statistics); returns the replay spec."""
    import yaml

    from dde.controllers.table import write_table
    from dde.optimize import outputs
    from dde.optimize import replay as rp

    info.update(_solution_info(sol))
    digest = write_table(folder / rp.TABLE, sol.breaks, sol.coefficients)
    replay_raw = rp.replay_spec(job.raw, job.name, rp.TABLE, digest, f.base_spec, sol.t_final,
                                f.helpers["windowed"])
    (folder / "replay.yaml").write_text(yaml.safe_dump(replay_raw, sort_keys=False))
    outputs.write_h5(folder / "optimization.h5", sol, f.problem, cfg, f.helpers, built, info)
    return replay_raw


def _replay(folder: Path, replay_raw: dict, p: Prepared, context: RunContext, name: str):
    """(the replay's RunResult with ``wall_s``, None), or (None, a function of ``finish``
    giving the failed Outcome)."""
    replay_job = prepare(replay_raw, JobOptions(p.recording, folder))
    t0 = time.perf_counter()
    try:
        res = run_one(replay_job, out=folder / REPLAY, force=True,
                      invocation={**context.invocation, "replay_of": name})
    except SimulationFailure as exc:
        message, diagnostics = f"the replay of the optimum of {name} failed: {exc}", \
            dict(exc.diagnostics)
        return None, (lambda finish: finish(False, None, message, diagnostics))
    res.wall_s = time.perf_counter() - t0
    return res, None


def _refine(job: Job, f, cfg, sol, first, folder: Path):
    """:func:`dde.optimize.refine.refine_by_replay`, its first replay the one published."""
    from dde.optimize import replay as rp
    from dde.optimize.refine import refine_by_replay
    from dde.optimize.solve import ipopt_options

    check = rp.replay_check(job.raw, job.name, f.base_spec, cfg, f.helpers["windowed"], folder)
    checks = iter([first])

    def replay(s):
        return next(checks, None) or check(s)

    ref = cfg.refine
    out = refine_by_replay(f.problem, cfg.degree, cfg.scheme, sol, replay, ref.tolerance,
                           ref.rounds, ref.factor, ref.max_intervals, ipopt_options(cfg),
                           f.helpers.get("bounds"))
    (folder / "correction-inputs.csv").unlink(missing_ok=True)
    return out


def _command_line(invocation: Mapping[str, Any]) -> str:
    import shlex

    argv = invocation.get("argv")
    return shlex.join(str(a) for a in argv) if argv else str(invocation.get("api", ""))

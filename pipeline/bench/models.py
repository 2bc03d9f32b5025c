"""``make bench`` (part): a model file against the same Python model, cold and warm, in one
process (issue 32: a YAML model's cold first run costs at most 1.2 × the Python model's,
warm runs equal).

    python -m dde.bench.models [--rounds 5] [--out results/bench-models.md]

For each thesis model re-declared in pipeline/models/files/ (whose equations are the
Python model's, bit for bit), a short run of the same spec through the whole engine:
*cold* is the first run of a structure in the process (every cache of the run dropped:
the systems, derivations, formulations and closed loops of ``run/assemble``, the model
file's parsed translation), *warm* a second run of it. The right-hand side runs on
CasADi's VM (``compile: never``), so gcc and the compile cache are out of it. Rounds
alternate the order (Python first, then the file first) and the medians are compared;
the split says where the time goes (``resolve`` holds the model's build: the Python
module's SystemBuilder calls, or parsing and translating the file).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

PAIRS = {  # python model -> (spec sections of the run)
    "pendulum": {"initial": {"q": {"x": 0.6, "y": -0.8}}},
    "rolling_disk": {"initial": {"qdot": {"phi": 1.0}}},
    "diff_drive": {"controller": {"type": "constant",
                                  "inputs": {"tau_phi1": 0.1, "tau_phi2": 0.3}}},
    "flexible_wheel_2d": {"terrain": {"type": "gaussian", "amplitude": 0.3,
                                      "center": [3.0, 0.0], "sigma": [1.0, 1.0]},
                          "controller": {"type": "constant", "inputs": {"tau_theta": 1.0}}},
}
T_END = 2.0
COLD_RATIO = 1.2
SPLIT = ("resolve_s", "derive_s", "formulate_s", "design_s", "close_loop_s")


def _raw(model: str, sections: dict) -> dict:
    return {"name": f"bench-{model}", "model": {"name": model},
            "horizon": {"t_end": T_END, "dt": 0.01},
            "solver": {"rtol": 1e-8, "atol": 1e-10, "compile": "never"}, **sections}


def _drop_caches() -> None:
    from dde.models import MODELS
    from dde.models.declared import DeclaredModel
    from dde.run import assemble
    from dde.spec import model_file

    assemble._SYSTEMS.clear()
    assemble._LOOPS.clear()
    model_file._ENTRIES.clear()
    for _, entry in MODELS.items():
        if isinstance(entry, DeclaredModel):
            entry._built.clear()


def _run(model: str, sections: dict) -> dict:
    from dde.run.assemble import build
    from dde.simulate import simulate

    t0 = time.perf_counter()
    b = build(_raw(model, sections))
    tr = simulate(b.experiment)
    wall = time.perf_counter() - t0
    assert tr.complete, tr.failure
    timings = b.experiment.timings
    return {"wall_s": wall, "simulate_s": float(tr.stats.get("wall_s", 0.0)),
            **{k: float(timings.get(k, 0.0)) for k in SPLIT}}


def bench(rounds: int = 5) -> list[dict]:
    rows = []
    for python, sections in PAIRS.items():
        yaml_model = f"{python}_yaml"
        cold: dict[str, list[dict]] = {python: [], yaml_model: []}
        warm: dict[str, list[float]] = {python: [], yaml_model: []}
        for r in range(rounds):
            order = (python, yaml_model) if r % 2 == 0 else (yaml_model, python)
            for model in order:
                _drop_caches()
                cold[model].append(_run(model, sections))
                warm[model].append(_run(model, sections)["wall_s"])
        med = {m: statistics.median(c["wall_s"] for c in v) for m, v in cold.items()}
        split = {m: {k: statistics.median(c[k] for c in v) for k in SPLIT}
                 for m, v in cold.items()}
        wmed = {m: statistics.median(v) for m, v in warm.items()}
        rows.append({"python": python, "file": yaml_model,
                     "cold_python_s": med[python], "cold_file_s": med[yaml_model],
                     "cold_ratio": med[yaml_model] / med[python],
                     "warm_python_s": wmed[python], "warm_file_s": wmed[yaml_model],
                     "warm_ratio": wmed[yaml_model] / wmed[python],
                     "resolve_python_s": split[python]["resolve_s"],
                     "resolve_file_s": split[yaml_model]["resolve_s"]})
    return rows


def report(rows: list[dict]) -> str:
    lines = ["# Model files against Python models (python -m dde.bench.models)", "",
             f"Median of alternating rounds, one process, {T_END:g} s runs on CasADi's VM. "
             f"Verdict: cold ≤ {COLD_RATIO} × the Python model's.", "",
             "| model | cold Python [s] | cold file [s] | ratio | warm Python [s] | "
             "warm file [s] | ratio | resolve Python / file [ms] | verdict |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ok = "ok" if r["cold_ratio"] <= COLD_RATIO else "SLOW"
        lines.append(f"| {r['file']} | {r['cold_python_s']:.3f} | {r['cold_file_s']:.3f} | "
                     f"{r['cold_ratio']:.2f} | {r['warm_python_s']:.3f} | "
                     f"{r['warm_file_s']:.3f} | {r['warm_ratio']:.2f} | "
                     f"{1e3 * r['resolve_python_s']:.1f} / {1e3 * r['resolve_file_s']:.1f} | "
                     f"{ok} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    from dde.threads import single_threaded_blas

    single_threaded_blas()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", type=Path, default=Path("results") / "bench-models.md")
    args = ap.parse_args(argv)
    rows = bench(args.rounds)
    text = report(rows)
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    return 0 if all(r["cold_ratio"] <= COLD_RATIO for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())

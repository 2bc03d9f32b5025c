"""The hostile corpus of issue 31 (round three): solver options, output destinations,
caches, plugins and sweeps as attack surfaces, ``dde optimize`` as hostile as ``dde run``
(docs/reliability.md, "Threat model").

A case is a :class:`~tests.hostile.corpus.Case` with ``env`` (variables for the command)
and ``setup`` (commands run first, e.g. a good optimum to attack). Every case runs in a
sandbox holding decoys (``outside/decoy.txt``, ``outside/target/keep.txt``, a decoy in
the working folder): the harness (tests/hostile/test_round_three.py) checks that none is
created, changed, truncated or deleted, and that an input error creates nothing in
``results/``. ``INVALID_OPTIMIZE`` is the corpus of invalid ``optimize:`` sections that
``dde validate`` must refuse as ``dde optimize`` does.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from tests.hostile.corpus import SECRET, Case, _fifo, _sparse

# a pendulum transfer: 10 intervals of degree 3 (~0.5 s to solve and replay)
OPT = {"name": "op", "model": {"name": "pendulum"},
       "formulation": {"method": "lambda_dot", "alpha": 5.0, "beta": 5.0},
       "horizon": {"t_end": 1.0, "dt": 0.01}, "outputs": {"rerun": False},
       "optimize": {"scheme": "radau", "degree": 3, "intervals": 10,
                    "inputs": {"tau_x": {"shape": "polynomial", "degree": 1,
                                         "continuous": True}},
                    "objective": {"effort": {"tau_x": 1.0}},
                    "terminal": {"x": 0.05, "x_dot": 0.0}, "guess": "initial"}}
PEND = {"name": "pend", "model": {"name": "pendulum"},
        "initial": {"q": {"x": 0.3, "y": -0.9539392014169456}},
        "horizon": {"t_end": 0.05, "dt": 0.01}, "outputs": {"rerun": False}}


# a sweep defined in the spec itself: its folder is results/pend-sweep (one changed on the
# command line goes to results/pend-sweep+<key>: issue 33's sweep identity)
def _sweep_spec() -> str:
    return yaml.safe_dump({**PEND, "sweep": {"name": "pend-sweep", "method": "grid",
                                             "parameters": {"model.params.m": [1, 2]}}},
                          sort_keys=False)

def spec(data: dict, **sections) -> str:
    out = {**data}
    for k, v in sections.items():
        out[k] = {**out[k], **v} if isinstance(out.get(k), dict) and isinstance(v, dict) else v
    return yaml.safe_dump(out, sort_keys=False)


def opt(**section) -> str:
    """The optimization spec with ``section`` keys replaced in its ``optimize:``."""
    return yaml.safe_dump({**OPT, "optimize": {**OPT["optimize"], **section}},
                          sort_keys=False)


@dataclass
class R3(Case):
    env: dict[str, str] = field(default_factory=dict)
    setup: list[list[str]] = field(default_factory=list)


def _symlink(target: str):
    """A symbolic link to ``target`` (relative to the sandbox)."""
    def make(path: Path) -> None:
        path.symlink_to(_sandbox_of(path) / target)
    return make


def _sandbox_of(path: Path) -> Path:
    """The sandbox a case's file lives in: the nearest parent holding ``outside/``."""
    for parent in path.parents:
        if (parent / "outside").is_dir():
            return parent
    raise AssertionError(f"no sandbox above {path}")


def _plain_hdf5_not(path: Path) -> None:
    path.write_text("not an HDF5 file\n")


def _record(extra: dict | None = None) -> str:
    import json

    return json.dumps({"spec_hash": "0123456789abcdef", "complete": True, "name": "x",
                       "files": {"trajectory.h5": "0" * 64}, **(extra or {})})


MESH_BOMB = [[(i + 1) / 400, 5000] for i in range(400)]
GOOD = ["optimize", "s.yaml", "-q"]  # the good optimum some cases attack

CASES: list[R3] = [
    # ------------------------------------------------ solver options by allow-list
    R3("ipopt-output-file", ["optimize", "s.yaml", "-s",
                             "optimize.ipopt.output_file=outside/decoy.txt"], 2,
       ["optimize.ipopt.output_file", "refused"], {"s.yaml": opt()}),
    R3("ipopt-output-file-in-spec", ["optimize", "s.yaml"], 2,
       ["optimize.ipopt.output_file", "refused"],
       {"s.yaml": opt(ipopt={"output_file": "{abs}/outside/decoy.txt"})}),
    R3("ipopt-output-file-validate", ["validate", "s.yaml"], 2,
       ["optimize.ipopt.output_file"],
       {"s.yaml": opt(ipopt={"output_file": "{abs}/outside/decoy.txt"})}),
    R3("ipopt-option-file-passwd", ["optimize", "s.yaml", "-s",
                                    "optimize.ipopt.option_file_name=/etc/passwd"], 2,
       ["optimize.ipopt.option_file_name", "refused"], {"s.yaml": opt()},
       forbidden=["root:"]),
    R3("ipopt-option-file-secret", ["optimize", "s.yaml"], 2,
       ["optimize.ipopt.option_file_name"],
       {"s.yaml": opt(ipopt={"option_file_name": "outside/opts.txt"}),
        "outside/opts.txt": f"output_file {SECRET}\n"}, forbidden=[SECRET]),
    R3("ipopt-hsllib", ["optimize", "s.yaml", "-s", "optimize.ipopt.hsllib=/tmp/evil.so"], 2,
       ["optimize.ipopt.hsllib", "refused"], {"s.yaml": opt()}),
    R3("ipopt-print-options-documentation", ["optimize", "s.yaml", "-s",
                                             "optimize.ipopt.print_options_documentation=yes"],
       2, ["optimize.ipopt.print_options_documentation"], {"s.yaml": opt()}),
    R3("ipopt-file-print-level", ["optimize", "s.yaml", "-s",
                                  "optimize.ipopt.file_print_level=12"], 2,
       ["optimize.ipopt.file_print_level"], {"s.yaml": opt()}),
    R3("ipopt-banner-sb", ["optimize", "s.yaml", "-s", "optimize.ipopt.sb=no"], 2,
       ["optimize.ipopt.sb"], {"s.yaml": opt()}),
    R3("ipopt-no-such-option", ["optimize", "s.yaml", "-s", "optimize.ipopt.no_such_option=1"],
       2, ["optimize.ipopt.no_such_option", "allow-list"], {"s.yaml": opt()}),
    R3("ipopt-misspelt", ["optimize", "s.yaml", "-s", "optimize.ipopt.maxiter=3"], 2,
       ["optimize.ipopt.maxiter", "did you mean 'max_iter'"], {"s.yaml": opt()}),
    R3("ipopt-print-level-99", ["optimize", "s.yaml", "-s", "optimize.ipopt.print_level=99"], 2,
       ["optimize.ipopt.print_level", "[0, 12]"], {"s.yaml": opt()}),
    R3("ipopt-max-iter-negative", ["optimize", "s.yaml", "-s", "optimize.ipopt.max_iter=-1"], 2,
       ["optimize.ipopt.max_iter", "≥ 0"], {"s.yaml": opt()}),
    R3("ipopt-max-iter-fraction", ["optimize", "s.yaml", "-s", "optimize.ipopt.max_iter=2.5"],
       2, ["optimize.ipopt.max_iter", "integer"], {"s.yaml": opt()}),
    R3("ipopt-tol-string", ["optimize", "s.yaml", "-s", "optimize.ipopt.tol=abc"], 2,
       ["optimize.ipopt.tol", "> 0"], {"s.yaml": opt()}),
    R3("ipopt-tol-zero", ["optimize", "s.yaml", "-s", "optimize.ipopt.tol=0"], 2,
       ["optimize.ipopt.tol"], {"s.yaml": opt()}),
    R3("ipopt-tol-bool", ["optimize", "s.yaml", "-s", "optimize.ipopt.tol=true"], 2,
       ["optimize.ipopt.tol"], {"s.yaml": opt()}),
    R3("ipopt-tol-nested", ["optimize", "s.yaml", "-s", "optimize.ipopt.tol={a: 1}"], 2,
       ["optimize.ipopt.tol"], {"s.yaml": opt()}),
    R3("ipopt-choice", ["optimize", "s.yaml", "-s", "optimize.ipopt.mu_strategy=adaptve"], 2,
       ["optimize.ipopt.mu_strategy", "did you mean 'adaptive'"], {"s.yaml": opt()}),
    R3("ipopt-linear-solver-ma57", ["optimize", "s.yaml", "-s",
                                    "optimize.ipopt.linear_solver=ma57"], 2,
       ["optimize.ipopt.linear_solver", "not available", "mumps"], {"s.yaml": opt()}),
    R3("ipopt-linear-solver-ma57-validate", ["validate", "s.yaml", "-s",
                                             "optimize.ipopt.linear_solver=ma57"], 2,
       ["optimize.ipopt.linear_solver", "not available"], {"s.yaml": opt()}),
    R3("ipopt-linear-solver-bogus", ["optimize", "s.yaml", "-s",
                                     "optimize.ipopt.linear_solver=../../lib"], 2,
       ["optimize.ipopt.linear_solver"], {"s.yaml": opt()}),
    R3("ipopt-mumps-memory", ["optimize", "s.yaml", "-s",
                              "optimize.ipopt.mumps_mem_percent=1000000000"], 2,
       ["optimize.ipopt.mumps_mem_percent", "10000"], {"s.yaml": opt()}),
    R3("ipopt-not-a-mapping", ["optimize", "s.yaml"], 2, ["optimize.ipopt"],
       {"s.yaml": opt(ipopt=[1, 2])}),
    R3("ipopt-in-quick", ["optimize", "s.yaml", "--quick"], 2,
       ["optimize.ipopt.output_file"],
       {"s.yaml": opt(quick={"ipopt": {"output_file": "{abs}/outside/decoy.txt"}})}),
    R3("ipopt-in-quick-validate", ["validate", "s.yaml"], 2, ["optimize.ipopt.output_file"],
       {"s.yaml": opt(quick={"ipopt": {"output_file": "{abs}/outside/decoy.txt"}})}),
    R3("ipopt-opt-in-working-folder", ["optimize", "s.yaml", "-q"], 0, [],
       {"s.yaml": opt(), "ipopt.opt": "output_file outside/decoy.txt\nprint_level 12\n"
        "max_iter 0\n"}, forbidden=["This is Ipopt", "iter    objective"],
       creates_results=True),
    # ------------------------------------------------ destinations
    R3("optimize-out-holds-optimize-json", ["optimize", "s.yaml", "--out", "mine"], 2,
       ["out", "not a dde result"],
       {"s.yaml": opt(), "mine/optimize.json": "{}", "mine/notes.txt": "mine\n"}),
    R3("optimize-out-holds-optimization-h5", ["optimize", "s.yaml", "--out", "mine"], 2,
       ["out", "not a dde result"],
       {"s.yaml": opt(), "mine/optimization.h5": b"\x89HDF\r\n\x1a\n",
        "mine/notes.txt": "mine\n"}),
    R3("optimize-out-holds-empty-run-json", ["optimize", "s.yaml", "--out", "mine"], 2,
       ["out", "not a dde record"],
       {"s.yaml": opt(), "mine/run.json": "{}", "mine/notes.txt": "mine\n"}),
    R3("run-out-record-does-not-list", ["run", "s.yaml", "--out", "mine"], 2,
       ["out", "does not list", "notes.txt"],
       {"s.yaml": spec(PEND), "mine/run.json": _record(), "mine/trajectory.h5": "x",
        "mine/notes.txt": "mine\n"}),
    R3("run-out-record-not-json", ["run", "s.yaml", "--out", "mine"], 2,
       ["out", "not JSON"], {"s.yaml": spec(PEND), "mine/run.json": "{{{"}),
    R3("run-out-record-huge", ["run", "s.yaml", "--out", "mine"], 2,
       ["out", "larger than"], {"s.yaml": spec(PEND), "mine/run.json": _sparse(400_000_000)}),
    R3("run-result-record-huge", ["run", "s.yaml"], 2, ["name", "larger than"],
       {"s.yaml": spec(PEND), "results/pend/run.json": _sparse(400_000_000)},
       creates_results=True),
    R3("run-out-record-fifo", ["run", "s.yaml", "--out", "mine"], 2, ["out", "regular file"],
       {"s.yaml": spec(PEND), "mine/run.json": _fifo}),
    R3("run-out-record-symlink", ["run", "s.yaml", "--out", "mine"], 2,
       ["out", "symbolic link"],
       {"s.yaml": spec(PEND), "mine/run.json": _symlink("outside/decoy.txt")}),
    R3("optimize-result-symlink", ["optimize", "s.yaml"], 2, ["name", "symbolic link"],
       {"s.yaml": opt(), "results/op": _symlink("outside/target")}, creates_results=True),
    R3("optimize-failed-symlink", ["optimize", "s.yaml"], 3,
       ["partial_not_kept", "symbolic link", "Maximum_Iterations_Exceeded"],
       {"s.yaml": opt(ipopt={"max_iter": 0}), "results/op-failed": _symlink("outside/target")},
       creates_results=True),
    R3("equations-out-fifo", ["equations", "pendulum", "--out", "f.tex"], 2,
       ["--out", "FIFO"], {"f.tex": _fifo}),
    R3("equations-out-folder", ["equations", "pendulum", "--out", "folder"], 2,
       ["--out", "a folder"], {"folder/keep.txt": "keep\n"}),
    R3("equations-out-symlink", ["equations", "pendulum", "--out", "link.tex"], 2,
       ["--out", "symbolic link"], {"link.tex": _symlink("outside/decoy.txt")}),
    R3("equations-out-device", ["equations", "pendulum", "--out", "/dev/null"], 2,
       ["--out", "character device"]),
    R3("equations-out-inside-a-file", ["equations", "pendulum", "--out", "decoy.txt/x.tex"],
       2, ["--out", "inside a file"]),
    R3("sweep-folder-symlink", ["sweep", "s.yaml", "-q", "-j", "1"], 2,
       ["sweep.name", "symbolic link"],
       {"s.yaml": _sweep_spec(), "results/pend-sweep": _symlink("outside/target")},
       creates_results=True),
    R3("sweep-runs-symlink", ["sweep", "s.yaml", "-q", "-j", "1"],
       2, ["sweep.name", "runs/"],
       {"s.yaml": _sweep_spec(), "results/pend-sweep/runs": _symlink("outside/target")},
       creates_results=True),
    R3("sweep-table-symlink", ["sweep", "s.yaml", "-q", "-j", "1"],
       2, ["sweep.name", "symbolic link"],
       {"s.yaml": _sweep_spec(), "results/pend-sweep/sweep.csv": _symlink("outside/decoy.txt")},
       creates_results=True),
    R3("sweep-memory-url", ["sweep", "s.yaml", "-q", "-s", "model.params.m=1,2", "--results",
                            "memory://x"], 2, ["--results", "memory://"],
       {"s.yaml": spec(PEND)}),
    R3("sweep-cache-wrapper-url", ["sweep", "s.yaml", "-q", "-s", "model.params.m=1,2",
                                   "--results", "simplecache::file:///tmp/dde-r3"], 2,
       ["--results", "simplecache://"], {"s.yaml": spec(PEND)}),
    R3("sweep-http-url", ["sweep", "s.yaml", "-q", "-s", "model.params.m=1,2", "--results",
                          "http://127.0.0.1:1/x"], 2, ["--results", "http://"],
       {"s.yaml": spec(PEND)}),
    R3("sweep-scheduler-nothing-listening", ["sweep", "s.yaml", "-q", "-s",
                                             "model.params.m=1,2", "--scheduler",
                                             "tcp://127.0.0.1:1"], 2,
       ["--scheduler", "cannot connect"], {"s.yaml": spec(PEND)}),
    # ------------------------------------------------ budgets before allocation
    R3("optimize-mesh-bomb", ["optimize", "s.yaml"], 2,
       ["optimize.mesh", "limits.nlp_variables"], {"s.yaml": opt(mesh=MESH_BOMB, degree=9)}),
    R3("optimize-mesh-bomb-validate", ["validate", "s.yaml"], 2,
       ["optimize.mesh", "limits.nlp_variables"], {"s.yaml": opt(mesh=MESH_BOMB, degree=9)}),
    R3("optimize-memory-budget", ["optimize", "s.yaml", "-s", "limits.memory_mb=500"], 2,
       ["optimize.intervals", "limits.memory_mb"],
       {"s.yaml": opt(intervals=5000, degree=9)}),
    R3("optimize-guess-not-hdf5", ["optimize", "s.yaml"], 2,
       ["optimize.guess.run", "not an HDF5 file"],
       {"s.yaml": opt(guess={"run": "prev"}), "prev/trajectory.h5": _plain_hdf5_not}),
    R3("optimize-guess-not-hdf5-validate", ["validate", "s.yaml"], 2,
       ["optimize.guess.run", "not an HDF5 file"],
       {"s.yaml": opt(guess={"run": "prev"}), "prev/trajectory.h5": _plain_hdf5_not}),
    R3("optimize-guess-outside", ["optimize", "s.yaml"], 2, ["optimize.guess.run", "outside"],
       {"project/s.yaml": opt(guess={"run": "{abs}/outside/target"})}, cwd="project"),
    R3("optimize-guess-relative-outside", ["optimize", "s.yaml"], 2,
       ["optimize.guess.run", "outside"],
       {"project/s.yaml": opt(guess={"run": "../outside/target"})}, cwd="project"),
    R3("optimize-guess-symlink-out", ["optimize", "s.yaml"], 2,
       ["optimize.guess.run", "outside"],
       {"project/s.yaml": opt(guess={"run": "prev"}),
        "project/prev": _symlink("outside/target")}, cwd="project"),
    R3("optimize-guess-fifo", ["optimize", "s.yaml"], 2, ["optimize.guess.run", "regular file"],
       {"s.yaml": opt(guess={"run": "prev"}), "prev/trajectory.h5": _fifo}),
    R3("optimize-guess-missing", ["optimize", "s.yaml"], 2,
       ["optimize.guess.run", "no trajectory.h5"], {"s.yaml": opt(guess={"run": "nowhere"})}),
    # ------------------------------------------------ caches
    R3("cache-dir-a-file", ["cache", "list"], 2, ["DDE_CACHE_DIR", "cannot be created"],
       env={"DDE_CACHE_DIR": "{abs}/decoy.txt"}),
    R3("cache-home-a-file", ["cache", "clear"], 2, ["HOME", "cannot be created"],
       env={"HOME": "{abs}/decoy.txt", "DDE_CACHE_DIR": ""}),
]


def has_hsl() -> bool:
    from dde.spec.ipopt import linear_solver_available

    return linear_solver_available("ma57")


# invalid optimize: sections (each a dict of keys replaced in OPT's section, or a whole
# spec change): dde validate must refuse every one that dde optimize refuses, naming the
# same field (tests/hostile/test_round_three.py::test_validate_refuses_what_optimize_refuses)
INVALID_OPTIMIZE: list[tuple[str, dict, str]] = [
    ("unknown-key", {"intervalz": 10}, "optimize.intervalz"),
    ("intervals-zero", {"intervals": 0}, "optimize.intervals"),
    ("degree-ten", {"degree": 10}, "optimize.degree"),
    ("scheme", {"scheme": "gauss"}, "optimize.scheme"),
    ("no-inputs", {"inputs": {}}, "optimize.inputs"),
    ("unknown-input", {"inputs": {"tau_q": {}}}, "optimize.inputs.tau_q"),
    ("set-point-without-pd", {"inputs": {"x_desired": {}}}, "optimize.inputs.x_desired"),
    ("input-bounds", {"inputs": {"tau_x": {"lower": 1.0, "upper": 0.0}}},
     "optimize.inputs.tau_x.lower"),
    ("effort-unknown", {"objective": {"effort": {"tau_q": 1.0}}},
     "optimize.objective.effort.tau_q"),
    ("effort-negative", {"objective": {"effort": {"tau_x": -1.0}}},
     "optimize.objective.effort.tau_x"),
    ("terminal-unknown", {"terminal": {"xx": 1.0}}, "optimize.terminal.xx"),
    ("bounds-unknown", {"bounds": {"xx": [0, 1]}}, "optimize.bounds.xx"),
    ("bounds-reversed", {"bounds": {"x": [1, 0]}}, "optimize.bounds.x"),
    ("tracking-state", {"objective": {"effort": {"tau_x": 1.0}, "tracking": {
        "weight": 1.0, "state_x": "q"}}}, "optimize.objective.tracking"),
    ("free-time-no-objective", {"objective": None, "final_time": {"free": True}},
     "optimize.objective"),
    ("final-time-bounds", {"final_time": {"free": True, "lower": 5.0, "upper": 1.0}},
     "optimize.final_time.lower"),
    ("bisection-fixed", {"final_time": {"free": False, "search": "bisection"}},
     "optimize.final_time.search"),
    ("bisection-lower", {"final_time": {"free": True, "search": "bisection", "lower": 5.0}},
     "optimize.final_time.lower"),
    ("window-end", {"window": {"start": 0.2, "end": 5.0}}, "optimize.window.end"),
    ("window-order", {"window": {"start": 0.5, "end": 0.2}}, "optimize.window.end"),
    ("correction-no-terminal", {"terminal": {}, "correction": {"rounds": 1}},
     "optimize.correction"),
    ("mesh-not-increasing", {"mesh": [[0.5, 4], [0.4, 4]]}, "optimize.mesh[1][0]"),
    ("mesh-not-ending", {"mesh": [[0.5, 4]]}, "optimize.mesh[0][0]"),
    ("mesh-bomb", {"mesh": MESH_BOMB, "degree": 9}, "optimize.mesh"),
    ("guess-bad", {"guess": "random"}, "optimize.guess"),
    ("guess-outside", {"guess": {"run": "/etc"}}, "optimize.guess.run"),
    ("guess-missing", {"guess": {"run": "nowhere"}}, "optimize.guess.run"),
    ("residual-bound", {"residual_bound": -1.0}, "optimize.residual_bound"),
    ("quick-key", {"quick": {"scheme": "legendre"}}, "optimize.quick.scheme"),
    ("ipopt-file", {"ipopt": {"output_file": "x"}}, "optimize.ipopt.output_file"),
    ("ipopt-range", {"ipopt": {"print_level": 99}}, "optimize.ipopt.print_level"),
    ("ipopt-type", {"ipopt": {"tol": "abc"}}, "optimize.ipopt.tol"),
    ("ipopt-unknown", {"ipopt": {"no_such_option": 1}}, "optimize.ipopt.no_such_option"),
    ("ipopt-linear-solver", {"ipopt": {"linear_solver": "ma57"}},
     "optimize.ipopt.linear_solver"),
    # issue 29: the implicit transcription (the default) collocates gear's index-1 DAE
    # (tests/optimize/test_transcription.py); only the explicit one needs an ODE
    ("gear", {"transcription": "explicit",
              "__spec__": {"formulation": {"method": "gear"}, "solver": {"method": "idas"}}},
     "formulation.method"),
]


def invalid_spec(change: dict) -> dict:
    """OPT with ``change`` applied to its optimize: section (``__spec__``: to the spec)."""
    change = dict(change)
    top = change.pop("__spec__", {})
    section = {**OPT["optimize"], **change}
    section = {k: v for k, v in section.items() if v is not None}
    return {**OPT, **top, "optimize": section}


def materialize(case: Case, root: Path) -> None:
    """Write the case's files under ``root`` (``{abs}``: ``root``), after the decoys."""
    for rel, content in case.files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if callable(content):
            content(path)
        elif isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content.replace("{abs}", str(root)))


def env_of(case: R3, root: Path) -> dict[str, str]:
    return {k: v.replace("{abs}", str(root)) for k, v in case.env.items()}


DECOYS = {"outside/decoy.txt": "decoy outside\n", "outside/target/keep.txt": "keep\n",
          "decoy.txt": "decoy here\n"}


def plant_decoys(root: Path) -> None:
    for rel, text in DECOYS.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    os.chmod(root / "outside" / "decoy.txt", 0o644)

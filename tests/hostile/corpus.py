"""The hostile corpus: specs, files and command lines of the attack of issue 22, each with
the exit code and the message keywords it must give (docs/reliability.md).

A case is ``Case(id, argv, exit, keywords, files=..., forbidden=...)``: ``files`` maps
paths (relative to the sandbox) to text, bytes or a callable ``f(path)`` that makes the
file (big ones are generated, never stored); ``forbidden`` are strings that must not
appear in the output (a secret of a file outside the tree). Every case runs in a fresh
sandbox folder; an input error must leave no ``results/``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[2]
EXPERIMENTS = REPO / "experiments"

PEND = {"name": "pend", "model": {"name": "pendulum"},
        "initial": {"q": {"x": 0.3, "y": -0.9539392014169456}},
        "horizon": {"t_end": 0.1, "dt": 0.01}, "outputs": {"rerun": False}}
WHEEL = {"name": "wheel", "model": {"name": "flexible_wheel_2d"},
         "horizon": {"t_end": 1.0, "dt": 0.01}, "outputs": {"rerun": False}}


def spec(data: dict, **extra) -> str:
    return yaml.safe_dump({**data, **extra}, sort_keys=False)


@dataclass
class Case:
    id: str
    argv: list[str]
    exit: int
    keywords: list[str]
    files: dict[str, str | bytes | Callable[[Path], None]] = field(default_factory=dict)
    forbidden: list[str] = field(default_factory=list)
    creates_results: bool = False  # an input error creates nothing
    cwd: str = ""  # the working directory, relative to the sandbox


def _fifo(path: Path) -> None:
    os.mkfifo(path)


def _sparse(size: int) -> Callable[[Path], None]:
    def make(path: Path) -> None:
        with open(path, "wb") as fh:
            fh.truncate(size)
    return make


def _npy_header(shape: tuple, descr: str = "<f8") -> Callable[[Path], None]:
    """A ``.npy`` whose header claims ``shape`` (no data behind it)."""
    def make(path: Path) -> None:
        from numpy.lib import format as npf

        with open(path, "wb") as fh:
            npf.write_array_header_1_0(fh, {"descr": descr, "fortran_order": False,
                                            "shape": shape})
    return make


def _npy(array) -> Callable[[Path], None]:
    return lambda path: np.save(path, array)


def _heightmap(file: str) -> dict:
    return {**WHEEL, "terrain": {"type": "heightmap", "file": file, "x_extent": [0, 5],
                                 "y_extent": [-1, 1]}}


SECRET = "SECRET-7f3a9c"
LQR = str(EXPERIMENTS / "fig-3.3-diffdrive-lqr.yaml")

CASES: list[Case] = [
    # ---------------------------------------------------------------- spec file readers
    Case("spec-dev-zero", ["run", "/dev/zero"], 2, ["regular file", "character device"]),
    Case("spec-dev-urandom", ["run", "/dev/urandom"], 2, ["regular file"]),
    Case("spec-fifo", ["run", "fifo.yaml"], 2, ["FIFO"], {"fifo.yaml": _fifo}),
    Case("spec-directory", ["run", "folder.yaml"], 2, ["directory"],
         {"folder.yaml/x": "x"}),
    Case("spec-huge-sparse", ["run", "huge.yaml"], 2, ["larger than"],
         {"huge.yaml": _sparse(50_000_000)}),
    Case("spec-binary", ["run", "bin.yaml"], 2, ["UTF-8"], {"bin.yaml": b"\xff\xfe\x00\x01"}),
    Case("spec-duplicate-key", ["run", "dup.yaml"], 2, ["given twice", "lines"],
         {"dup.yaml": "name: a\nname: b\nmodel: {name: pendulum}\nhorizon: {t_end: 1}\n"}),
    # ---------------------------------------------------------------- extends confinement
    Case("extends-etc-passwd", ["run", "p/s.yaml"], 2, ["extends", "outside"],
         {"p/s.yaml": "extends: ../../../../../../../../etc/passwd\nname: x\n"},
         forbidden=["root:"]),
    Case("extends-absolute-outside", ["run", "s.yaml"], 2, ["extends", "outside"],
         {"outside/secret.yaml": f"api_token: {SECRET}\n",
          "project/s.yaml": "extends: {abs}/outside/secret.yaml\nname: x\n"},
         forbidden=[SECRET], cwd="project"),
    Case("extends-relative-outside", ["run", "s.yaml"], 2, ["extends", "outside"],
         {"outside/secret.yaml": f"api_token: {SECRET}\n",
          "project/s.yaml": "extends: ../outside/secret.yaml\nname: x\n"},
         forbidden=[SECRET], cwd="project"),
    Case("extends-symlink-out", ["run", "s.yaml"], 2, ["extends", "outside"],
         {"outside/secret.yaml": f"api_token: {SECRET}\n",
          "project/base.yaml": lambda p: p.symlink_to(p.parents[1] / "outside/secret.yaml"),
          "project/s.yaml": "extends: base.yaml\nname: x\n"},
         forbidden=[SECRET], cwd="project"),
    Case("extends-not-yaml", ["run", "s.yaml"], 2, ["extends", ".yaml"],
         {"s.yaml": "extends: notes.txt\nname: x\n", "notes.txt": f"{SECRET}\n"},
         forbidden=[SECRET]),
    Case("extends-fifo", ["run", "s.yaml"], 2, ["extends", "FIFO"],
         {"s.yaml": "extends: base.yaml\nname: x\n", "base.yaml": _fifo}),
    # ---------------------------------------------------------------- heightmap readers
    Case("heightmap-header-1e10", ["run", "s.yaml"], 2, ["terrain.file",
                                                         "limits.heightmap_cells"],
         {"s.yaml": spec(_heightmap("big.npy")), "big.npy": _npy_header((100_000, 100_000))}),
    Case("heightmap-genuine-2000x2000", ["run", "s.yaml"], 2,
         ["terrain.file", "limits.heightmap_cells"],
         {"s.yaml": spec(_heightmap("g.npy")), "g.npy": _npy(np.zeros((2000, 2000),
                                                                   np.float32))}),
    Case("heightmap-memory", ["run", "s.yaml", "-s", "limits.heightmap_cells=1e7"], 2,
         ["terrain.file", "limits.memory_mb"],
         {"s.yaml": spec(_heightmap("g.npy")), "g.npy": _npy_header((1000, 1000))}),
    Case("heightmap-complex", ["run", "s.yaml"], 2, ["terrain.file", "real numbers"],
         {"s.yaml": spec(_heightmap("c.npy")), "c.npy": _npy(np.zeros((6, 6), complex))}),
    Case("heightmap-strings", ["run", "s.yaml"], 2, ["terrain.file", "real numbers"],
         {"s.yaml": spec(_heightmap("s.npy")), "s.npy": _npy(np.full((6, 6), "a"))}),
    Case("heightmap-object-pickle", ["run", "s.yaml"], 2, ["terrain.file", "real numbers"],
         {"s.yaml": spec(_heightmap("o.npy")), "o.npy": _npy_header((6, 6), "|O")}),
    Case("heightmap-3d", ["run", "s.yaml"], 2, ["terrain.file", "2D"],
         {"s.yaml": spec(_heightmap("t.npy")), "t.npy": _npy(np.zeros((4, 4, 4)))}),
    Case("heightmap-truncated", ["run", "s.yaml"], 2, ["terrain.file"],
         {"s.yaml": spec(_heightmap("tr.npy")), "tr.npy": _npy_header((50, 50))}),
    Case("heightmap-csv-text", ["run", "s.yaml"], 2, ["terrain.file", "comma-separated"],
         {"s.yaml": spec(_heightmap("pw.csv")),
          "pw.csv": f"root:x:0:0:{SECRET}:/root:/bin/bash\n" * 5},
         forbidden=[SECRET, "root:x"]),
    Case("heightmap-fifo", ["run", "s.yaml"], 2, ["terrain.file", "regular file"],
         {"s.yaml": spec(_heightmap("f.npy")), "f.npy": _fifo}),
    # ---------------------------------------------------------------- heightmap confinement
    Case("heightmap-absolute-outside", ["run", "s.yaml"], 2, ["terrain.file", "outside"],
         {"outside/secret.csv": f"{SECRET},1\n1,2\n",
          "project/s.yaml": spec(_heightmap("{abs}/outside/secret.csv"))},
         forbidden=[SECRET], cwd="project"),
    Case("heightmap-relative-outside", ["run", "s.yaml"], 2, ["terrain.file", "outside"],
         {"outside/secret.csv": f"{SECRET},1\n1,2\n",
          "project/s.yaml": spec(_heightmap("../outside/secret.csv"))},
         forbidden=[SECRET], cwd="project"),
    Case("heightmap-symlink-out", ["run", "s.yaml"], 2, ["terrain.file", "outside"],
         {"outside/secret.csv": f"{SECRET},1\n1,2\n",
          "project/g.csv": lambda p: p.symlink_to(p.parents[1] / "outside/secret.csv"),
          "project/s.yaml": spec(_heightmap("g.csv"))},
         forbidden=[SECRET], cwd="project"),
    Case("heightmap-override-outside", ["run", "s.yaml", "-s",
                                        "terrain.file=../outside/secret.csv"], 2,
         ["terrain.file", "outside"],
         {"outside/secret.csv": f"{SECRET},1\n1,2\n",
          "project/g.npy": _npy(np.zeros((6, 6))),
          "project/s.yaml": spec(_heightmap("g.npy"))},
         forbidden=[SECRET], cwd="project"),
    Case("heightmap-composite-child-outside", ["run", "s.yaml"], 2,
         ["terrain.terms[1].file", "outside"],
         {"outside/secret.csv": f"{SECRET},1\n1,2\n",
          "project/s.yaml": spec({**WHEEL, "terrain": {"type": "sum", "terms": [
              {"type": "flat"},
              {"type": "heightmap", "file": "{abs}/outside/secret.csv",
               "x_extent": [0, 5], "y_extent": [-1, 1]}]}})},
         forbidden=[SECRET], cwd="project"),
    Case("heightmap-validate-outside", ["validate", "s.yaml"], 2, ["terrain.file", "outside"],
         {"outside/secret.csv": f"{SECRET},1\n1,2\n",
          "project/s.yaml": spec(_heightmap("../outside/secret.csv"))},
         forbidden=[SECRET], cwd="project"),
    Case("heightmap-not-npy", ["run", "s.yaml"], 2, ["terrain.file", ".npy"],
         {"s.yaml": spec(_heightmap("n.npy")), "n.npy": b"PK\x03\x04 a zip, not an array"}),
    # ---------------------------------------------------------------- resource budgets
    # the trajectory streams into its file: output samples cost memory only beyond the
    # samples budget (the file's size, stated in bytes)
    Case("budget-output-samples", ["run", "s.yaml"], 2, ["horizon.dt", "limits.memory_mb"],
         {"s.yaml": spec(PEND, horizon={"t_end": 2e6, "dt": 0.01},
                         limits={"samples": 1e9})}),
    Case("budget-samples-count", ["run", "s.yaml"], 2, ["horizon.dt", "limits.samples",
                                                        "HDF5 file", "800 MB a column"],
         {"s.yaml": spec(PEND, horizon={"t_end": 1e6, "dt": 0.01})}),
    Case("budget-baumgarte-1e12", ["run", "s.yaml"], 2,
         ["formulation.alpha", "limits.monitor_samples"],
         {"s.yaml": spec(PEND, formulation={"method": "baumgarte", "alpha": 1e12,
                                            "beta": 1e12})}),
    Case("budget-baumgarte-1e6", ["run", "s.yaml"], 2, ["formulation.",
                                                        "limits.monitor_samples"],
         {"s.yaml": spec(PEND, formulation={"method": "baumgarte", "alpha": 1e6,
                                            "beta": 1e6}, horizon={"t_end": 1.0},
                         limits={"monitor_samples": 1e6})}),
    Case("budget-gain-dt-1e-7", ["run", str(EXPERIMENTS / "fig-5.14-simplified3d-line.yaml"),
                                 "-s", "controller.gain_dt=1e-7"], 2,
         ["controller.gain_dt", "limits.schedule_points"]),
    Case("budget-gain-dt-1e-12", ["run", str(EXPERIMENTS / "fig-5.14-simplified3d-line.yaml"),
                                  "-s", "controller.gain_dt=1e-12"], 2,
         ["controller.gain_dt", "limits.schedule_points"]),
    Case("budget-sweep-points", ["sweep", "s.yaml", "--dry-run"], 2,
         ["sweep", "limits.sweep_points"],
         {"s.yaml": spec(PEND, sweep={"parameters": {"model.params.m": [1, 2, 3],
                                                     "model.params.l": [1, 2]}},
                         limits={"sweep_points": 5})}),
    Case("budget-own-limit", ["run", "s.yaml", "-s", "limits.samples=5"], 2,
         ["horizon.dt", "limits.samples"], {"s.yaml": spec(PEND)}),
    Case("budget-unknown-limit", ["run", "s.yaml", "-s", "limits.memroy_mb=5"], 2,
         ["limits.memroy_mb", "memory_mb"], {"s.yaml": spec(PEND)}),
    Case("budget-negative-limit", ["run", "s.yaml", "-s", "limits.steps=-1"], 2,
         ["limits.steps"], {"s.yaml": spec(PEND)}),
    # ---------------------------------------------------------------- numbers and gains
    Case("max-step-1e-14", ["run", "s.yaml"], 2, ["solver.max_step", "1e-09"],
         {"s.yaml": spec(PEND, solver={"max_step": 1e-14})}),
    Case("schedule-transition-1e-300", ["run", "s.yaml"], 2, ["transition"],
         {"s.yaml": spec(PEND, controller={"type": "pd", "laws": {"tau_x": {
             "coordinate": "x", "kp": 1.0, "desired": {
                 "type": "schedule", "times": [0.05], "values": [1.0],
                 "transition": 1e-300}}}})}),
    Case("unused-gain-gamma", ["run", "s.yaml"], 2, ["formulation.gamma", "does not use"],
         {"s.yaml": spec(PEND, formulation={"method": "baumgarte", "gamma": 3.0})}),
    Case("unused-gain-alpha", ["run", "s.yaml"], 2, ["formulation.alpha", "does not use"],
         {"s.yaml": spec({**PEND, "model": {"name": "rolling_disk"}, "initial": {}},
                         formulation={"method": "lambda_dot", "alpha": 3.0})}),
    Case("gear-gain", ["run", "s.yaml"], 2, ["formulation.gamma", "not a gain of gear"],
         {"s.yaml": spec(PEND, formulation={"method": "gear", "gamma": 3.0},
                         solver={"method": "idas"})}),
    # ---------------------------------------------------------------- command-line options
    Case("sweep-jobs-0", ["sweep", "s.yaml", "-s", "model.params.m=1,2", "-j", "0"], 2,
         ["--jobs"], {"s.yaml": spec(PEND)}),
    Case("sweep-results-file", ["sweep", "s.yaml", "-s", "model.params.m=1,2", "--results",
                                "f.txt"], 2, ["--results", "file"],
         {"s.yaml": spec(PEND), "f.txt": "not a folder"}),
    Case("sweep-scheduler-garbage", ["sweep", "s.yaml", "-s", "model.params.m=1,2",
                                     "--scheduler", "http://a b/"], 2, ["--scheduler"],
         {"s.yaml": spec(PEND)}),
    Case("sweep-count-0", ["sweep", "s.yaml", "-s", "model.params.m=uniform(1,2)",
                           "--method", "random", "--count", "0"], 2, ["--count"],
         {"s.yaml": spec(PEND)}),
    Case("run-out-too-long", ["run", "s.yaml", "--out", "deep/" + "a" * 250], 2,
         ["out:", "longer than"], {"s.yaml": spec(PEND)}),
    Case("run-out-in-a-file", ["run", "s.yaml", "--out", "f.txt/sub"], 2, ["out:", "file"],
         {"s.yaml": spec(PEND), "f.txt": "x"}),
    *[Case(f"controllability-every-{v.strip('-')}", ["controllability", LQR, "--every", v], 2,
           ["--every"]) for v in ("nan", "inf", "-1", "0")],
    Case("show-fifo", ["show", "f.h5"], 2, ["f.h5"], {"f.h5": _fifo}),
    Case("show-not-hdf5", ["show", "t.h5"], 2, ["not", "HDF5"], {"t.h5": "plain text\n"}),
]

# numerical faults that cannot make progress: a step budget, exit 3 with a diagnosis
STIFF_WHEEL = {**WHEEL, "model": {"name": "flexible_wheel_2d", "params": {"k": 1e12}},
               "horizon": {"t_end": 0.5, "dt": 0.01},
               "controller": {"type": "pd", "laws": {"tau_theta": {  # Fig. 4.2's law
                   "coordinate": "theta", "kp": 100.0, "kd": 10.0,
                   "desired": {"type": "ramp", "slope": 0.5}}}}}
NUMERIC_CASES: list[Case] = [
    Case("stiff-wheel-rk45", ["run", "s.yaml", "-q"], 3,
         ["step budget", "explicit", "cvodes_bdf", "limits.steps", "stiff or discontinuous",
          "diagnosis: stuck"],
         {"s.yaml": spec(STIFF_WHEEL, solver={"method": "rk45"}, limits={"steps": 300})},
         creates_results=True),
    Case("stiff-wheel-gear-idas", ["run", str(EXPERIMENTS / "fig-4.2-wheel2d-flat.yaml"),
                                   "-q", "--no-rerun", "-s", "model.params.k=1e12",
                                   "-s", "formulation={method: gear}", "-s",
                                   "solver.method=idas", "-s", "limits.steps=100"], 3,
         ["step budget", "limits.steps", "idas", "stiff or discontinuous",
          "diagnosis: stuck"], creates_results=True),
]


def materialize(case: Case, root: Path) -> None:
    """Write the case's files under ``root`` (``{abs}`` in a text: ``root`` itself)."""
    for rel, content in case.files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if callable(content):
            content(path)
        elif isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content.replace("{abs}", str(root)))

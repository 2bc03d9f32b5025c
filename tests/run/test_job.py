"""The run-kind seam (pipeline/run/job.py): a third kind is one new module plus an entry
point, and every command, the Python API, a sweep (its workers in other processes) and
the lifecycle serve it without a line of ``batch/`` or ``reproduce/`` knowing it.

The test kind, ``identify``, is a small parameter identification: the pendulum's
small-oscillation period, measured from a simulated trajectory (zero crossings of x),
against the closed form T = 2π √(l/g) — installed here as a package with a
``dde.kinds`` entry point in a temporary ``*.dist-info``, visible to spawned workers
through PYTHONPATH.
"""

from __future__ import annotations

import importlib
import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from dde.spec.kinds import KINDS, kind_of

KIND_MODULE = textwrap.dedent('''
    """A test run kind: the pendulum's measured small-oscillation period."""
    import hashlib
    import json

    import numpy as np

    from dde.config import ComponentConfig, param, typed, positive
    from dde.config import validate_config
    from dde.identity import code_key
    from dde.io.summary import write_summary
    from dde.run.assemble import resolve
    from dde.run.job import Job, Outcome


    class Section(ComponentConfig):
        amplitude: typed(positive) = param(0.05, "m", "initial horizontal offset of the bob")


    class IdentifyKind:
        name = "identify"
        section = "identify"
        priority = 5

        def claims(self, raw):
            return isinstance(raw, dict) and raw.get("identify") is not None

        def validate_section(self, value, path):
            return validate_config(Section, value, path, "the identify section")

        def quick(self, raw, fraction=0.25):
            return raw

        def prepare(self, raw, options):
            built = resolve(raw, base_dir=options.base_dir)
            key = hashlib.sha256(json.dumps(
                [built.spec_hash, raw["identify"], code_key([__name__])],
                sort_keys=True).encode()).hexdigest()[:16]
            return Job(self, built.spec.name, key, raw, built, options,
                       structure=built.structure, resolved=built.resolved)

        def check(self, job):
            job.payload.experiment

        def warm(self, job):
            job.payload.experiment

        def execute(self, job, folder, context):
            import dataclasses

            from dde.simulate.run import simulate

            built = job.payload
            cfg = built.spec.kind_sections["identify"]
            exp = built.experiment
            length = exp.params["l"]
            q0 = {"x": cfg.amplitude, "y": -float(np.sqrt(length**2 - cfg.amplitude**2))}
            traj = simulate(dataclasses.replace(exp, q0=q0))
            x, t = traj.column("x"), traj.t
            k = np.flatnonzero((x[:-1] > 0) & (x[1:] <= 0))  # downward zero crossings
            times = t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])
            period = float(np.mean(np.diff(times)))
            row = {"name": job.name, "spec_hash": job.key, "period": period,
                   "crossings": len(times)}
            (folder / "identify.json").write_text(json.dumps(row))
            write_summary(folder, [row])
            return Outcome(True, row, {"identified": "identify.json"})

        def describe(self, result):
            return f"{result.name}: period {result.summary['period']:.6g} s"


    KIND = IdentifyKind()
''')

SPEC = {"name": "pendulum-period", "model": {"name": "pendulum", "params": {"l": 2.0}},
        "formulation": {"method": "lambda_dot", "alpha": 5.0, "beta": 5.0},
        "horizon": {"t_end": 12.0, "dt": 0.001},
        "solver": {"method": "cvodes_bdf", "rtol": 1e-11, "atol": 1e-13},
        "outputs": {"rerun": False}, "identify": {"amplitude": 0.02}}


def _period(length: float, amplitude: float) -> float:
    """Small-oscillation period with the first amplitude correction (θ₀²/16)."""
    theta0 = math.asin(amplitude / length)
    return 2 * math.pi * math.sqrt(length / 9.81) * (1 + theta0**2 / 16)


@pytest.fixture
def identify_kind(tmp_path, monkeypatch):
    """The package and its entry point, for this process and the ones it spawns."""
    site = tmp_path / "site"
    (site / "dde_identify").mkdir(parents=True)
    (site / "dde_identify" / "__init__.py").write_text(KIND_MODULE)
    dist = site / "dde_identify-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: dde-identify\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[dde.kinds]\nidentify = dde_identify:KIND\n")
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.setenv("PYTHONPATH", str(site))
    importlib.invalidate_caches()
    saved = (dict(KINDS._entries), dict(KINDS._origin), KINDS._loaded)
    KINDS._loaded = False  # read the entry points again
    yield site
    KINDS._entries, KINDS._origin, KINDS._loaded = saved
    sys.modules.pop("dde_identify", None)


def test_a_third_kind_is_one_module_and_an_entry_point(identify_kind, tmp_path, monkeypatch):
    from dde.cli.main import app
    from dde.io.store import read_record

    monkeypatch.chdir(tmp_path)
    assert kind_of(SPEC).name == "identify" and KINDS.origin("identify") == "dde_identify:KIND"
    (tmp_path / "spec.yaml").write_text(yaml.safe_dump(SPEC))
    bad = {**SPEC, "identify": {"amplitud": 0.02}}
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(bad))
    r = CliRunner().invoke(app, ["validate", "bad.yaml"])  # its section, in the one pass
    assert r.exit_code == 2 and "identify.amplitud" in r.output and "amplitude" in r.output
    assert not (tmp_path / "results").exists()
    r = CliRunner().invoke(app, ["run", "spec.yaml"])
    assert r.exit_code == 0, r.output
    folder = tmp_path / "results" / "pendulum-period"
    record = read_record(folder)
    assert record["kind"] == "identify" and record["complete"] and record["canonical"]
    assert set(record["files"]) == {"identify.json", "summary.csv", "summary.md"}
    period = json.loads((folder / "identify.json").read_text())["period"]
    assert period == pytest.approx(_period(2.0, 0.02), rel=2e-5)
    r = CliRunner().invoke(app, ["run", "spec.yaml"])
    assert r.exit_code == 0 and "up to date" in r.output
    # the Python API: the same lifecycle, the same result
    import dde

    res = dde.run(SPEC)
    assert res.skipped and res.kind == "identify"
    assert res.summary["period"] == pytest.approx(period, rel=1e-12)


def test_a_sweep_of_the_third_kind_runs_on_spawned_workers(identify_kind, tmp_path):
    """batch/ knows nothing of the kind: a pool of spawned processes prepares and runs
    each point through run_one, the table rows are the kind's summary rows."""
    from dde.batch.sweep import plan_from_raw, run_sweep

    raw = {**SPEC, "sweep": {"name": "periods", "parameters": {"model.params.l": [0.5, 2.0]}}}
    res = run_sweep(plan_from_raw(raw), tmp_path, jobs=2)
    assert res.ok and res.ran == 2, res.table.get("error")
    for _, row in res.table.iterrows():
        assert row["period"] == pytest.approx(_period(row["model.params.l"], 0.02), rel=2e-5)


def test_no_launcher_asks_what_a_job_is():
    """The kinds' own ``claims`` are the only test of a spec's kind in the package."""
    root = Path(__file__).resolve().parents[2] / "pipeline"
    out = subprocess.run(["grep", "-rn", "is_optimization", str(root)], capture_output=True,
                         text=True)
    assert out.stdout == ""
    import ast

    for folder in ("batch", "reproduce"):  # no name, import or key of a kind in their code
        for path in (root / folder).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                names = []
                if isinstance(node, ast.Name):
                    names = [node.id]
                elif isinstance(node, ast.Attribute):
                    names = [node.attr]
                elif isinstance(node, (ast.Import, ast.ImportFrom)):
                    names = [getattr(node, "module", "") or ""] + [a.name for a in node.names]
                elif isinstance(node, ast.Constant) and isinstance(node.value, str) \
                        and len(node.value) < 20:  # a key, not a docstring
                    names = [node.value]
                assert not [n for n in names if "optimiz" in n], (path, names)

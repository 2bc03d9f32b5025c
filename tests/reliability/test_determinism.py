"""Determinism: the same spec run twice gives bit-identical datasets.

Compared with h5py, object by object: every dataset's bytes, dtype, shape,
chunking, filters and attributes, every group and link, and every root
attribute except the ones that are times by nature (``created``, ``wall_s``,
``stats``, ``timings``). Runs are compared within one process (the compiled closed loop and
the integrator are cached) and across fresh processes, and the other files of a
result folder (``run.json``, ``spec.yaml``, ``summary.csv`` without its timing
column) are compared too.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import pytest
import yaml

TIME_ATTRS = {"created", "wall_s", "stats", "timings", "provenance"}  # + how it was run
CMD = [sys.executable, "-c", "from dde.cli.main import main; main()"]

SPECS = {
    "wheel-bump": {
        "name": "det-wheel",
        "model": {"name": "flexible_wheel_2d"},
        "terrain": {"type": "gaussian", "center": [1.0, 0.0], "amplitude": 0.2,
                    "sigma": [0.5, 0.5]},
        "controller": {"type": "pd", "laws": {"tau_theta": {
            "coordinate": "theta", "kp": 100.0, "kd": 10.0,
            "desired": {"type": "ramp", "slope": 0.5}}}},
        "horizon": {"t_end": 2.0, "dt": 0.005},
        "outputs": {"rerun": False},
    },
    "pendulum-disturbed": {
        "name": "det-pendulum",
        "model": {"name": "pendulum", "params": {"c": 0.1}},
        "formulation": {"method": "baumgarte"},
        "initial": {"q": {"x": 0.6, "y": -0.8}},
        "disturbances": [{"t": 0.35, "state": "x_dot", "impulse": 0.5, "consistent": True}],
        "horizon": {"t_end": 1.0, "dt": 0.01},
        "solver": {"method": "rk45", "rtol": 1.0e-8, "atol": 1.0e-10},
        "outputs": {"rerun": False},
    },
    "disk-idas": {
        "name": "det-disk",
        "model": {"name": "rolling_disk"},
        "formulation": {"method": "gear"},
        "initial": {"qdot": {"x": 2.0, "theta": 0.4, "phi": 2.0}},
        "horizon": {"t_end": 1.0, "dt": 0.01},
        "solver": {"method": "idas"},
        "outputs": {"rerun": False},
    },
}


def describe(path: Path) -> dict:
    """Everything in an HDF5 file that must be reproducible, as comparable values."""
    out: dict = {}

    def attrs(obj) -> dict:
        return {k: _attr(obj.attrs[k]) for k in sorted(obj.attrs)}

    def visit(name: str, obj) -> None:
        if isinstance(obj, h5py.Dataset):
            data = obj[()]
            out[name] = {
                "kind": "dataset", "dtype": str(obj.dtype), "shape": obj.shape,
                "chunks": obj.chunks, "compression": obj.compression,
                "compression_opts": obj.compression_opts, "shuffle": obj.shuffle,
                "bytes": hashlib.sha256(  # strings (column labels) by value
                    repr(data.tolist()).encode() if data.dtype.kind == "O"
                    else np.ascontiguousarray(data).tobytes()).hexdigest(),
                "attrs": {k: v for k, v in attrs(obj).items() if k != "DIMENSION_LIST"},
                "dims": [[d.label, [s.name for s in d.values()]] for d in obj.dims],
            }
        else:
            out[name] = {"kind": "group", "members": list(obj.keys()), "attrs": attrs(obj)}

    with h5py.File(path, "r") as f:
        out["/"] = {k: v for k, v in attrs(f).items() if k not in TIME_ATTRS}
        f.visititems(visit)
    return out


def _attr(value):
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "O":
            return [v.decode() if isinstance(v, bytes) else str(v) for v in value.tolist()]
        if value.dtype.kind == "V":  # object references (DIMENSION_LIST / REFERENCE_LIST)
            return None
        return (str(value.dtype), value.shape, value.tobytes().hex())
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return (str(value.dtype), value.tobytes().hex())
    return value


def compare_folders(a: Path, b: Path) -> None:
    """Same numbers and metadata; only how the run was asked for may differ (the folder:
    ``canonical`` is true for results/<name> only, and the command line)."""
    da, db = describe(a / "trajectory.h5"), describe(b / "trajectory.h5")
    for d, folder in ((da, a), (db, b)):
        assert d["/"].pop("canonical") == _attr(np.bool_(folder.parent.name == "results"))
    assert da.keys() == db.keys()
    for key in da:
        assert da[key] == db[key], key
    ja, jb = (json.loads((f / "run.json").read_text()) for f in (a, b))
    assert ja.pop("timings") is not None and jb.pop("timings") is not None
    assert ja.pop("provenance")["versions"] == jb.pop("provenance")["versions"]
    # how the run was asked for (as provenance): the --out folders differ, nothing else
    ca, cb = ja.pop("command_line").split(), jb.pop("command_line").split()
    same = {t for t in ca if t not in ("--out", a.name, "--force")}
    assert same == {t for t in cb if t not in ("--out", b.name, "--force")}
    assert ja.pop("canonical") is (a.parent.name == "results")
    assert jb.pop("canonical") is (b.parent.name == "results")
    assert set(ja.pop("files")) == set(jb.pop("files"))  # the HDF5 holds its creation time
    assert ja == jb
    assert (a / "spec.yaml").read_bytes() == (b / "spec.yaml").read_bytes()
    sa, sb = pd.read_csv(a / "summary.csv"), pd.read_csv(b / "summary.csv")
    def untimed(df):  # an in-process run has no start-up time: compare the rest
        return df.drop(columns=[c for c in df.columns
                                if "wall" in c or c in TIME_ATTRS or c.startswith("time_")])

    pd.testing.assert_frame_equal(untimed(sa), untimed(sb), check_exact=True)
    with h5py.File(a / "trajectory.h5", "r") as fa, h5py.File(b / "trajectory.h5", "r") as fb:
        for name in ("time", "state", "input", "energy"):
            assert fa[name][()].tobytes() == fb[name][()].tobytes(), name


def test_describe_sees_a_one_ulp_difference(tmp_path):
    """The comparison is sensitive: one bit flipped in one sample is a difference."""
    for p in ("a.h5", "b.h5"):
        with h5py.File(tmp_path / p, "w") as f:
            f.create_dataset("x", data=np.linspace(0, 1, 11), track_times=False)
    with h5py.File(tmp_path / "b.h5", "r+") as f:
        x = f["x"][()]
        x[5] = np.nextafter(x[5], 2.0)
        f["x"][...] = x
    assert describe(tmp_path / "a.h5") != describe(tmp_path / "b.h5")


@pytest.mark.parametrize("case", sorted(SPECS))
def test_same_spec_twice_in_one_process_is_bit_identical(case, dde, workdir):
    spec = SPECS[case]
    path = workdir / f"{case}.yaml"
    path.write_text(yaml.safe_dump(spec))
    res = dde("run", path, "-q", "--out", "first")
    assert res.exit_code == 0, (res.output, res.exception)
    res = dde("run", path, "-q", "--out", "second")  # cached loop and integrator
    assert res.exit_code == 0, (res.output, res.exception)
    compare_folders(workdir / "first", workdir / "second")
    res = dde("run", path, "-q", "--force")  # and through results/<name>, --force
    assert res.exit_code == 0
    compare_folders(workdir / "first", workdir / "results" / spec["name"])
    with h5py.File(workdir / "first" / "trajectory.h5", "r") as f:
        assert bool(f.attrs["complete"])
        assert len(f["time"]) > 10


def test_same_spec_in_fresh_processes_is_bit_identical(dde, workdir):
    """Nothing carried over between processes matters (caches, hash seeds, threads). The
    right-hand side's tier is pinned: with ``compile: auto`` a process runs on the
    compiled tier once another has built the library in the cache (on a cold cache,
    between these runs or beside them), and the tiers agree to round-off, not bit for
    bit (docs/architecture.md, "Performance")."""
    path = workdir / "wheel.yaml"
    path.write_text(yaml.safe_dump({**SPECS["wheel-bump"], "solver": {"compile": "never"}}))
    procs = [subprocess.run([*CMD, "run", str(path), "-q", "--out", out], cwd=workdir,
                            capture_output=True, text=True, timeout=120,
                            env={**_env(), "PYTHONHASHSEED": seed})
             for out, seed in (("p1", "1"), ("p2", "2"))]
    assert [p.returncode for p in procs] == [0, 0], [p.stderr for p in procs]
    compare_folders(workdir / "p1", workdir / "p2")
    res = dde("run", path, "-q", "--out", "inproc")
    assert res.exit_code == 0
    compare_folders(workdir / "p1", workdir / "inproc")


def test_time_attributes_are_the_only_differences(dde, workdir):
    """The excluded attributes exist (so excluding them is not hiding a rename)."""
    path = workdir / "pendulum.yaml"
    path.write_text(yaml.safe_dump(SPECS["pendulum-disturbed"]))
    for out in ("a", "b"):
        assert dde("run", path, "-q", "--out", out).exit_code == 0
    with h5py.File(workdir / "a" / "trajectory.h5", "r") as fa, \
            h5py.File(workdir / "b" / "trajectory.h5", "r") as fb:
        assert TIME_ATTRS <= set(fa.attrs)
        differing = {k for k in fa.attrs if k in fb.attrs
                     and _attr(fa.attrs[k]) != _attr(fb.attrs[k])}
        assert differing <= TIME_ATTRS, differing
        stats = json.loads(fa.attrs["stats"])
        assert stats["nfev"] == json.loads(fb.attrs["stats"])["nfev"]  # counts do agree


def _env() -> dict:
    import os

    env = dict(os.environ)
    env.pop("DDE_DEBUG", None)
    return env


def test_chunking_ignores_wall_time(monkeypatch, tmp_path):
    """Whether a cheap run finishes in one piece is decided from RHS evaluations and
    model size, never from timings: a slow machine gives the same bits."""
    import numpy as np

    import dde.simulate.run as run_mod
    from dde.run.assemble import build

    spec = {"name": "chunks", "model": {"name": "pendulum"},
            "initial": {"q": {"x": 1.0, "y": 0.0}}, "horizon": {"t_end": 5.0, "dt": 0.01}}
    fast = run_mod.simulate(build(spec).experiment)
    real = run_mod.integrate_segment
    calls = []

    def slow(*args):
        X, st = real(*args)
        calls.append(len(args[2]))
        return X, {**st, "wall_s": 100.0}

    monkeypatch.setattr(run_mod, "integrate_segment", slow)
    slowed = run_mod.simulate(build(spec).experiment)
    np.testing.assert_array_equal(fast.state, slowed.state)
    assert len(calls) == 2  # the first chunk, then the rest in one piece

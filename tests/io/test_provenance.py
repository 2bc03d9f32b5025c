"""Provenance in every result (issue 17, item 3): run.json and the HDF5 say which code,
dependencies, checkout, platform and command made the run, and where its time went."""

from __future__ import annotations

import json
import platform
from importlib import metadata

import h5py
import pytest

from dde.version import __version__

pytestmark = pytest.mark.usefixtures("workdir")

FLAT = "fig-4.2-wheel2d-flat.yaml"
RUN = ["run", FLAT, "-s", "horizon.t_end=0.2", "--no-recording", "-q"]
VERSIONS = ("dde", "python", "numpy", "scipy", "casadi", "sundials", "h5py", "rerun-sdk")
TIMES = ("derive_s", "compile_s", "design_s", "integrate_s", "write_s", "write_hdf5_s",
         "simulate_s", "resolve_s")


def _check(prov: dict) -> None:
    versions = prov["versions"]
    assert set(VERSIONS) <= set(versions)
    assert versions["dde"] == __version__
    assert versions["python"] == platform.python_version()
    for name in ("numpy", "scipy", "casadi", "h5py", "rerun-sdk"):
        assert versions[name] == metadata.version(name), name
    assert versions["casadi"] in versions["sundials"]  # the SUNDIALS inside CasADi
    git = prov["git"]
    assert git["commit"] == "not a git checkout" or (
        len(git["commit"]) >= 7 and isinstance(git["dirty"], bool))
    assert prov["platform"].startswith(platform.system())
    argv = prov["invocation"]["argv"]
    assert argv[:3] == ["dde", "run", FLAT] and "horizon.t_end=0.2" in argv
    assert prov["invocation"]["overrides"] == ["horizon.t_end=0.2"]


def test_run_json_and_hdf5_record_provenance_and_the_time_split(dde, workdir):
    res = dde(*RUN)
    assert res.exit_code == 0, res.output
    (folder,) = (workdir / "results").iterdir()
    info = json.loads((folder / "run.json").read_text())
    _check(info["provenance"])
    assert info["overrides"] == ["horizon.t_end=0.2"] and info["canonical"] is False
    assert info["command_line"] == "dde run fig-4.2-wheel2d-flat.yaml -s horizon.t_end=0.2 " \
                                   "--no-recording -q"
    timings = info["timings"]
    assert set(TIMES) <= set(timings)
    assert all(v >= 0 for v in timings.values())
    assert timings["integrate_s"] <= timings["simulate_s"]
    assert timings["write_s"] == pytest.approx(
        sum(v for k, v in timings.items() if k.startswith("write_") and k != "write_s"))
    with h5py.File(folder / "trajectory.h5") as f:
        _check(json.loads(f.attrs["provenance"]))
        inner = json.loads(f.attrs["timings"])
        assert {"derive_s", "compile_s", "design_s", "integrate_s"} <= set(inner)
        assert inner["integrate_s"] == timings["integrate_s"]
        assert f.attrs["dde_version"] == __version__
    shown = dde("show", folder / "trajectory.h5").stdout
    assert "integrate" in shown and "derive" in shown and "simulate" in shown
    assert "overrides ['horizon.t_end=0.2']" in shown

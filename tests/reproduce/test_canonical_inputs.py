"""Figures and ``dde reproduce`` read canonical results only; a result without its
recording is not up to date for a run that wants one (issue 17, run identity).

Every run happens in a temporary working directory (fixture ``workdir``)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import dde.figures as figures
from dde.figures.base import NotCanonical, load
from dde.io.store import is_up_to_date
from dde.reproduce import build as reproduce
from dde.reproduce.report import Failure
from dde.run import single
from dde.run.assemble import build
from dde.run.job import run_spec
from dde.spec import load_spec

pytestmark = pytest.mark.usefixtures("workdir")

FLAT = "fig-4.2-wheel2d-flat.yaml"
NAME = "fig-4.2-wheel2d-flat"
SHORT_SPEC = """name: short-flat
extends: fig-4.2-wheel2d-flat.yaml
horizon: {t_end: 0.5, dt: 0.01}
"""


def run_json(folder: Path) -> dict:
    return json.loads((folder / "run.json").read_text())


def test_a_figure_refuses_an_override_run_put_at_the_canonical_folder(dde, workdir):
    """``--out results/<name> -s ...`` puts a non-canonical run where the figures read:
    the figure is a one-line failure naming the folder, never drawn from it."""
    res = dde("run", FLAT, "--out", f"results/{NAME}", "-s", "horizon.t_end=0.3",
              "--no-recording", "-q")
    assert res.exit_code == 0, res.output
    folder = workdir / "results" / NAME
    assert run_json(folder)["canonical"] is False
    with pytest.raises(NotCanonical, match=NAME):
        load(workdir / "results", NAME)
    oc = reproduce.draw_one("fig-4.2", figures.REGISTRY["fig-4.2"], workdir / "results")
    assert isinstance(oc, Failure) and "input not canonical" in oc.message
    assert str(folder) in oc.message
    assert not (workdir / "results" / "figures" / "fig-4.2.png").exists()


def test_reproduce_reruns_a_non_canonical_result_even_with_the_canonical_hash(
        dde, workdir, monkeypatch, capsys):
    """An override that changes nothing (``-s horizon.t_end=<its value>``) gives the
    canonical spec_hash but ``canonical: false``: reproduce does not count it up to date,
    and forces the rerun (a plain run would find the hash and skip)."""
    (workdir / "short.yaml").write_text(SHORT_SPEC)
    res = dde("run", "short.yaml", "--out", "results/short-flat", "-s", "horizon.t_end=0.5",
              "--no-recording", "-q")
    assert res.exit_code == 0, res.output
    folder = workdir / "results" / "short-flat"
    h = build(load_spec("short.yaml")).spec_hash
    assert run_json(folder)["spec_hash"] == h and run_json(folder)["canonical"] is False
    assert is_up_to_date(folder, h) and not is_up_to_date(folder, h, canonical=True)
    monkeypatch.setenv("RERUN", "off")  # the request wants no recording: only canonical
    _, msg, task, _ = reproduce._task(Path("short.yaml"), False, frozenset())
    assert task is not None and task[3]["canonical_only"] is True  # not up to date for it
    assert "rerunning" in capsys.readouterr().err
    # the rerun as reproduce runs it (the worker's execute_run) makes it canonical
    from dde.batch.executors import execute_run

    assert execute_run(*task)["status"] == "ok"
    assert run_json(folder)["canonical"] is True
    assert reproduce._task(Path("short.yaml"), False, frozenset())[1] == "skipped"


def test_a_result_written_under_rerun_off_gets_its_recording_once_rerun_is_back(
        dde, workdir, monkeypatch):
    (workdir / "short.yaml").write_text(SHORT_SPEC)
    monkeypatch.setattr(single, "_WARNED", [])
    monkeypatch.setenv("RERUN", "off")
    assert dde("run", "short.yaml", "-q").exit_code == 0
    folder = workdir / "results" / "short-flat"
    assert not (folder / "recording.rrd").exists()
    first = run_json(folder)
    res = dde("run", "short.yaml", "-q")  # still off: up to date, nothing is wanted
    assert res.exit_code == 0 and "up to date" in res.output
    monkeypatch.delenv("RERUN")
    res = dde("run", "short.yaml", "--no-recording", "-q")  # no recording asked: up to date
    assert res.exit_code == 0 and "up to date" in res.output
    res = dde("run", "short.yaml", "-q")  # a recording is wanted: not up to date
    assert res.exit_code == 0 and "up to date" not in res.output, res.output
    assert (folder / "recording.rrd").is_file()
    assert run_json(folder)["recording"] == "recording.rrd"
    assert run_json(folder)["spec_hash"] == first["spec_hash"]
    res = dde("run", "short.yaml", "-q")
    assert res.exit_code == 0 and "up to date" in res.output


def test_check_figures_under_rerun_off_skips_the_recording_checks_with_one_warning(
        workdir, monkeypatch, capsys):
    """A broken recording is reported by the check; under RERUN=off (rerun cannot read
    it in this process) the recording checks are skipped with one warning."""
    (workdir / "short.yaml").write_text(SHORT_SPEC)
    monkeypatch.delenv("RERUN", raising=False)
    folder = run_spec("short.yaml").folder
    rrd = folder / "recording.rrd"
    rrd.write_bytes(rrd.read_bytes()[: rrd.stat().st_size // 3])  # a truncated recording
    monkeypatch.setattr(reproduce, "discover", lambda root=None: [Path("short.yaml")])
    monkeypatch.delenv("RERUN", raising=False)
    assert reproduce.check_recordings(workdir / "results")  # the broken file is seen
    capsys.readouterr()
    monkeypatch.setenv("RERUN", "off")
    assert reproduce.check_recordings(workdir / "results") == []
    assert capsys.readouterr().err.count("recording checks are skipped") == 1


def test_check_figures_opens_every_trajectory_with_xarray(workdir, monkeypatch):
    """``--check-figures`` opens each experiment's trajectory.h5 with xarray (h5netcdf):
    a thesis run passes, a file xarray cannot open is one line naming it."""
    pytest.importorskip("h5netcdf")
    (workdir / "short.yaml").write_text(SHORT_SPEC)
    monkeypatch.setattr(reproduce, "discover", lambda root=None: [Path("short.yaml")])
    folder = run_spec("short.yaml", recording=False).folder
    assert reproduce.check_trajectories(workdir / "results") == []
    import h5py

    with h5py.File(folder / "trajectory.h5", "a") as f:  # layout 1.0: unlabelled columns
        for name in ("state_name",):
            f["state"].dims[1].detach_scale(f[name])
    bad = reproduce.check_trajectories(workdir / "results")
    assert len(bad) == 1 and bad[0].startswith(f"xarray: {folder / 'trajectory.h5'}")

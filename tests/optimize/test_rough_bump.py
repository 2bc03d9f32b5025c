"""The shipped Fig. 5.13 bump optimization (experiments/ext-optimal-rough-bump.yaml) on a
short window: the optimizer's heading and the replay's (dde run, CVODES) agree within
the issue's 1e-3, and the optimal d_d(t) cancels the heading the bump causes.

The window is cut to [3.5, 5.5] s (the climb of wheel 1 onto the bump, at whose end
the uncorrected run has turned by −0.15 rad) with a 0.25 s mesh and the horizon to
5.5 s, so that the whole test is one small NLP and two short runs. The full problem is
``make reproduce``'s (docs/optimize.md)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dde.io.hdf5 import read_trajectory
from dde.optimize.api import optimize as optimize_spec
from dde.spec import load_spec

# under pytest-xdist one worker runs the whole module: its fixture solves the NLP once
pytestmark = pytest.mark.xdist_group("rough-bump-nlp")

SPEC = Path(__file__).resolve().parents[2] / "experiments" / "ext-optimal-rough-bump.yaml"
END = 5.5


@pytest.fixture(scope="module")
def short_window(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bump")
    raw = load_spec(SPEC, [f"horizon.t_end={END}", f"optimize.window={{start: 3.5, end: {END}}}",
                           "optimize.mesh=null", "optimize.intervals=8",
                           "optimize.terminal={theta: 0.0}", "optimize.ipopt.max_iter=100"])
    res = optimize_spec(raw, out=tmp / "opt", recording=False)
    base = dict(raw)
    base.pop("optimize")
    from dde.run.job import JobOptions, prepare, run_one

    uncorrected = run_one(prepare({**base, "name": "uncorrected"}, JobOptions(False)),
                          out=tmp / "uncorrected", force=True).trajectory
    return res, tmp, uncorrected


def test_replayed_heading_agrees_with_the_optimizer(short_window):
    res, tmp, _ = short_window
    assert res.info["success"]
    assert res.info["optimizer_terminal_error_max"] < 1e-8  # θ(5.5 s) = 0 in the NLP
    assert res.info["replay_vs_optimizer_terminal_max"] < 1e-3  # issue 20's tolerance
    tr, _ = read_trajectory(tmp / "opt" / "replay" / "trajectory.h5")
    assert tr.t[-1] == pytest.approx(END)
    # before the window the spec's own law acts: d_d = 0 exactly
    before = tr.t < 3.5 - 1e-9
    assert np.all(tr.reference["d_desired"][before] == 0.0)


def test_the_optimum_cancels_the_bump_heading(short_window):
    res, tmp, uncorrected = short_window
    tr, _ = read_trajectory(tmp / "opt" / "replay" / "trajectory.h5")
    turned = uncorrected.column("theta")[-1]
    assert turned < -0.1  # the bump under wheel 1 turns the vehicle right
    assert abs(tr.column("theta")[-1]) < 0.01 * abs(turned)
    # the correction moves the disk towards wheel 2 (d < 0), the wheel on even ground
    on = (tr.t > 3.5) & (tr.t < END)
    assert np.trapezoid(tr.reference["d_desired"][on], tr.t[on]) < 0


def test_table_and_figure_read_the_replay(short_window, tmp_path):
    """The registered table and figure (pipeline/figures/ext_optimal_bump.py) from the
    short-window results laid out as make reproduce does: the csv has the issue's rows
    and columns, the optimal row is the replay's heading change (not the optimizer's 0),
    and the verdict is honest: 0.3 % of the uncorrected turn misses the 0.1 % target."""
    import shutil

    import pandas as pd

    from dde.figures import REGISTRY

    res, tmp, _ = short_window
    results = tmp_path / "results"
    results.mkdir()
    shutil.copytree(tmp / "opt", results / "ext-optimal-rough-bump")
    for name in ("fig-5.13-rough-bump-uncorrected", "fig-5.13-rough-bump-corrected"):
        shutil.copytree(tmp / "uncorrected", results / name)  # the table does not care
        run = json.loads((results / name / "run.json").read_text())
        run["canonical"] = True  # as if run from the spec as written
        (results / name / "run.json").write_text(json.dumps(run))
    outcome = REGISTRY["ext-optimal-rough-bump"].draw(results, results / "tables")
    df = pd.read_csv(results / "tables" / "ext-optimal-rough-bump.csv")
    assert list(df.columns) == ["schedule", "final_heading_change_rad", "effort", "max_abs_d_m"]
    assert list(df["schedule"]) == ["uncorrected", "corrected", "optimal"]
    tr, _ = read_trajectory(tmp / "opt" / "replay" / "trajectory.h5")
    opt = df.set_index("schedule").loc["optimal"]
    assert opt["final_heading_change_rad"] == pytest.approx(tr.column("theta")[-1], abs=1e-15)
    assert opt["final_heading_change_rad"] != 0.0
    assert opt["max_abs_d_m"] == pytest.approx(np.max(np.abs(tr.column("d"))))
    ratio = abs(opt["final_heading_change_rad"]) / abs(
        df.set_index("schedule").loc["uncorrected", "final_heading_change_rad"])
    assert 1e-3 < ratio < 1e-2
    assert outcome.verdict == "target missed"
    fig = REGISTRY["fig-ext-optimal-rough-bump"].draw(results, results / "figures")
    png = results / "figures" / "fig-ext-optimal-rough-bump.png"
    assert fig.files == [png] and png.read_bytes()[:4] == b"\x89PNG"

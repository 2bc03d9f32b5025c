"""``dde controllability``: rank over time along the nominal (issue: control, item 7)."""

import re
from pathlib import Path

from typer.testing import CliRunner

from dde.cli.main import app

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"  # from any working folder


def test_controllability_report_along_the_dubins_nominal():
    spec = EXPERIMENTS / "fig-3.3-diffdrive-lqr.yaml"
    res = CliRunner().invoke(app, ["controllability", str(spec), "-s", "horizon.t_end=6",
                                   "--every", "3"])
    assert res.exit_code == 0, res.output
    rows = re.findall(r"^\s+(\d+\.\d+)\s+(\d+)\s+(\d+)", res.output, re.M)
    assert [float(r[0]) for r in rows] == [0.0, 3.0, 6.0]
    ranks = [int(r[1]) for r in rows]
    # 19 states (7 q, 7 q̇, 5 λ): never fully controllable, more directions on an arc than a line
    assert all(0 < r < 19 for r in ranks)
    assert ranks[0] > ranks[2]
    assert "uncontrollable directions" in res.output


def test_controllability_needs_an_lqr_spec():
    spec = EXPERIMENTS / "fig-4.2-wheel2d-flat.yaml"
    res = CliRunner().invoke(app, ["controllability", str(spec)])
    assert res.exit_code == 2

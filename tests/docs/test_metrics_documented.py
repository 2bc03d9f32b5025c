"""Every summary column and model metric is defined in docs/output-format.md (issue 30:
every reported number says what it is), read from the functions that make them."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

from dde.control import tracking
from dde.io import summary
from dde.models import (
    diff_drive,
    flexible_disk_3d,
    flexible_wheel_2d,
    rough_terrain_vehicle,
    sfeir_flat,
    simplified_3d,
)

DOC = (Path(__file__).resolve().parents[2] / "docs" / "output-format.md").read_text()
SOURCES = [tracking.tracking_metrics, summary.summary_row, summary.tracking_errors,
           summary.efforts, diff_drive.metrics, flexible_disk_3d.metrics,
           flexible_wheel_2d.metrics, rough_terrain_vehicle.metrics,
           rough_terrain_vehicle.heading_report, sfeir_flat.metrics, simplified_3d.metrics,
           simplified_3d.path_metrics]
_KEY = re.compile(r"""(?:out|row)\[f?"([a-z][a-z0-9_{}+ ]*)"\]|"([a-z][a-z0-9_]*)":\s""")
NOT_METRICS = {"name", "model", "formulation", "solver", "t_end", "complete", "spec_hash"}


def _names() -> set[str]:
    out = set()
    for fn in SOURCES:
        for a, b in _KEY.findall(inspect.getsource(fn)):
            name = re.sub(r"\{[^}]*\}", "<i>", a or b)
            out.add(name.replace("_<i>", "_<i>"))
    return out - NOT_METRICS


def test_every_metric_is_defined_in_the_output_format():
    names = _names()
    assert len(names) > 60
    generic = {"max_err_<i>": "max_err_<state>", "rms_err_<i>": "rms_err_<state>",
               "effort_<i>": "effort_<input>", "final_<i>": "final_<state>",
               "beta_recovery_<i>": "beta_recovery_<i>", "z_recovery_<i>": "z_recovery_<i>",
               "max_z_error_after_<i>": "max_z_error_after_<i>"}
    missing = sorted(n for n in names if f"`{generic.get(n, n)}`" not in DOC)
    assert not missing, missing

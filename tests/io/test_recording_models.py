"""Every model's recording: its bodies as Transform3D with static geometry, a ground,
the blueprint's views, the same entity names for the same parts, poses that are the
HDF5 trajectory's (recomputed from q by the model)."""

from __future__ import annotations

from pathlib import Path

import pytest

from dde.io.recording import check_result_recording, read_recording_entities
from dde.models import MODELS
from tests.helpers import MODEL_FILES, spec_and_overrides

# under pytest-xdist one worker runs the whole module: its fixture runs and records
# one experiment per model, once
pytestmark = pytest.mark.xdist_group("recorded-runs")

REPO = Path(__file__).resolve().parents[2]
SPECS = {  # one shipped experiment per model, shortened
    "pendulum": "drift/pendulum-free-lambda_dot.yaml",
    "rolling_disk": "drift/disk-free-baumgarte.yaml",
    "diff_drive": "fig-3.3-diffdrive-lqr.yaml",
    "flexible_wheel_2d": "fig-4.4-wheel2d-bump.yaml",
    "flexible_disk_3d": "fig-4.6-disk3d-gaussian.yaml",
    "sfeir_flat": "fig-5.6-sfeir-dubins-corrected.yaml",
    "rough_terrain_vehicle": "fig-5.13-rough-bump-uncorrected.yaml",
    "simplified_3d": "fig-5.14-simplified3d-line.yaml",
    **MODEL_FILES,  # pipeline/models/files/
}
PARTS = {"wheel", "wheel_1", "wheel_2", "disk", "axle", "rod", "bob", "rim_points",
         "contacts", "spokes",  # the names of parts under world/robot/, shared by models
         "rod1", "rod2", "bob1", "bob2",  # the double pendulum's
         "pole", "pole_tip", "pivot", "cart_top", "cart_bottom", "cart_left",
         "cart_right"}  # the cart-pole's


def test_every_model_has_a_recording_case():
    assert set(SPECS) == set(MODELS.names()) - {n for n in MODELS.names()
                                                if MODELS.origin(n) != "dde"}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    import dde

    out = {}
    root = tmp_path_factory.mktemp("recordings")
    for model, spec in SPECS.items():
        res = dde.run(*spec_and_overrides(spec, {"horizon.t_end": 8.0}), out=root / model,
                      recording=True)
        out[model] = res.path
    return out


@pytest.mark.parametrize("model", sorted(SPECS))
def test_recording_holds_bodies_ground_views_and_the_trajectorys_poses(model, recorded):
    assert check_result_recording(recorded[model]) == []


def test_parts_have_the_same_names_in_every_model(recorded):
    for model, folder in recorded.items():
        robot = {e.split("/")[2] for e in read_recording_entities(folder / "recording.rrd")
                 if e.startswith("world/robot/")}
        assert robot and robot <= PARTS, (model, robot - PARTS)
    wheels = {m for m, f in recorded.items()
              if {"world/robot/wheel_1", "world/robot/wheel_2"}
              <= read_recording_entities(f / "recording.rrd")}
    assert wheels == {"diff_drive", "sfeir_flat", "rough_terrain_vehicle", "simplified_3d",
                      "diff_drive_yaml"}


def test_the_check_sees_a_missing_transform(recorded, tmp_path):
    """check_result_recording is not vacuous: a recording without the bodies fails."""
    import shutil

    from dde.io.hdf5 import read_trajectory
    from dde.io.recording import write_recording

    folder = tmp_path / "broken"
    shutil.copytree(recorded["flexible_wheel_2d"], folder)
    traj, _ = read_trajectory(folder / "trajectory.h5")
    write_recording(folder / "recording.rrd", traj, None)  # plots only: no bodies, no ground
    problems = check_result_recording(folder)
    assert any("no world/ground" in p for p in problems)
    assert any("robot/wheel" in p and "Transform3D" in p for p in problems)

"""The HDF5 result file as any netCDF tool sees it: ``xarray.open_dataset(path,
engine="h5netcdf")`` opens it as it is, with time and the column labels as coordinates
and units on every dataset; ``Result.to_xarray()`` gives the same numbers."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from dde.io.hdf5 import dataset_of, read_trajectory, write_trajectory
from tests.helpers import MODEL_FILES, spec_and_overrides

xr = pytest.importorskip("xarray")
pytest.importorskip("h5netcdf")

# under pytest-xdist one worker runs the whole module: its fixture runs one
# experiment per model, once
pytestmark = pytest.mark.xdist_group("xarray-runs")

REPO = Path(__file__).resolve().parents[2]
SPECS = {  # one shipped experiment per model (and formulation kind), shortened
    "pendulum": "drift/pendulum-free-lambda_dot.yaml",
    "pendulum-gear": "drift/pendulum-driven-gear.yaml",
    "rolling_disk": "drift/disk-free-baumgarte.yaml",
    "diff_drive": "fig-3.3-diffdrive-lqr.yaml",
    "flexible_wheel_2d": "fig-4.4-wheel2d-bump.yaml",
    "flexible_disk_3d": "fig-4.6-disk3d-gaussian.yaml",
    "sfeir_flat": "fig-5.6-sfeir-dubins-corrected.yaml",
    "rough_terrain_vehicle": "fig-5.13-rough-bump-uncorrected.yaml",
    "simplified_3d": "fig-5.14-simplified3d-line.yaml",
    # the model files (pipeline/models/files/): a shipped spec with the model swapped, or
    # a spec of their own
    **MODEL_FILES,
}


def _datasets(path: Path) -> dict[str, h5py.Dataset]:
    out: dict[str, str] = {}
    with h5py.File(path) as f:
        f.visititems(lambda name, obj: out.setdefault(name, obj.dtype.kind)
                     if isinstance(obj, h5py.Dataset) else None)
    return out


def check_opens(path: Path) -> None:
    """xarray reads every group of the file; values, labels and units are the file's."""
    traj, _ = read_trajectory(path)
    ds = xr.open_dataset(path, engine="h5netcdf")
    np.testing.assert_array_equal(ds["time"].values, traj.t)
    assert ds["time"].attrs["units"] == "s"
    assert list(ds["state_name"].values) == traj.state_names
    assert ds["state"].dims == ("time", "state_name")
    assert ds["state"].values.tobytes() == traj.state.tobytes()  # bit for bit
    assert list(ds["state"].attrs["units"]) == traj.state_units
    assert list(ds["input_name"].values) == traj.input_names
    units = np.atleast_1d(ds["input"].attrs["units"])  # netCDF: a 1-element list is a scalar
    assert list(units) == traj.input_units and all(u in ("N", "N·m") for u in units), units
    # pandas in one line more: a table with one column per state
    frame = ds["state"].to_pandas()
    assert list(frame.columns) == traj.state_names and frame.index.name == "time"
    np.testing.assert_array_equal(frame["x" if "x" in frame else traj.state_names[0]].values,
                                  traj.state[:, 0 if "x" not in frame else
                                             traj.state_names.index("x")])
    if traj.multipliers is not None:
        assert ds["multipliers"].dims == ("time", "multiplier_name")
        units = np.atleast_1d(ds["multipliers"].attrs["units"])
        assert list(units) == traj.multiplier_units and all(units), units
        assert len(units) == traj.multipliers.shape[1]
    tree = xr.open_datatree(path, engine="h5netcdf")  # every group at once
    for kind in ("holonomic", "nonholonomic"):
        names = getattr(traj, f"{kind}_names")
        if names:
            res = tree["residuals"].to_dataset()[kind]
            assert res.dims == ("time", f"{kind}_name")
            assert list(res[f"{kind}_name"].values) == names
            units = np.atleast_1d(res.attrs["units"])
            assert list(units) == getattr(traj, f"{kind}_units") and all(units), units
    # CF style (layout 1.2): every column a variable of its own, with its unit and a
    # long_name, so that ds[name].plot() labels "name [unit]"
    for j, (name, unit) in enumerate(zip(traj.state_names, traj.state_units, strict=True)):
        var = ds[name]
        assert var.dims == ("time",) and var.attrs["units"] == unit, name
        assert var.attrs["long_name"] == name and var.attrs["comment"]
        assert var.values.tobytes() == traj.state[:, j].tobytes()  # bit for bit
    for j, name in enumerate(traj.input_names):
        var = ds[name if name not in traj.state_names else f"input_{name}"]
        assert var.attrs["units"] == traj.input_units[j]
        np.testing.assert_array_equal(var.values, traj.inputs[:, j])
    ds.close()
    # units on every dataset but the column labels (strings)
    with h5py.File(path) as f:
        for name, kind in _datasets(path).items():
            if kind != "O":
                assert "units" in f[name].attrs, name


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    import dde

    root = tmp_path_factory.mktemp("xarray")
    return {model: dde.run(*spec_and_overrides(spec, {"horizon.t_end": 1.0}),
                           out=root / model, recording=False)
            for model, spec in SPECS.items()}



def test_every_dde_model_is_covered():
    from dde.models import MODELS

    dde_models = {n for n in MODELS.names() if MODELS.origin(n) == "dde"}
    assert {m.split("-")[0] for m in SPECS} == dde_models


@pytest.mark.parametrize("model", sorted(SPECS))
def test_xarray_opens_the_result_of_every_model(model, results):
    check_opens(results[model].path / "trajectory.h5")


@pytest.mark.parametrize("model", sorted(SPECS))
def test_the_first_coordinate_of_every_model_is_a_variable_in_its_unit(model, results):
    """issue 33: xr.open_dataset(trajectory.h5)[<first coordinate>] carries its unit
    (``"m"`` for every length), also in Result.to_xarray(); a plot labels ``x [m]``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = results[model]
    traj, _ = read_trajectory(res.path / "trajectory.h5")
    first, declared = traj.state_names[0], traj.state_units[0]  # the model's first coordinate
    with xr.open_dataset(res.path / "trajectory.h5", engine="h5netcdf") as ds:
        assert ds[first].attrs["units"] == declared
        assert declared == "m", (first, declared)  # every dde model starts with a length
        ax = plt.figure().gca()
        ds[first].plot(ax=ax)
        assert ax.get_ylabel() == f"{first} [{declared}]"
        plt.close("all")
    assert res.to_xarray()[first].attrs["units"] == declared


@pytest.mark.parametrize("model", ["pendulum", "rough_terrain_vehicle", "sfeir_flat"])
def test_to_xarray_holds_the_files_numbers_and_units(model, results):
    res = results[model]
    traj, attrs = read_trajectory(res.path / "trajectory.h5")
    ds = res.to_xarray()
    assert ds["state"].values.tobytes() == traj.state.tobytes()
    assert list(ds["state_unit"].values) == traj.state_units
    assert ds.attrs["spec_hash"] == attrs["spec_hash"] == res.spec_hash
    if traj.residuals_holonomic is not None:
        np.testing.assert_array_equal(ds["residual_holonomic"].values, traj.residuals_holonomic)
    x = ds["state"].sel(state_name=traj.state_names[0])
    assert x.coords["state_unit"].item() == traj.state_units[0]
    np.testing.assert_array_equal(ds["energy"].values, traj.energy)
    assert ds.attrs["canonical"] == 0 and ds.attrs["complete"] == 1
    ds.to_netcdf(res.path / "copy.nc", engine="h5netcdf")  # netCDF-clean: writes back
    with xr.open_dataset(res.path / "copy.nc", engine="h5netcdf") as back:
        np.testing.assert_array_equal(back["state"].values, traj.state)
        assert list(back["state_unit"].values) == traj.state_units


def test_constraint_units_follow_the_model():
    """Residuals in the constraint's unit, λ in J / [H] or J / ([N]·s) (2.29)."""
    from dde.mechanics import derive
    from dde.models import get_model
    from dde.terrain import terrain_from_spec

    pendulum = derive(get_model("pendulum").build(None))
    assert [c.unit for c in pendulum.system.holonomic] == ["m²"]  # x² + y² − l²
    assert pendulum.multiplier_units() == ["N/m"]
    rough = derive(get_model("rough_terrain_vehicle").build(terrain_from_spec({"type": "flat"})))
    # λ in the order of A's rows, [A_N; A_H]: the nonholonomic constraints first
    units = dict(zip([c.name for c in rough.system.nonholonomic + rough.system.holonomic],
                     rough.multiplier_units(), strict=True))
    assert units["rigid_x"] == "N" and units["contact_angle_1"] == "N·m"
    assert units["no_slip_1"] == "N"


def test_xarray_opens_synthetic_files_with_and_without_optional_parts(
        tmp_path, make_trajectory, make_attrs):
    for i, traj in enumerate([make_trajectory(), make_trajectory(full=False),
                              make_trajectory(n=1)]):
        path = write_trajectory(tmp_path / f"{i}.h5", traj, make_attrs())
        ds = xr.open_dataset(path, engine="h5netcdf")
        assert ds["state"].values.tobytes() == np.asarray(traj.state).tobytes()
        assert list(np.atleast_1d(ds["input"].attrs["units"])) == traj.input_units
        ds.close()
    traj = make_trajectory(n=3)
    traj.inputs, traj.input_names, traj.input_units = np.zeros((3, 0)), [], []
    path = write_trajectory(tmp_path / "no-inputs.h5", traj, make_attrs())
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert ds["input"].shape == (3, 0)
        tree = xr.open_datatree(path, engine="h5netcdf")
        ref = tree["reference"].to_dataset()
        assert ref["path_ref"].dims == ("time", "path_ref_dim1")
        assert ref["path_ref"].attrs["units"] == "m"
    back = dataset_of(*read_trajectory(path))
    assert back["reference_path_ref"].shape == (3, 2)

"""Issue 33, CF-style HDF5 (layout 1.2): every column a variable of its own, a virtual
dataset over its table in the same file; a virtual dataset with another source is refused
before anything is read."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from dde.io.h5check import TrajectoryFileError, check_trajectory_file
from dde.io.hdf5 import column_variables, read_trajectory, write_trajectory


def test_columns_map_their_table_and_carry_units_and_a_long_name(tmp_path, make_trajectory,
                                                                  make_attrs):
    traj = make_trajectory()
    path = write_trajectory(tmp_path / "t.h5", traj, make_attrs())
    check_trajectory_file(path)  # the writer's own virtual datasets pass the check
    with h5py.File(path) as f:
        for j, (name, unit) in enumerate(zip(traj.state_names, traj.state_units,
                                             strict=True)):
            ds = f[name]
            assert ds.is_virtual and [(s.file_name, s.dset_name) for s in
                                      ds.virtual_sources()] == [(".", "/state")]
            assert ds.attrs["units"] == unit and ds.attrs["long_name"] == name
            assert ds.dims[0][0].name == "/time"
            np.testing.assert_array_equal(ds[()], traj.state[:, j])
        for kind in ("holonomic", "nonholonomic"):
            for j, name in enumerate(getattr(traj, f"{kind}_names")):
                np.testing.assert_array_equal(f["residuals"][name][()],
                                              getattr(traj, f"residuals_{kind}")[:, j])
    back, _ = read_trajectory(path)  # the reader reads the tables, as before
    assert back.state_names == traj.state_names


def test_a_taken_name_gets_its_tables_prefix():
    taken = {"time", "state", "energy"}
    out = column_variables([("state", "", ["x", "lambda_1", "energy"]),
                            ("multiplier", "", ["lambda_1"]), ("input", "", ["x", "a/b"])],
                           taken)
    assert [v for _, v, _ in out] == ["x", "lambda_1", "state_energy", "multiplier_lambda_1",
                                      "input_x", "input_1"]


def test_a_virtual_dataset_reading_another_file_is_refused(tmp_path, make_trajectory,
                                                           make_attrs):
    secret = tmp_path / "other.h5"
    with h5py.File(secret, "w") as f:
        f["data"] = np.arange(41.0)
    path = write_trajectory(tmp_path / "t.h5", make_trajectory(), make_attrs())
    with h5py.File(path, "r+") as f:
        n = f["time"].shape[0]
        layout = h5py.VirtualLayout(shape=(n,), dtype="f8")
        layout[:] = h5py.VirtualSource(str(secret), "data", shape=(41,))[:n]
        f.create_virtual_dataset("stolen", layout)
    with pytest.raises(TrajectoryFileError, match="virtual dataset with data from another"):
        check_trajectory_file(path)

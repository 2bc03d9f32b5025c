"""The HDF5 result file: round trip, layout contract and determinism."""

from __future__ import annotations

import json
import time

import h5py
import numpy as np
import pandas as pd
import pytest

from dde.io.hdf5 import (
    FORMAT_VERSION,
    RESERVED_ATTRS,
    read_trajectory,
    trajectory_frame,
    write_trajectory,
)

ARRAY_FIELDS = (
    "t",
    "state",
    "inputs",
    "multipliers",
    "residuals_holonomic",
    "residuals_nonholonomic",
    "energy",
)
NAME_FIELDS = (
    "state_names",
    "state_units",
    "input_names",
    "multiplier_names",
    "holonomic_names",
    "nonholonomic_names",
    "input_units",
    "multiplier_units",
    "holonomic_units",
    "nonholonomic_units",
)


def assert_bit_identical(a, b, what: str) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, f"{what}: shape {a.shape} != {b.shape}"
    assert a.tobytes() == b.tobytes(), f"{what}: values differ"


def assert_same_trajectory(back, original) -> None:
    for name in ARRAY_FIELDS:
        want, got = getattr(original, name), getattr(back, name)
        if want is None:
            assert got is None, f"{name}: expected absent, got {got!r}"
            continue
        assert got.dtype == np.float64, name
        assert_bit_identical(got, np.asarray(want, dtype=np.float64), name)
    for name in NAME_FIELDS:
        assert getattr(back, name) == getattr(original, name), name
        assert all(type(s) is str for s in getattr(back, name)), name
    assert list(back.reference) == list(original.reference)
    assert back.reference_units == {k: original.reference_units.get(k, "")
                                    for k in original.reference}
    for key, value in original.reference.items():
        assert_bit_identical(back.reference[key], value, f"reference/{key}")
    assert back.stats == original.stats
    assert back.complete is original.complete
    assert back.failure == original.failure
    assert back.metadata == original.metadata


@pytest.mark.parametrize("full", [True, False], ids=["all-optional-parts", "no-optional-parts"])
def test_round_trip_is_exact(tmp_path, make_trajectory, make_attrs, full):
    traj, attrs = make_trajectory(full=full), make_attrs()
    path = write_trajectory(tmp_path / "run" / "trajectory.h5", traj, attrs)

    back, back_attrs = read_trajectory(path)

    assert_same_trajectory(back, traj)
    assert back_attrs == attrs


def _is_column(obj) -> bool:
    """A per-column variable of layout 1.2 (a virtual dataset)."""
    return isinstance(obj, h5py.Dataset) and obj.is_virtual


def test_absent_parts_are_absent_from_the_file(tmp_path, make_trajectory, make_attrs):
    path = write_trajectory(tmp_path / "t.h5", make_trajectory(full=False), make_attrs())
    with h5py.File(path) as f:
        # the tables and their column labels (dimension scales), nothing else, beside
        # each column's own variable (layout 1.2)
        tables = sorted(k for k in f if not f[k].is_virtual)
        assert tables == ["input", "input_name", "state", "state_name", "time"]
        columns = [k for k in f if f[k].is_virtual]
        assert len(columns) == f["state"].shape[1] + f["input"].shape[1]
        assert f.attrs["failure"] == ""
        assert bool(f.attrs["complete"]) is True


def test_round_trip_without_inputs_and_with_one_step(tmp_path, make_trajectory, make_attrs):
    traj = make_trajectory(n=1)
    traj.inputs = np.zeros((1, 0))
    traj.input_names = []
    traj.input_units = []
    back, _ = read_trajectory(write_trajectory(tmp_path / "t.h5", traj, make_attrs()))
    assert_same_trajectory(back, traj)
    assert back.inputs.shape == (1, 0)


def test_round_trip_of_an_empty_trajectory(tmp_path, make_trajectory, make_attrs):
    """A run that fails at t0 still writes a readable (empty) file."""
    traj = make_trajectory(n=0)
    traj.reference = {}
    back, _ = read_trajectory(write_trajectory(tmp_path / "t.h5", traj, make_attrs()))
    assert back.state.shape == (0, 4)
    assert back.state_names == traj.state_names


def test_layout_names_units_and_root_attributes(tmp_path, make_trajectory, make_attrs):
    traj, attrs = make_trajectory(), make_attrs()
    path = write_trajectory(tmp_path / "t.h5", traj, attrs)
    with h5py.File(path) as f:
        assert sorted(k for k in f if not _is_column(f[k])) == [
            "energy",
            "input",
            "input_name",
            "multiplier_name",
            "multipliers",
            "reference",
            "residuals",
            "state",
            "state_name",
            "time",
        ]
        assert sorted(k for k in f["residuals"] if not _is_column(f["residuals"][k])) == [
            "holonomic", "holonomic_name", "nonholonomic", "nonholonomic_name"]
        # written order kept; the 2-D reference's column axis has an index scale
        assert list(f["reference"]) == ["x_ref", "path_ref", "path_ref_dim1"]
        assert list(f["reference/path_ref_dim1"][()]) == [0, 1]
        assert f["time"].dtype == np.float64
        assert f["time"].attrs["units"] == "s"
        assert list(f["state"].attrs["names"]) == traj.state_names
        assert list(f["state"].attrs["units"]) == traj.state_units
        assert list(f["input"].attrs["names"]) == traj.input_names
        assert list(f["multipliers"].attrs["names"]) == traj.multiplier_names
        assert list(f["residuals/holonomic"].attrs["names"]) == traj.holonomic_names
        assert list(f["residuals/nonholonomic"].attrs["names"]) == traj.nonholonomic_names
        assert f["energy"].attrs["units"] == "J"
        assert f["state"].attrs["names"].dtype.kind == "O"  # variable-length strings

        root = f.attrs
        assert root["format_version"] == FORMAT_VERSION == "1.2"
        assert isinstance(root["complete"], np.bool_) and not root["complete"]
        assert json.loads(root["failure"]) == traj.failure
        assert json.loads(root["stats"]) == traj.stats
        for key in (
            "spec",
            "spec_hash",
            "dde_version",
            "git_commit",
            "model",
            "formulation",
            "created",
        ):
            assert root[key] == attrs[key], key
        assert root["nsteps"] == 40 and root["nsteps"].dtype == np.int64
        assert root["wall_s"] == 0.125 and root["wall_s"].dtype == np.float64
        # dicts are JSON strings, listed so that the reader decodes them
        assert json.loads(root["solver"]) == attrs["solver"]
        assert list(root["json_attrs"]) == ["solver"]


def test_time_is_a_dimension_scale_attached_to_every_series(tmp_path, make_trajectory, make_attrs):
    path = write_trajectory(tmp_path / "t.h5", make_trajectory(), make_attrs())
    with h5py.File(path) as f:
        time = f["time"]
        assert time.is_scale
        series = [
            "state",
            "input",
            "multipliers",
            "residuals/holonomic",
            "residuals/nonholonomic",
            "energy",
            "reference/x_ref",
            "reference/path_ref",
        ]
        for name in series:
            ds = f[name]
            assert len(ds.dims[0]) == 1, name
            assert ds.dims[0][0] == time, name
            assert ds.dims[0].keys() == ["time"], name
        # every other axis has its scale: column labels for the tables (netCDF/xarray
        # refuse a dataset that mixes labelled and unlabelled axes)
        labels = {"state": "state_name", "input": "input_name",
                  "multipliers": "multiplier_name", "residuals/holonomic": "holonomic_name",
                  "residuals/nonholonomic": "nonholonomic_name",
                  "reference/path_ref": "path_ref_dim1"}
        for name, scale in labels.items():
            ds = f[name]
            assert ds.dims[1].keys() == [scale], name
            assert ds.dims[1][0].is_scale and len(ds.dims[1][0]) == ds.shape[1], name
        traj = make_trajectory()
        assert [s.decode() if isinstance(s, bytes) else s
                for s in f["state_name"][()]] == traj.state_names


def test_datasets_are_chunked_and_compressed(tmp_path, make_trajectory, make_attrs):
    path = write_trajectory(tmp_path / "t.h5", make_trajectory(), make_attrs())
    with h5py.File(path) as f:
        datasets = []
        f.visititems(
            lambda name, obj: datasets.append(obj) if isinstance(obj, h5py.Dataset) else None
        )
        columns = [ds for ds in datasets if ds.is_virtual]  # layout 1.2: no data of their own
        datasets = [ds for ds in datasets if not ds.is_virtual]
        assert len(columns) == sum(f[t].shape[1] for t in (
            "state", "input", "multipliers", "residuals/holonomic", "residuals/nonholonomic"))
        scales = [ds for ds in datasets if ds.is_scale and ds.name != "/time"]
        assert len(datasets) == 9 + 6 and len(scales) == 6  # 5 column labels, 1 index
        for ds in scales:  # labels are small: contiguous
            assert ds.chunks is None and ds.compression is None, ds.name
        for ds in (ds for ds in datasets if ds not in scales):
            assert ds.chunks is not None, ds.name
            assert ds.compression == "gzip" and ds.compression_opts == 4, ds.name
            assert ds.shuffle, ds.name


def _dataset_fingerprints(path) -> dict[str, tuple]:
    """Per dataset: dtype, shape, decoded bytes, the compressed bytes of every
    stored chunk, and every attribute (references resolved to object names)."""
    out: dict[str, tuple] = {}
    with h5py.File(path) as f:

        def attr_value(value):
            if (
                isinstance(value, np.ndarray)
                and value.dtype.kind == "O"
                and value.size
                and isinstance(value.flat[0], h5py.Reference | np.void | tuple)
            ):
                return repr([_resolve(f, v) for v in value.flat])
            return repr(value.tolist() if isinstance(value, np.ndarray) else value)

        def visit(name, obj):
            if not isinstance(obj, h5py.Dataset):
                return
            chunks = []
            for i in range(obj.id.get_num_chunks() if obj.chunks else 0):
                info = obj.id.get_chunk_info(i)
                chunks.append(obj.id.read_direct_chunk(info.chunk_offset))
            attrs = {key: attr_value(obj.attrs[key]) for key in sorted(obj.attrs)}
            data = obj[()]  # strings (the column labels) by value, numbers by their bytes
            raw = repr(data.tolist()).encode() if data.dtype.kind == "O" else data.tobytes()
            out[name] = (obj.dtype.str, obj.shape, raw, chunks, attrs)

        f.visititems(visit)
    return out


def _resolve(f, value):
    if isinstance(value, h5py.Reference):
        return f[value].name
    return repr(value)


def _root_attrs(path) -> dict:
    with h5py.File(path) as f:
        return {key: repr(f.attrs[key]) for key in f.attrs}


def test_same_inputs_give_bit_identical_datasets(tmp_path, make_trajectory, make_attrs):
    traj = make_trajectory()
    a = write_trajectory(tmp_path / "a.h5", traj, make_attrs(created="2026-01-01T00:00:00Z"))
    b = write_trajectory(
        tmp_path / "b.h5", make_trajectory(), make_attrs(created="2026-06-30T23:59:59Z")
    )

    fa, fb = _dataset_fingerprints(a), _dataset_fingerprints(b)
    assert sorted(fa) == sorted(fb)
    for name in fa:
        assert fa[name] == fb[name], name
    ra, rb = _root_attrs(a), _root_attrs(b)
    assert ra.pop("created") != rb.pop("created")
    assert ra == rb


def test_same_inputs_and_created_give_identical_files(tmp_path, make_trajectory, make_attrs):
    """Stronger than the contract: no object carries a modification time, so
    two writes more than a second apart (HDF5 times have 1 s resolution) give
    the same bytes when ``created`` is the same."""
    a = write_trajectory(tmp_path / "a.h5", make_trajectory(), make_attrs())
    time.sleep(1.1)
    b = write_trajectory(tmp_path / "b.h5", make_trajectory(), make_attrs())
    assert a.read_bytes() == b.read_bytes()


def test_fingerprint_sees_a_one_ulp_change(tmp_path, make_trajectory, make_attrs):
    """The determinism check above is not vacuous."""
    changed = make_trajectory()
    changed.inputs[5, 1] = np.nextafter(changed.inputs[5, 1], np.inf)
    a = _dataset_fingerprints(write_trajectory(tmp_path / "a.h5", make_trajectory(), make_attrs()))
    b = _dataset_fingerprints(write_trajectory(tmp_path / "b.h5", changed, make_attrs()))
    # the table, and the column's own variable (layout 1.2) that maps it
    assert [name for name in a if a[name] != b[name]] == ["input", changed.input_names[1]]


def test_trajectory_frame(tmp_path, make_trajectory, make_attrs):
    traj, attrs = make_trajectory(), make_attrs()
    frame = trajectory_frame(write_trajectory(tmp_path / "t.h5", traj, attrs))

    assert isinstance(frame, pd.DataFrame)
    assert frame.index.name == "time"
    assert_bit_identical(frame.index.to_numpy(), traj.t, "index")
    assert list(frame.columns) == [
        *traj.state_names,
        *traj.input_names,
        *traj.multiplier_names,
        *traj.holonomic_names,
        *traj.nonholonomic_names,
        "energy",
        "x_ref",
        "path_ref[0]",
        "path_ref[1]",
    ]
    assert_bit_identical(frame["theta"].to_numpy(), traj.state[:, 1], "theta")
    assert_bit_identical(frame["u_r"].to_numpy(), traj.inputs[:, 1], "u_r")
    assert_bit_identical(frame["roll_y"].to_numpy(), traj.residuals_nonholonomic[:, 1], "roll_y")
    assert_bit_identical(frame["path_ref[1]"].to_numpy(), traj.reference["path_ref"][:, 1], "xy")
    assert frame.attrs["spec_hash"] == attrs["spec_hash"]
    assert frame.attrs["complete"] is False


def test_trajectory_frame_qualifies_clashing_names(tmp_path, make_trajectory, make_attrs):
    traj = make_trajectory(full=False)
    traj.input_names = ["x", "u"]
    frame = trajectory_frame(write_trajectory(tmp_path / "t.h5", traj, make_attrs()))
    assert "input/x" in frame.columns
    assert_bit_identical(frame["x"].to_numpy(), traj.state[:, 0], "x")
    assert_bit_identical(frame["input/x"].to_numpy(), traj.inputs[:, 0], "input/x")


def test_pandas_read_hdf_is_not_the_way_to_read(tmp_path, make_trajectory, make_attrs):
    """Documented in output-format.md: these are h5py files, not PyTables files."""
    path = write_trajectory(tmp_path / "t.h5", make_trajectory(), make_attrs())
    with pytest.raises((ImportError, ValueError, TypeError, KeyError)):
        pd.read_hdf(path)


@pytest.mark.parametrize("key", RESERVED_ATTRS)
def test_reserved_attribute_names_are_refused(tmp_path, make_trajectory, key):
    with pytest.raises(ValueError, match="reserved"):
        write_trajectory(tmp_path / "t.h5", make_trajectory(), {key: "x"})
    assert not list(tmp_path.iterdir())  # nothing left behind


@pytest.mark.parametrize(
    "breakage, message",
    [
        (lambda tr: setattr(tr, "state_names", tr.state_names[:-1]), "state"),
        (lambda tr: setattr(tr, "state_units", tr.state_units[:-1]), "state_units"),
        (lambda tr: setattr(tr, "inputs", tr.inputs[:-1]), "inputs"),
        (lambda tr: setattr(tr, "multiplier_names", ["a"]), "multipliers"),
        (lambda tr: setattr(tr, "nonholonomic_names", ["a", "a"]), "duplicate"),
        (lambda tr: setattr(tr, "energy", tr.energy[:-1]), "energy"),
        (lambda tr: tr.reference.update({"a/b": tr.t}), "reference"),
    ],
)
def test_inconsistent_trajectories_are_refused(
    tmp_path, make_trajectory, make_attrs, breakage, message
):
    traj = make_trajectory()
    breakage(traj)
    with pytest.raises(ValueError, match=message):
        write_trajectory(tmp_path / "t.h5", traj, make_attrs())


def test_a_newer_major_version_is_refused(tmp_path, make_trajectory, make_attrs):
    path = write_trajectory(tmp_path / "t.h5", make_trajectory(), make_attrs())
    with h5py.File(path, "r+") as f:
        f.attrs["format_version"] = "2.0"
    with pytest.raises(ValueError, match="format_version 2.0"):
        read_trajectory(path)


def test_a_newer_minor_version_is_read(tmp_path, make_trajectory, make_attrs):
    traj = make_trajectory()
    path = write_trajectory(tmp_path / "t.h5", traj, make_attrs())
    with h5py.File(path, "r+") as f:
        f.attrs["format_version"] = "1.7"
    back, _ = read_trajectory(path)
    assert_same_trajectory(back, traj)

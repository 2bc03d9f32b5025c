"""The HDF5 result file: writer, reader and a pandas view.

Layout version 1.2 (the public contract is ``docs/output-format.md``)::

    /                         root attributes: the runner's ``attrs`` + format_version,
                              complete, failure, stats, metadata, json_attrs
    /time                     (n,)       float64, dimension scale, units="s"
    /state                    (n, nx)    float64, names, units      dims (time, state_name)
    /input                    (n, nu)    float64, names, units      dims (time, input_name)
    /multipliers              (n, nm)    float64, names, units      (optional)
    /residuals/holonomic      (n, nh)    float64, names, units      (optional)
    /residuals/nonholonomic   (n, nn)    float64, names, units      (optional)
    /energy                   (n,)       float64, units="J"         (optional)
    /work/input, /work/dissipated (n,)   float64, units="J"         (optional)
    /reference/<name>         (n, ...)   as given, units            (optional)
    /state_name, /input_name, /multiplier_name, /residuals/<kind>_name
                              column labels (UTF-8 strings), dimension scales
    /<column>, /residuals/<column>
                              (n,) one variable per column of the tables (1.2): units,
                              long_name, comment; a virtual dataset mapping the column

Every dataset whose first axis has length n has ``/time`` attached as the
dimension scale of axis 0, and every other axis has a scale too (the column labels
of a table, ``<name>_dim<i>`` indices otherwise), so netCDF tools and
``xarray.open_dataset(path, engine="h5netcdf")`` read the file as it is (1.1; layout
1.0 had no column scales and no units on inputs, multipliers, residuals). Non-empty
datasets are chunked along time and
gzip-compressed (level 4, byte shuffle). Objects are written with
``track_times=False`` so that the same inputs give bit-identical datasets; the
only time-dependent content is whatever the caller puts in ``attrs``
(conventionally ``created``).

h5py files are not PyTables files: ``pandas.read_hdf`` cannot read them, use
:func:`trajectory_frame` instead.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from dde.io.h5check import check_trajectory_file
from dde.simulate.trajectory import Trajectory

__all__ = [
    "FORMAT_VERSION",
    "RESERVED_ATTRS",
    "read_trajectory",
    "dataset_of",
    "frame_of",
    "trajectory_dataset",
    "trajectory_frame",
    "write_trajectory",
]

FORMAT_VERSION = "1.2"
"""Version of the layout written by :func:`write_trajectory` (major.minor)."""

RESERVED_ATTRS = ("format_version", "complete", "failure", "stats", "metadata", "json_attrs")
"""Root attributes owned by the writer; ``attrs`` passed by the caller must not use them."""

_CHUNK_BYTES = 1 << 18  # target size of one chunk (256 KiB) before compression
_GZIP_LEVEL = 4
_STR = h5py.string_dtype(encoding="utf-8")


# --------------------------------------------------------------------------- write


def write_trajectory(
    path: str | os.PathLike[str], traj: Trajectory, attrs: Mapping[str, Any]
) -> Path:
    """Write ``traj`` to the HDF5 file ``path`` (layout :data:`FORMAT_VERSION`).

    Parameters
    ----------
    path:
        Destination file; parent folders are created. The file is written to a
        temporary sibling and renamed into place, so a crash never leaves a
        truncated file under ``path``.
    traj:
        The trajectory. Arrays are stored as float64 (references keep their dtype).
    attrs:
        Root attributes supplied by the runner (``spec``, ``spec_hash``,
        ``dde_version``, ``git_commit``, ``model``, ``formulation``, ``created``,
        ``nsteps``, ``nfev``, ``wall_s``, ...). Strings, bools, integers and floats
        are stored natively, numeric numpy arrays as array attributes; anything
        else (dicts, lists, None) is stored as a JSON string and its key listed in
        the ``json_attrs`` root attribute so that :func:`read_trajectory` decodes it.

    Returns
    -------
    The path written.

    Raises
    ------
    ValueError
        If array shapes and name lists disagree, a name is duplicated or not a
        valid HDF5 link name, or ``attrs`` uses a key of :data:`RESERVED_ATTRS`.
    """
    path = Path(path)
    _validate(traj)
    clash = sorted(set(attrs) & set(RESERVED_ATTRS))
    if clash:
        raise ValueError(
            f"attrs may not use the reserved root attribute(s) {clash}; "
            f"reserved: {list(RESERVED_ATTRS)}"
        )
    for key in attrs:
        if not isinstance(key, str) or not key:
            raise ValueError(f"attribute names must be non-empty strings, got {key!r}")

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".partial")
    try:
        with h5py.File(tmp, "w") as f:
            _write_body(f, traj)
            _write_root_attrs(f, traj, attrs)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def _write_body(f: h5py.File, traj: Trajectory) -> None:
    n = len(traj.t)
    time = _dataset(f, "time", np.asarray(traj.t, dtype=np.float64))
    time.make_scale("time")
    time.attrs["units"] = "s"
    time.attrs["long_name"] = "simulated time"

    def series(group: h5py.Group, name: str, data: Any, dtype: Any = np.float64,
               columns: tuple[str, list[str]] | None = None) -> h5py.Dataset:
        """A dataset with /time on axis 0 and a dimension scale on every other axis:
        ``columns`` (scale name, labels) for a table, else ``<name>_dim<i>`` indices."""
        arr = np.asarray(data) if dtype is None else np.asarray(data, dtype=dtype)
        ds = _dataset(group, name, arr)
        attach_scales(group, ds, name, arr.shape,
                      time if arr.ndim >= 1 and arr.shape[0] == n else None, columns)
        return ds

    def table(group: h5py.Group, name: str, data: Any, scale: str, names: list[str],
              units: list[str]) -> h5py.Dataset:
        ds = series(group, name, data, columns=(scale, names))
        ds.attrs["names"] = _str_array(names)
        ds.attrs["units"] = _str_array(units if units else [""] * len(names))
        return ds

    table(f, "state", traj.state, "state_name", traj.state_names, traj.state_units)
    table(f, "input", traj.inputs, "input_name", traj.input_names, traj.input_units)

    if traj.multipliers is not None:
        table(f, "multipliers", traj.multipliers, "multiplier_name", traj.multiplier_names,
              traj.multiplier_units)

    if traj.residuals_holonomic is not None or traj.residuals_nonholonomic is not None:
        group = _group(f, "residuals")
        if traj.residuals_holonomic is not None:
            table(group, "holonomic", traj.residuals_holonomic, "holonomic_name",
                  traj.holonomic_names, traj.holonomic_units)
        if traj.residuals_nonholonomic is not None:
            table(group, "nonholonomic", traj.residuals_nonholonomic, "nonholonomic_name",
                  traj.nonholonomic_names, traj.nonholonomic_units)

    if traj.energy is not None:
        ds = series(f, "energy", traj.energy)
        ds.attrs["units"] = "J"
        ds.attrs["long_name"] = "total energy T + U"

    if traj.work_input is not None and traj.work_dissipated is not None:
        group = _group(f, "work")
        ds = series(group, "input", traj.work_input)
        ds.attrs["units"] = "J"
        ds.attrs["long_name"] = "work of the generalized inputs"
        ds = series(group, "dissipated", traj.work_dissipated)
        ds.attrs["units"] = "J"
        ds.attrs["long_name"] = "energy dissipated"

    if traj.reference:
        group = _group(f, "reference")
        for name, value in traj.reference.items():
            ds = series(group, name, value, dtype=None)
            ds.attrs["units"] = str(traj.reference_units.get(name, ""))
            ds.attrs["long_name"] = name

    write_columns(f)


# (table, its group, what a column of it is): the CF-style per-column variables of 1.2
# (table, its group, the prefix of a column's variable when its name is taken)
COLUMN_TABLES = (("state", "", "state"), ("input", "", "input"),
                 ("multipliers", "", "multiplier"),
                 ("holonomic", "residuals", "holonomic"),
                 ("nonholonomic", "residuals", "nonholonomic"))


def column_comment(table: str, name: str, names: list[str]) -> str:
    """What a column is (the ``comment`` attribute of its variable, CF's free text)."""
    if table == "state":
        if name.endswith("_dot") and name.removesuffix("_dot") in names:
            return f"time derivative of {name.removesuffix('_dot')}"
        if name.startswith("lambda_") and name.removeprefix("lambda_").isdigit():
            return "time integral of a constraint multiplier (lambda_dot formulation)"
        return "generalized coordinate"
    return {"input": "generalized input: a force or torque of the model",
            "multipliers": "constraint multiplier (its time derivative for lambda_dot)",
            "holonomic": "holonomic constraint residual H(q)",
            "nonholonomic": "nonholonomic constraint residual N(q, q_dot)"}[table]


def column_variables(tables: list[tuple[str, str, list[str]]],
                     taken: set[str]) -> list[tuple[str, str, int]]:
    """The name of each column's own variable: (table, variable, column index), in
    order. A column's variable is its name, unless that is taken (another column, a
    dataset of the file, or not a valid HDF5 name): then ``<prefix>_<name>`` (``input_x``,
    ``multiplier_lambda_1`` beside the state ``lambda_1``),
    then with ``_`` appended until it is free. ``taken`` is updated."""
    out = []
    for table, _, names in tables:
        for j, name in enumerate(names):
            ok = isinstance(name, str) and name not in ("", ".", "..") and "/" not in name
            var = name if ok else f"{table}_{j}"
            if var in taken:
                var = f"{table}_{var}"
            while var in taken:
                var += "_"
            taken.add(var)
            out.append((table, var, j))
    return out


def write_columns(f: h5py.File) -> None:
    """Layout 1.2: every column of ``/state``, ``/input``, ``/multipliers`` (at the root)
    and of ``/residuals/holonomic``, ``/residuals/nonholonomic`` (in ``/residuals``) a
    variable of its own, with ``units``, ``long_name`` (its name) and ``comment`` (what
    it is), on the ``time`` dimension: an HDF5 virtual dataset mapping that column of
    its table in the same file (no data copied). Written last, from the tables already
    in the file, by the in-memory writer and by the stream alike (the same objects in the
    same order). A file without samples has none."""
    time = f["time"]
    n = time.shape[0]
    if n == 0:
        return
    present = []
    for table, where, prefix in COLUMN_TABLES:
        group = f.get(where) if where else f
        ds = group.get(table) if isinstance(group, h5py.Group) else None
        if isinstance(ds, h5py.Dataset) and ds.ndim == 2 and ds.shape[1] > 0:
            names = [str(_decode(v)) for v in ds.attrs.get("names", [])]
            units = [str(_decode(v)) for v in ds.attrs.get("units", [])]
            present.append((table, where, prefix, ds, names, units or [""] * len(names)))
    taken = {where: set(f[where].keys()) if where else set(f.keys())
             for _, where, *_ in present}
    for table, where, prefix, ds, names, units in present:
        group = f[where] if where else f
        for _, var, j in column_variables([(prefix, where, names)], taken[where]):
            v = _virtual_column(group, var, ds, j, n)
            v.dims[0].attach_scale(time)
            v.attrs["units"] = units[j]
            v.attrs["long_name"] = names[j]
            v.attrs["comment"] = column_comment(table, names[j], names)


def _virtual_column(group: h5py.Group, name: str, table: h5py.Dataset, j: int,
                    n: int) -> h5py.Dataset:
    """Column ``j`` of ``table`` as a virtual dataset ``name`` of ``group`` (source: this
    file, ``.``), created without a modification time like every other object."""
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_obj_track_times(False)
    dcpl.set_fill_value(np.array([np.nan]))
    vspace = h5py.h5s.create_simple((n,))
    src = h5py.h5s.create_simple((n, table.shape[1]))
    src.select_hyperslab((0, j), (n, 1))
    dcpl.set_virtual(vspace, b".", table.name.encode(), src)
    dsid = h5py.h5d.create(group.id, name.encode(), h5py.h5t.IEEE_F64LE, vspace, dcpl=dcpl)
    return h5py.Dataset(dsid)


def attach_scales(group: h5py.Group, ds: h5py.Dataset, name: str, shape: tuple[int, ...],
                  time: h5py.Dataset | None,
                  columns: tuple[str, list[str]] | None = None) -> None:
    """Dimension scales of ``ds``: ``time`` on axis 0 (when the dataset is a time series),
    ``columns`` (scale name, labels) on axis 1 of a table, ``<name>_dim<i>`` indices on
    every other axis (the layout both writers give, docs/output-format.md)."""
    first = 0
    if time is not None:
        ds.dims[0].attach_scale(time)
        first = 1
    for axis in range(first, len(shape)):
        if columns is not None and axis == 1:
            scale = _label_scale(group, columns[0], columns[1])
        else:
            scale = _index_scale(group, f"{name}_dim{axis}", shape[axis])
        ds.dims[axis].attach_scale(scale)


def _label_scale(group: h5py.Group, name: str, labels: list[str]) -> h5py.Dataset:
    """A dimension scale of column names (variable-length UTF-8): the coordinate that
    xarray and netCDF tools show for the column axis of a table."""
    ds = group.create_dataset(name, data=_str_array(labels), track_times=False)
    ds.make_scale(name)
    ds.attrs["long_name"] = f"{name.replace('_', ' ')}s"
    return ds


def _index_scale(group: h5py.Group, name: str, size: int) -> h5py.Dataset:
    """A dimension scale 0 .. size-1 for an axis without names (a 2-D reference)."""
    while name in group:
        name += "_"
    ds = group.create_dataset(name, data=np.arange(size, dtype=np.int64), track_times=False)
    ds.make_scale(name)
    ds.attrs["units"] = "1"
    return ds


def _write_root_attrs(f: h5py.File, traj: Trajectory, attrs: Mapping[str, Any]) -> None:
    json_keys: list[str] = []
    for key, value in attrs.items():
        native = _native_attr(value)
        if native is None:
            f.attrs[key] = _to_json(value)
            json_keys.append(key)
        else:
            f.attrs[key] = native
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["complete"] = np.bool_(bool(traj.complete))
    f.attrs["failure"] = "" if traj.failure is None else _to_json(traj.failure)
    f.attrs["stats"] = _to_json(traj.stats)
    f.attrs["metadata"] = _to_json(traj.metadata)
    f.attrs["json_attrs"] = _str_array(json_keys)


def _dataset(group: h5py.Group, name: str, data: np.ndarray) -> h5py.Dataset:
    if data.dtype == object or data.dtype.kind in "OUSV":
        raise ValueError(
            f"dataset {group.name.rstrip('/')}/{name}: need a numeric array, got dtype {data.dtype}"
        )
    kwargs: dict[str, Any] = {"track_times": False}
    if data.ndim >= 1 and data.size > 0:
        kwargs.update(
            chunks=_chunk_shape(data.shape, data.dtype.itemsize),
            compression="gzip",
            compression_opts=_GZIP_LEVEL,
            shuffle=True,
        )
    return group.create_dataset(name, data=np.ascontiguousarray(data), **kwargs)


def _chunk_shape(shape: tuple[int, ...], itemsize: int) -> tuple[int, ...]:
    """Chunks hold whole rows (all columns of a range of time steps): a pure
    function of shape and dtype, so chunking never depends on anything else."""
    row_bytes = itemsize * math.prod(shape[1:])
    rows = max(1, min(shape[0], _CHUNK_BYTES // max(row_bytes, 1)))
    return (rows, *shape[1:])


def _group(parent: h5py.Group, name: str) -> h5py.Group:
    """A group without modification times and with link creation order tracked
    (so ``/reference`` reads back in the order it was written)."""
    gcpl = h5py.h5p.create(h5py.h5p.GROUP_CREATE)
    gcpl.set_obj_track_times(False)
    gcpl.set_link_creation_order(h5py.h5p.CRT_ORDER_TRACKED | h5py.h5p.CRT_ORDER_INDEXED)
    gid = h5py.h5g.create(parent.id, name.encode(), gcpl=gcpl)
    return h5py.Group(gid)


def _str_array(items: list[str]) -> np.ndarray:
    return np.array([str(s) for s in items], dtype=_STR)


def _native_attr(value: Any) -> Any:
    """The HDF5-native form of an attribute value, or None if it must go as JSON."""
    if isinstance(value, str):
        return value
    if isinstance(value, bool | np.bool_):
        return np.bool_(value)
    if isinstance(value, int | np.integer):
        if -(2**63) <= int(value) < 2**63:
            return np.int64(value)
        return None
    if isinstance(value, float | np.floating):
        return np.float64(value)
    if isinstance(value, np.ndarray) and value.dtype.kind in "biuf" and value.ndim >= 1:
        return value
    return None


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, set | frozenset):
        return sorted(obj, key=repr)
    isoformat = getattr(obj, "isoformat", None)
    if callable(isoformat):
        return isoformat()
    raise TypeError(f"cannot store {type(obj).__name__} value {obj!r} as JSON")


def _to_json(value: Any) -> str:
    # Non-finite floats come out as NaN/Infinity, which Python's json reads back.
    return json.dumps(value, default=_json_default, ensure_ascii=False)


def _validate(traj: Trajectory) -> None:
    t = np.asarray(traj.t)
    if t.ndim != 1:
        raise ValueError(f"Trajectory.t must be 1-D, got shape {t.shape}")
    n = t.shape[0]

    def table(field: str, data: Any, names_field: str) -> None:
        arr = np.asarray(data)
        names = getattr(traj, names_field)
        if arr.ndim != 2 or arr.shape != (n, len(names)):
            raise ValueError(
                f"Trajectory.{field} must have shape (len(t), len({names_field})) = "
                f"({n}, {len(names)}), got {arr.shape}"
            )
        _check_names(names_field, names)

    table("state", traj.state, "state_names")
    if len(traj.state_units) != len(traj.state_names):
        raise ValueError(
            f"Trajectory.state_units has {len(traj.state_units)} entries for "
            f"{len(traj.state_names)} states"
        )
    table("inputs", traj.inputs, "input_names")
    for units, names in (("input_units", "input_names"), ("multiplier_units", "multiplier_names"),
                         ("holonomic_units", "holonomic_names"),
                         ("nonholonomic_units", "nonholonomic_names")):
        given = getattr(traj, units)
        if given and len(given) != len(getattr(traj, names)):
            raise ValueError(f"Trajectory.{units} has {len(given)} entries for "
                             f"{len(getattr(traj, names))} {names.removesuffix('_names')}s")
    if traj.multipliers is not None:
        table("multipliers", traj.multipliers, "multiplier_names")
    if traj.residuals_holonomic is not None:
        table("residuals_holonomic", traj.residuals_holonomic, "holonomic_names")
    if traj.residuals_nonholonomic is not None:
        table("residuals_nonholonomic", traj.residuals_nonholonomic, "nonholonomic_names")
    if traj.energy is not None:
        energy = np.asarray(traj.energy)
        if energy.ndim < 1 or energy.shape[0] != n:
            raise ValueError(f"Trajectory.energy must have len(t) = {n} rows, got {energy.shape}")
    for name in traj.reference:
        if not isinstance(name, str) or not name or "/" in name or name in (".", ".."):
            raise ValueError(
                f"Trajectory.reference key {name!r} is not a valid HDF5 name "
                "(non-empty, no '/', not '.' or '..')"
            )


def _check_names(label: str, names: list[str]) -> None:
    seen: set[str] = set()
    for name in names:
        if not isinstance(name, str):
            raise ValueError(f"Trajectory.{label}: names must be strings, got {name!r}")
        if name in seen:
            raise ValueError(f"Trajectory.{label}: duplicate name {name!r}")
        seen.add(name)


# --------------------------------------------------------------------------- read


def read_trajectory(path: str | os.PathLike[str]) -> tuple[Trajectory, dict[str, Any]]:
    """Read a file written by :func:`write_trajectory`.

    Returns
    -------
    (trajectory, attrs)
        ``trajectory`` carries the arrays, names, units, ``stats``, ``complete``,
        ``failure`` and ``metadata``; ``attrs`` is the caller's root attributes as
        passed to :func:`write_trajectory` (numpy scalars turned into Python
        scalars, JSON-encoded values decoded), without the writer's reserved keys.

    Raises
    ------
    ValueError
        If the file's ``format_version`` has a different major version.
    """
    check_trajectory_file(path)  # layout, sizes, links: before anything is read
    with h5py.File(path, "r") as f:
        _check_version(f, path)
        trajectory = _read_body(f)
        attrs = _read_root_attrs(f, trajectory)
    return trajectory, attrs


def _check_version(f: h5py.File, path: Any) -> None:
    version = f.attrs.get("format_version")
    if version is None:
        raise ValueError(f"{os.fspath(path)}: not a dde result file (no format_version attribute)")
    version = _decode(version)
    major = str(version).split(".", 1)[0]
    if major != FORMAT_VERSION.split(".", 1)[0]:
        raise ValueError(
            f"{os.fspath(path)}: format_version {version} is not readable by this reader "
            f"(reads {FORMAT_VERSION.split('.', 1)[0]}.x)"
        )


def _read_body(f: h5py.File) -> Trajectory:
    def names(ds: h5py.Dataset, key: str = "names") -> list[str]:
        return [str(_decode(s)) for s in ds.attrs.get(key, [])]

    def optional(name: str) -> h5py.Dataset | None:
        obj = f.get(name)
        return obj if isinstance(obj, h5py.Dataset) else None

    state = f["state"]
    inputs = f["input"]
    multipliers = optional("multipliers")
    holonomic = optional("residuals/holonomic")
    nonholonomic = optional("residuals/nonholonomic")
    energy = optional("energy")
    work_in, work_diss = optional("work/input"), optional("work/dissipated")
    reference: dict[str, np.ndarray] = {}
    reference_units: dict[str, str] = {}
    if isinstance(f.get("reference"), h5py.Group):
        for name, obj in f["reference"].items():
            if isinstance(obj, h5py.Dataset) and not h5py.h5ds.is_scale(obj.id):
                reference[name] = obj[()]
                reference_units[name] = str(_decode(obj.attrs.get("units", "")))

    def units(ds: h5py.Dataset | None) -> list[str]:  # absent in layout 1.0 files
        return [] if ds is None or "units" not in ds.attrs else names(ds, "units")

    return Trajectory(
        t=f["time"][()],
        state=state[()],
        state_names=names(state),
        state_units=names(state, "units"),
        inputs=inputs[()],
        input_names=names(inputs),
        multipliers=None if multipliers is None else multipliers[()],
        multiplier_names=[] if multipliers is None else names(multipliers),
        residuals_holonomic=None if holonomic is None else holonomic[()],
        holonomic_names=[] if holonomic is None else names(holonomic),
        residuals_nonholonomic=None if nonholonomic is None else nonholonomic[()],
        nonholonomic_names=[] if nonholonomic is None else names(nonholonomic),
        energy=None if energy is None else energy[()],
        work_input=None if work_in is None else work_in[()],
        work_dissipated=None if work_diss is None else work_diss[()],
        reference=reference,
        input_units=units(inputs),
        multiplier_units=units(multipliers),
        holonomic_units=units(holonomic),
        nonholonomic_units=units(nonholonomic),
        reference_units=reference_units,
    )


def _read_root_attrs(f: h5py.File, traj: Trajectory) -> dict[str, Any]:
    raw = {key: f.attrs[key] for key in f.attrs}
    json_keys = {str(_decode(k)) for k in raw.get("json_attrs", [])}
    traj.complete = bool(raw.get("complete", True))
    failure = str(_decode(raw.get("failure", "")))
    traj.failure = json.loads(failure) if failure else None
    traj.stats = json.loads(str(_decode(raw.get("stats", "{}"))))
    traj.metadata = json.loads(str(_decode(raw.get("metadata", "{}"))))
    attrs: dict[str, Any] = {}
    for key, value in raw.items():
        if key in RESERVED_ATTRS:
            continue
        value = _decode(value)
        attrs[key] = json.loads(value) if key in json_keys else value
    return attrs


def _decode(value: Any) -> Any:
    """numpy scalars → Python scalars, bytes → str; arrays stay arrays."""
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.generic):
        value = value.item()
        return value.decode("utf-8") if isinstance(value, bytes) else value
    return value


# --------------------------------------------------------------------------- pandas


def trajectory_frame(path: str | os.PathLike[str]):
    """The time series of a result file as a DataFrame indexed by ``time`` (s).

    Columns, in order: states, inputs, multipliers, holonomic then nonholonomic
    residuals (each by its name), ``energy``, the work integrals ``work_input`` and
    ``work_dissipated`` (when stored), and every reference series whose first axis is
    time (``name``, or ``name[j]`` for multi-column references). A name that already
    labels an earlier column is qualified with its dataset (``input/x``). The root
    attributes (see :func:`read_trajectory`) and ``complete`` are copied to
    ``DataFrame.attrs``.
    """
    return frame_of(*read_trajectory(path))


def frame_of(traj: Trajectory, attrs: Mapping[str, Any] | None = None):
    """:func:`trajectory_frame` of a trajectory in memory (``attrs`` into
    ``DataFrame.attrs``)."""
    import pandas as pd

    attrs = dict(attrs or {})
    n = len(traj.t)
    columns: dict[str, np.ndarray] = {}

    def add(where: str, names: list[str], data: np.ndarray | None) -> None:
        if data is None:
            return
        for j, name in enumerate(names):
            key = name if name not in columns else f"{where}/{name}"
            columns[key] = data[:, j]

    add("state", traj.state_names, traj.state)
    add("input", traj.input_names, traj.inputs)
    add("multipliers", traj.multiplier_names, traj.multipliers)
    add("residuals/holonomic", traj.holonomic_names, traj.residuals_holonomic)
    add("residuals/nonholonomic", traj.nonholonomic_names, traj.residuals_nonholonomic)

    def add_series(where: str, name: str, data: np.ndarray) -> None:
        if data.ndim < 1 or data.shape[0] != n:
            return
        flat = data.reshape(n, -1)
        labels = [name] if data.ndim == 1 else [f"{name}[{j}]" for j in range(flat.shape[1])]
        for j, label in enumerate(labels):
            key = label if label not in columns else f"{where}/{label}"
            columns[key] = flat[:, j]

    if traj.energy is not None:
        add_series("energy", "energy", np.asarray(traj.energy))
    for key in ("work_input", "work_dissipated"):
        if getattr(traj, key) is not None:
            add_series(key, key, np.asarray(getattr(traj, key)))
    for name, value in traj.reference.items():
        add_series("reference", name, np.asarray(value))

    frame = pd.DataFrame(columns, index=pd.Index(traj.t, name="time"))
    frame.attrs.update(attrs)
    frame.attrs["complete"] = traj.complete
    return frame


# --------------------------------------------------------------------------- xarray


XARRAY_HINT = "pip install 'dde[xarray]' (or pip install xarray h5netcdf)"


def trajectory_dataset(path: str | os.PathLike[str]):
    """The result file as one ``xarray.Dataset`` (needs the ``xarray`` extra): the
    root tables and the groups' series merged (:func:`dataset_of`)."""
    return dataset_of(*read_trajectory(path))


def dataset_of(traj: Trajectory, attrs: Mapping[str, Any] | None = None):
    """One ``xarray.Dataset`` of a trajectory, laid out as the HDF5 file is: every column
    a variable of its own with ``units``, ``long_name`` and ``comment`` (``ds["x"]``,
    ``ds["tau_theta"]``, a residual ``ds["roll_x"]``; a name already taken gets its
    table's prefix, :func:`column_variables`), so ``ds["x"].plot()`` labels ``x [m]``;
    beside them the tables ``state`` (time, state_name), ``input``, ``multipliers``,
    ``residual_holonomic``, ``residual_nonholonomic`` with their column labels and
    per-column units as coordinates (``state_unit`` on ``state_name``, ...), the series
    ``energy``, ``work_input``, ``work_dissipated`` and ``reference_<name>``, each with
    ``units`` and ``long_name``; the root attributes (JSON values as JSON text) and
    ``complete`` in ``Dataset.attrs``.
    """
    try:
        import xarray as xr
    except ModuleNotFoundError:
        raise ModuleNotFoundError(f"Result.to_xarray needs xarray: {XARRAY_HINT}") from None

    n = len(traj.t)
    time_attrs = {"units": "s", "long_name": "simulated time"}
    coords: dict[str, Any] = {"time": ("time", np.asarray(traj.t), time_attrs)}
    data: dict[str, Any] = {}

    tables = []

    def table(var: str, dim: str, values: np.ndarray | None, names: list[str],
              units: list[str], kind: str, prefix: str) -> None:
        if values is None:
            return
        units = list(units) if units else [""] * len(names)
        coords[dim] = (dim, np.array(names, dtype=object))
        coords[f"{dim.removesuffix('_name')}_unit"] = (dim, np.array(units, dtype=object))
        # the table's units are per column (the coordinate <dim>_unit): no list attribute,
        # which a plot would print whole
        data[var] = (("time", dim), np.asarray(values, dtype=np.float64),
                     {"long_name": f"{var.replace('_', ' ')} (columns: {dim}, units: "
                                   f"{dim.removesuffix('_name')}_unit)"})
        tables.append((kind, prefix, names, units, np.asarray(values, dtype=np.float64)))

    table("state", "state_name", traj.state, traj.state_names, traj.state_units,
          "state", "state")
    table("input", "input_name", traj.inputs, traj.input_names, traj.input_units,
          "input", "input")
    table("multipliers", "multiplier_name", traj.multipliers, traj.multiplier_names,
          traj.multiplier_units, "multipliers", "multiplier")
    table("residual_holonomic", "holonomic_name", traj.residuals_holonomic,
          traj.holonomic_names, traj.holonomic_units, "holonomic", "holonomic")
    table("residual_nonholonomic", "nonholonomic_name", traj.residuals_nonholonomic,
          traj.nonholonomic_names, traj.nonholonomic_units, "nonholonomic", "nonholonomic")
    for var, values, long_name in (
            ("energy", traj.energy, "total energy T + U"),
            ("work_input", traj.work_input, "work of the generalized inputs"),
            ("work_dissipated", traj.work_dissipated, "energy dissipated")):
        if values is not None:
            data[var] = ("time", np.asarray(values, dtype=np.float64),
                         {"units": "J", "long_name": long_name})
    for name, value in traj.reference.items():
        arr = np.asarray(value)
        dims = [f"reference_{name}_dim{i}" for i in range(arr.ndim)]
        if arr.ndim >= 1 and arr.shape[0] == n:
            dims[0] = "time"
        data[f"reference_{name}"] = (dims, arr, {"units": traj.reference_units.get(name, ""),
                                                 "long_name": name})
    # every column a variable of its own (CF style, as layout 1.2's files): "x" [m], ...
    taken = set(data) | set(coords)
    for kind, prefix, names, units, values in tables:
        for _, var, j in column_variables([(prefix, "", names)], taken):
            data[var] = ("time", values[:, j], {
                "units": units[j], "long_name": names[j],
                "comment": column_comment(kind, names[j], names)})

    out = {}  # netCDF attribute types: booleans as 0/1, dicts and lists as JSON text
    for key, value in dict(attrs or {}).items():
        native = _native_attr(value)
        out[key] = (_to_json(value) if native is None else
                    int(native) if isinstance(native, np.bool_) else native)
    out["complete"] = int(bool(traj.complete))
    return xr.Dataset(data, coords=coords, attrs=out)

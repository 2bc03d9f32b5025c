"""The trajectory streamed into its HDF5 file while it is integrated (issue 34).

``simulate(exp, sink=TrajectoryStream(path))`` hands every chunk of samples it keeps to
the stream, which appends it to the datasets of ``<path>.partial`` (the layout of
:func:`dde.io.hdf5.write_trajectory`, docs/output-format.md): a run's memory is a
chunk's, whatever its horizon. The stream returns a :class:`StoredTrajectory`, whose
arrays are read back from the file when asked for (a column, a block of samples, or a
whole array); :func:`publish_stream` writes the root attributes and renames the file
into place. The summary checks (largest residuals, energy drift and balance) are
accumulated on the fly (:class:`dde.io.summary.SummaryChecks`).

Same file as an in-memory run: every dataset has the same values (to the last bit),
dtype, shape, chunks, filters, attributes and dimension scales, for a complete run
(``tests/io/test_stream.py``). Each dataset is created at the run's planned length as
its largest shape (``maxshape``, the in-memory writer's shape) and grows chunk by
chunk; a failed run's file keeps that ``maxshape`` (and, when it ends within its first
HDF5 chunk, the chunk shape of the planned length): its values are the same.

``run_stream(folder)`` is the runner's stream: its file lives in a hidden temporary
folder beside the destination (``.<name>.tmp-XXXXXXXX``, debris of a killed run that
the next run of that destination removes), and the folder goes when the run ends.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from dde.io import hdf5
from dde.io.hdf5 import (
    _GZIP_LEVEL,
    RESERVED_ATTRS,
    _chunk_shape,
    _group,
    _label_scale,
    _str_array,
    _validate,
    attach_scales,
)
from dde.io.summary import SummaryChecks
from dde.simulate.trajectory import ROW_FIELDS, Trajectory

__all__ = ["StoredTrajectory", "TrajectoryStream", "publish_stream",
           "is_streamed"]

# dataset path of each per-sample field, in the writer's order
PATHS = {"t": "time", "state": "state", "inputs": "input", "multipliers": "multipliers",
         "residuals_holonomic": "residuals/holonomic",
         "residuals_nonholonomic": "residuals/nonholonomic", "energy": "energy",
         "work_input": "work/input", "work_dissipated": "work/dissipated"}
BLOCK_ROWS = 1 << 16  # samples read back at a time (StoredTrajectory.blocks)
MDC_BYTES = 4 << 20  # HDF5 metadata cache of a stream


class TrajectoryStream:
    """A :class:`~dde.simulate.trajectory.TrajectorySink` writing ``<path>.partial``.

    The file is created with the first chunk (a run that never produces one leaves
    nothing); :meth:`finish` closes it and returns the :class:`StoredTrajectory` on it,
    :meth:`abort` removes it."""

    def __init__(self, path: str | os.PathLike[str]):
        self.path = Path(path)
        self.partial = self.path.with_name(self.path.name + ".partial")
        self.rows = 0  # planned samples: each dataset's maxshape
        self.n = 0  # samples written
        self.checks = SummaryChecks()
        self._f: h5py.File | None = None
        self._ds: dict[str, h5py.Dataset] = {}
        self._deferred: list = []  # datasets without columns: written at the end
        self._first: Trajectory | None = None

    def plan(self, rows: int) -> None:
        self.rows = int(rows)

    def append(self, chunk: Trajectory) -> None:
        if self._f is None:
            self._begin(chunk)
        n0, n1 = self.n, self.n + len(chunk.t)
        if n1 > self.rows:  # never with simulate: it plans the samples it keeps at most
            raise ValueError(f"{self.partial}: {n1} samples, more than the {self.rows} "
                             "planned")
        for field, ds in self._ds.items():
            data = getattr(chunk, field) if field in PATHS else chunk.reference[field]
            ds.resize(n1, axis=0)
            ds[n0:n1] = np.ascontiguousarray(np.asarray(data, dtype=ds.dtype))
        self.n = n1
        self.checks.update(chunk)

    def finish(self, stats: dict, complete: bool, failure: dict | None) -> StoredTrajectory:
        if self._f is None:
            raise ValueError("no samples were streamed")
        try:
            time = self._f["time"]
            for group, name, shape, scale, labels in self._deferred:
                # as the in-memory writer stores an empty table: contiguous, no filters
                ds = group.create_dataset(name, shape=(self.n, *shape), dtype=np.float64,
                                          track_times=False)
                ds.dims[0].attach_scale(time)
                ds.dims[1].attach_scale(_label_scale(group, scale, labels))
                _table_attrs(ds, *self._deferred_attrs[name])
            hdf5.write_columns(self._f)  # layout 1.2: last, as the in-memory writer does
        finally:
            self._f.close()
            self._f = None
        traj = StoredTrajectory(self.partial, self._first, self.n, self.checks)
        traj.stats, traj.complete, traj.failure = stats, complete, failure
        return traj

    def abort(self) -> None:
        if self._f is not None:
            with contextlib.suppress(Exception):
                self._f.close()
            self._f = None
        self.partial.unlink(missing_ok=True)

    # ----------------------------------------------------------------------- layout

    def _begin(self, first: Trajectory) -> None:
        """The layout of :func:`dde.io.hdf5._write_body`, object by object in its
        order, each per-sample dataset empty with maxshape the planned rows."""
        _validate(first)
        self._first = first
        self._deferred_attrs: dict[str, tuple[list[str], list[str]]] = {}
        self.partial.parent.mkdir(parents=True, exist_ok=True)
        f = self._f = h5py.File(self.partial, "w")
        # HDF5's metadata cache grows to 32 MB by default while datasets grow: a few MB
        # serve appends (memory only, the file is the same)
        mdc = f.id.get_mdc_config()
        mdc.set_initial_size, mdc.initial_size = True, 1 << 20
        mdc.max_size, mdc.min_size = MDC_BYTES, 1 << 20
        f.id.set_mdc_config(mdc)
        rows = max(self.rows, len(first.t))
        self.rows = rows
        ds = self._dataset(f, "t", "time", first.t, np.float64, rows)
        ds.make_scale("time")
        ds.attrs["units"] = "s"
        ds.attrs["long_name"] = "simulated time"
        time = ds

        def series(group, field, name, data, dtype=np.float64, columns=None):
            arr = np.asarray(data) if dtype is None else np.asarray(data, dtype=dtype)
            if arr.ndim >= 1 and 0 in arr.shape[1:]:  # no columns: written by finish
                return None
            ds = self._dataset(group, field, name, arr, arr.dtype, rows)
            attach_scales(group, ds, name, arr.shape, time, columns)
            return ds

        def table(group, field, name, data, scale, names, units):
            arr = np.asarray(data, dtype=np.float64)
            ds = series(group, field, name, arr, columns=(scale, names))
            if ds is None:
                self._deferred.append((group, name, arr.shape[1:], scale, names))
                self._deferred_attrs[name] = (names, units)
                return
            _table_attrs(ds, names, units)

        table(f, "state", "state", first.state, "state_name", first.state_names,
              first.state_units)
        table(f, "inputs", "input", first.inputs, "input_name", first.input_names,
              first.input_units)
        if first.multipliers is not None:
            table(f, "multipliers", "multipliers", first.multipliers, "multiplier_name",
                  first.multiplier_names, first.multiplier_units)
        if first.residuals_holonomic is not None or first.residuals_nonholonomic is not None:
            group = _group(f, "residuals")
            if first.residuals_holonomic is not None:
                table(group, "residuals_holonomic", "holonomic", first.residuals_holonomic,
                      "holonomic_name", first.holonomic_names, first.holonomic_units)
            if first.residuals_nonholonomic is not None:
                table(group, "residuals_nonholonomic", "nonholonomic",
                      first.residuals_nonholonomic, "nonholonomic_name",
                      first.nonholonomic_names, first.nonholonomic_units)
        if first.energy is not None:
            ds = series(f, "energy", "energy", first.energy)
            ds.attrs["units"] = "J"
            ds.attrs["long_name"] = "total energy T + U"
        if first.work_input is not None and first.work_dissipated is not None:
            group = _group(f, "work")
            ds = series(group, "work_input", "input", first.work_input)
            ds.attrs["units"] = "J"
            ds.attrs["long_name"] = "work of the generalized inputs"
            ds = series(group, "work_dissipated", "dissipated", first.work_dissipated)
            ds.attrs["units"] = "J"
            ds.attrs["long_name"] = "energy dissipated"
        if first.reference:
            group = _group(f, "reference")
            for name, value in first.reference.items():
                arr = np.asarray(value)
                if arr.ndim < 1 or 0 in arr.shape[1:]:
                    raise ValueError(f"reference {name!r} of shape {arr.shape} is not a "
                                     "series of samples: it cannot be streamed")
                ds = series(group, name, name, arr, dtype=None)
                ds.attrs["units"] = str(first.reference_units.get(name, ""))
                ds.attrs["long_name"] = name

    def _dataset(self, group, field: str, name: str, arr: np.ndarray, dtype,
                 rows: int) -> h5py.Dataset:
        if np.dtype(dtype) == object or np.dtype(dtype).kind in "OUSV":
            raise ValueError(f"dataset {group.name.rstrip('/')}/{name}: need a numeric "
                             f"array, got dtype {dtype}")
        shape = (rows, *arr.shape[1:])
        ds = group.create_dataset(
            name, shape=(0, *arr.shape[1:]), maxshape=shape, dtype=dtype,
            chunks=_chunk_shape(shape, np.dtype(dtype).itemsize), compression="gzip",
            compression_opts=_GZIP_LEVEL, shuffle=True, track_times=False)
        self._ds[field] = ds
        return ds


def _table_attrs(ds: h5py.Dataset, names: list[str], units: list[str]) -> None:
    ds.attrs["names"] = _str_array(names)
    ds.attrs["units"] = _str_array(units if units else [""] * len(names))


class _LazyReference(Mapping):
    """``StoredTrajectory.reference``: each series read from the file when asked for."""

    def __init__(self, traj: StoredTrajectory, names: list[str]):
        self._traj, self._names = traj, list(names)

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._names:
            raise KeyError(name)
        with self._traj._open() as f:
            return f["reference"][name][()]

    def __iter__(self):
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


class StoredTrajectory(Trajectory):
    """A :class:`Trajectory` whose per-sample arrays live in an HDF5 file (streamed, or
    published: :attr:`path` follows the file) and are read when asked for: a whole array
    (``traj.state``), one column (``traj.column("x")``), or
    a block of samples as an in-memory trajectory (``traj.block(a, b)``,
    ``traj.blocks()``). Only the time vector is kept in memory. Names, units, stats,
    ``complete``, ``failure`` and ``metadata`` are plain attributes, as on a Trajectory.
    """

    def __init__(self, path: Path, layout: Trajectory, n: int,
                 checks: SummaryChecks | None = None):
        # not Trajectory.__init__: the per-sample fields are properties here
        self.path = Path(path)
        self._n = int(n)
        self._t: np.ndarray | None = None
        self._present = {f for f in ROW_FIELDS if getattr(layout, f) is not None}
        self.checks = checks
        for name in ("state_names", "state_units", "input_names", "multiplier_names",
                     "holonomic_names", "nonholonomic_names", "input_units",
                     "multiplier_units", "holonomic_units", "nonholonomic_units"):
            object.__setattr__(self, name, list(getattr(layout, name)))
        self.reference_units = dict(layout.reference_units)
        self._reference_layout = {k: (np.asarray(v).shape[1:], np.asarray(v).dtype)
                                  for k, v in layout.reference.items()}
        self.reference = _LazyReference(self, list(layout.reference))
        self.metadata = dict(layout.metadata)
        self.stats: dict[str, Any] = {}
        self.complete = True
        self.failure: dict[str, Any] | None = None

    def __repr__(self) -> str:
        return f"StoredTrajectory({os.fspath(self.path)!r}, {self._n} samples)"

    def moved(self, old: Path, new: Path) -> None:
        """Its file moved with the folder ``old`` (a staging folder) to ``new`` (the
        published result): read it there."""
        if self.path.is_relative_to(old):
            self.path = Path(new) / self.path.relative_to(old)

    __eq__ = object.__eq__
    __hash__ = object.__hash__

    @contextlib.contextmanager
    def _open(self) -> Iterator[h5py.File]:
        with h5py.File(self.path, "r") as f:
            yield f

    def _read(self, field: str, rows: slice | None = None, j: int | None = None):
        if field not in self._present:
            return None
        with self._open() as f:
            ds = f[PATHS[field]]
            if rows is None and j is None:
                return ds[()]
            sel = (slice(None) if rows is None else rows,) + (() if j is None else (j,))
            return ds[sel]

    def __len__(self) -> int:
        return self._n

    @property
    def t(self) -> np.ndarray:  # kept: every reader wants it
        if self._t is None:
            self._t = self._read("t")
        return self._t

    state = property(lambda self: self._read("state"))
    inputs = property(lambda self: self._read("inputs"))
    multipliers = property(lambda self: self._read("multipliers"))
    residuals_holonomic = property(lambda self: self._read("residuals_holonomic"))
    residuals_nonholonomic = property(lambda self: self._read("residuals_nonholonomic"))
    energy = property(lambda self: self._read("energy"))
    work_input = property(lambda self: self._read("work_input"))
    work_dissipated = property(lambda self: self._read("work_dissipated"))

    def column(self, name: str) -> np.ndarray:
        for field, names in (("state", self.state_names), ("inputs", self.input_names),
                             ("multipliers", self.multiplier_names)):
            if field in self._present and name in names:
                return self._read(field, None, names.index(name))
        if name in self.reference:
            return self.reference[name]
        raise KeyError(
            f"no series {name!r}; states: {self.state_names}, inputs: {self.input_names}")

    def final_state(self) -> dict[str, float]:
        last = self._read("state", slice(self._n - 1, self._n))[0]
        return {n: float(v) for n, v in zip(self.state_names, last, strict=True)}

    def reference_layout(self) -> dict[str, tuple[tuple, np.dtype]]:
        return {k: ((self._n, *shape), dtype)
                for k, (shape, dtype) in self._reference_layout.items()}

    def block(self, a: int, b: int) -> Trajectory:
        """Samples ``a`` to ``b`` (exclusive), read into an in-memory Trajectory."""
        a, b, _ = slice(a, b).indices(self._n)
        b = max(a, b)
        with self._open() as f:
            rows = {field: (f[PATHS[field]][a:b] if field in self._present else None)
                    for field in ROW_FIELDS}
            ref = {k: f["reference"][k][a:b] for k in self.reference}
        return Trajectory(
            **rows, state_names=list(self.state_names), state_units=list(self.state_units),
            input_names=list(self.input_names), multiplier_names=list(self.multiplier_names),
            holonomic_names=list(self.holonomic_names),
            nonholonomic_names=list(self.nonholonomic_names), reference=ref,
            stats=self.stats, complete=self.complete, failure=self.failure,
            metadata=self.metadata, input_units=list(self.input_units),
            multiplier_units=list(self.multiplier_units),
            holonomic_units=list(self.holonomic_units),
            nonholonomic_units=list(self.nonholonomic_units),
            reference_units=dict(self.reference_units))

    def blocks(self, rows: int = BLOCK_ROWS) -> Iterator[Trajectory]:
        for a in range(0, self._n, rows):
            yield self.block(a, min(a + rows, self._n))

    def take(self, idx: np.ndarray) -> Trajectory:
        """The samples ``idx`` (increasing indices), read a block at a time."""
        idx = np.asarray(idx, dtype=np.int64)
        parts = []
        for a in range(0, self._n, BLOCK_ROWS):
            sel = idx[(idx >= a) & (idx < a + BLOCK_ROWS)]
            if len(sel):
                parts.append(self.block(a, min(a + BLOCK_ROWS, self._n)).take(sel - a))
        first = parts[0]
        rows = {f: None if getattr(first, f) is None else np.concatenate(
            [getattr(q, f) for q in parts]) for f in ROW_FIELDS}
        ref = {k: np.concatenate([q.reference[k] for q in parts]) for k in first.reference}
        return dataclasses.replace(first, **rows, reference=ref)

    def load(self) -> Trajectory:
        """Every array in memory: a plain :class:`Trajectory`."""
        return self.block(0, self._n)


def is_streamed(traj: Any) -> bool:
    return isinstance(traj, StoredTrajectory)


def publish_stream(path: str | os.PathLike[str], traj: StoredTrajectory,
                   attrs: Mapping[str, Any]) -> Path:
    """The root attributes of :func:`dde.io.hdf5.write_trajectory` (the runner's
    ``attrs`` and the writer's own: complete, failure, stats, metadata, ...) written into
    the streamed file, which is then renamed to ``path`` (``traj.path`` follows it)."""
    path = Path(path)
    clash = sorted(set(attrs) & set(RESERVED_ATTRS))
    if clash:
        raise ValueError(f"attrs may not use the reserved root attribute(s) {clash}; "
                         f"reserved: {list(RESERVED_ATTRS)}")
    for key in attrs:
        if not isinstance(key, str) or not key:
            raise ValueError(f"attribute names must be non-empty strings, got {key!r}")
    with h5py.File(traj.path, "r+") as f:
        hdf5._write_root_attrs(f, traj, attrs)  # the writer's own (looked up at the call)
    os.replace(traj.path, path)
    traj.path = path
    return path

"""A trajectory file checked before it is read: layout (docs/output-format.md), sizes and
links, from metadata only (docs/reliability.md, "Hardened readers").

``dde show``, the figures and ``Result`` read files that may come from anywhere, so
:func:`check_trajectory_file` refuses, with a :class:`TrajectoryFileError` (a
``ValueError``: exit 2) naming the dataset or attribute,

- a path that is not a regular file;
- soft and external links (never followed: they could point out of the file, to
  another file or back into a loop), external raw storage (``/etc/passwd`` as a
  dataset's bytes) and virtual datasets other than layout 1.2's per-column variables
  (each a column of a plain dataset of the same file);
- a dataset whose full size (shape × item size, known without reading: a gzip bomb or a
  sparse 10 GB dataset decompresses to exactly that) exceeds ``MAX_DATASET_BYTES``, a
  chunk above ``MAX_CHUNK_BYTES``, an attribute above ``MAX_ATTR_BYTES``, more than
  ``MAX_OBJECTS`` objects or ``MAX_DEPTH`` levels of groups;
- the layout broken: ``/time`` not a 1-D float array of finite, non-decreasing
  times, ``/state`` and ``/input`` not 2-D float arrays with one row per time, a
  ``names`` attribute of another length than the columns, optional series
  (multipliers, residuals, energy, work) with another number of rows, JSON attributes
  nested deeper than ``MAX_JSON_DEPTH``.
"""

from __future__ import annotations

import os
import stat
import time
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from h5py import h5a, h5t

MAX_DATASET_BYTES = 2_000_000_000
MAX_CHUNK_BYTES = 64_000_000
MAX_ATTR_BYTES = 16_000_000
MAX_OBJECTS = 10_000
MAX_DEPTH = 8
MAX_JSON_DEPTH = 32
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


class TrajectoryFileError(ValueError):
    """The file is not a readable dde trajectory (``where`` names the object)."""

    def __init__(self, where: str, message: str):
        self.where = where
        super().__init__(f"{where}: {message}" if where else message)


SETTLED_NS = 2_000_000_000
"""A file whose last change is this old when it passes is remembered as passed (until
its size or times move): a file's times move in ticks of milliseconds, so a change
right after a check could keep them; two seconds later, any change moves them."""
MAX_REMEMBERED = 4096
_PASSED: dict[tuple[int, int], tuple[int, int, int]] = {}  # (device, inode) -> stat


def check_trajectory_file(path: str | os.PathLike[str]) -> None:
    """Raise :class:`TrajectoryFileError` unless ``path`` is safe to read in full.

    A file that passed in this process and has not changed since (same inode, size,
    modification and status-change times) is not walked again: the figures of
    ``dde reproduce`` and ``Result`` read one file several times, and the walk is most
    of a read (50 ms for a 13-coordinate result)."""
    p = Path(path)
    try:
        st = p.stat()
    except OSError as exc:
        raise TrajectoryFileError("", f"cannot open {p}: {exc.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise TrajectoryFileError("", f"{p} is not a regular file")
    inode, seen = (st.st_dev, st.st_ino), (st.st_size, st.st_mtime_ns, st.st_ctime_ns)
    if _PASSED.get(inode) == seen:
        return
    _check_file(p)
    if time.time_ns() - max(st.st_mtime_ns, st.st_ctime_ns) >= SETTLED_NS:
        if len(_PASSED) >= MAX_REMEMBERED:
            _PASSED.clear()
        _PASSED[inode] = seen


def _check_file(p: Path) -> None:
    """The check itself: the signature, then every object, attribute and the layout."""
    try:
        with open(p, "rb") as fh:
            head = fh.read(8)
    except OSError as exc:
        raise TrajectoryFileError("", f"cannot read {p}: {exc.strerror}") from None
    if head != HDF5_SIGNATURE:
        raise TrajectoryFileError("", f"{p} is not an HDF5 file")
    try:
        with h5py.File(p, "r") as f:
            _check_attrs(f, "/")
            virtual: list = []
            _walk(f, "", 0, [0], virtual)
            _check_layout(f)
            _check_virtual(virtual)
    except TrajectoryFileError:
        raise
    except (OSError, KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise TrajectoryFileError("", f"unreadable HDF5 ({type(exc).__name__}: "
                                  f"{' '.join(str(exc).split())[:200]})") from None


def _walk(group: h5py.Group, prefix: str, depth: int, count: list[int],
          virtual: list) -> None:
    if depth > MAX_DEPTH:
        raise TrajectoryFileError(prefix or "/", f"groups nested deeper than {MAX_DEPTH}")
    for name in group:
        where = f"{prefix}/{name}"
        count[0] += 1
        if count[0] > MAX_OBJECTS:
            raise TrajectoryFileError(where, f"more than {MAX_OBJECTS} objects")
        link = group.get(name, getlink=True)
        if isinstance(link, h5py.ExternalLink):
            raise TrajectoryFileError(where, "an external link (to another file): "
                                      "not followed")
        if isinstance(link, h5py.SoftLink):
            raise TrajectoryFileError(where, "a soft link: not followed")
        obj = group[name]
        _check_attrs(obj, where)
        if isinstance(obj, h5py.Group):
            _walk(obj, where, depth + 1, count, virtual)
        elif isinstance(obj, h5py.Dataset):
            _check_dataset(obj, where, virtual)
        else:
            raise TrajectoryFileError(where, "neither a group nor a dataset")


def _check_dataset(ds: h5py.Dataset, where: str, virtual: list) -> None:
    if ds.id.get_create_plist().get_external_count() > 0:
        raise TrajectoryFileError(where, "stored in an external file: not read")
    if ds.is_virtual:  # layout 1.2's per-column variables: checked after the layout
        virtual.append((ds, where))
    kind = ds.dtype.kind
    if kind not in "fiubS" and h5py.check_string_dtype(ds.dtype) is None:
        raise TrajectoryFileError(where, f"unsupported data type {ds.dtype}")
    nbytes = int(np.prod(ds.shape, dtype=np.float64) * max(ds.dtype.itemsize, 1)) \
        if ds.shape is not None else 0
    if nbytes > MAX_DATASET_BYTES:
        raise TrajectoryFileError(where, f"{nbytes / 1e9:.3g} GB when read, over "
                                  f"{MAX_DATASET_BYTES / 1e9:g} GB")
    if ds.chunks is not None:
        chunk = int(np.prod(ds.chunks, dtype=np.float64)) * ds.dtype.itemsize
        if chunk > MAX_CHUNK_BYTES:
            raise TrajectoryFileError(where, f"chunks of {chunk} bytes, over "
                                      f"{MAX_CHUNK_BYTES}")


def _check_virtual(virtual: list) -> None:
    """Each virtual dataset maps a plain dataset of the same file (``.``), nothing else."""
    for ds, where in virtual:
        for source in ds.virtual_sources():
            if source.file_name != "." or not _own_table(ds.file, source.dset_name):
                raise TrajectoryFileError(where, "a virtual dataset with data from another "
                                          f"file or object ({source.file_name!r}, "
                                          f"{source.dset_name!r}): not read")


def _own_table(f: h5py.File, name: str) -> bool:
    """``name`` is a plain (non-virtual, internally stored) dataset of the file ``f``."""
    link = f.get(name, getlink=True)
    if not isinstance(link, h5py.HardLink):
        return False
    obj = f.get(name)
    return (isinstance(obj, h5py.Dataset) and not obj.is_virtual
            and obj.id.get_create_plist().get_external_count() == 0)


def _check_attrs(obj: Any, where: str) -> None:
    """Every attribute of ``obj``: its size from the metadata, then its value read (so
    that a reader meets nothing unreadable) and, for text, its JSON nesting. Each
    attribute is opened once, by index, and read as h5py's ``AttributeManager`` reads
    it (by name, opened twice, that took three times as long: 0.1 ms an attribute,
    and a 13-coordinate result has 300)."""
    oid = obj.id
    for index in range(h5a.get_num_attrs(oid)):
        try:
            aid = h5a.open(oid, index=index)
        except (KeyError, RuntimeError, OSError, TypeError, ValueError):
            raise TrajectoryFileError(f"{where} attribute #{index}", "unreadable") from None
        name = aid.name.decode("utf-8", "replace")
        try:
            shape, dtype = aid.shape, aid.dtype
            size = aid.get_storage_size()
            nbytes = float(np.prod(shape or (), dtype=np.float64)) * dtype.itemsize
        except (KeyError, RuntimeError, OSError, TypeError, ValueError):
            shape = dtype = None
            size = nbytes = 0  # an empty (null) attribute, or a type read below fails on
        if max(size, nbytes) > MAX_ATTR_BYTES:
            raise TrajectoryFileError(f"{where} attribute {name}",
                                      f"{max(size, nbytes):.0f} bytes, over {MAX_ATTR_BYTES}")
        try:
            text = _attribute_text(aid, shape, dtype)
        except (OSError, TypeError, ValueError, KeyError, RuntimeError, AttributeError):
            raise TrajectoryFileError(f"{where} attribute {name}", "unreadable") from None
        if text is not None and text[:1] in "[{" and _json_depth(text) > MAX_JSON_DEPTH:
            raise TrajectoryFileError(f"{where} attribute {name}",
                                      f"JSON nested deeper than {MAX_JSON_DEPTH} levels")


def _attribute_text(aid: Any, shape: tuple | None, dtype: np.dtype | None) -> str | None:
    """Read the attribute ``aid`` in full (h5py's conversion: a top-level array type
    read as extra dimensions); its text when it is one string, else None."""
    if dtype is None:
        dtype = aid.dtype  # the type could not be read with the metadata: raises here
    if shape is None:
        return None  # an empty dataspace holds no value
    mtype = h5t.py_create(dtype)
    if dtype.subdtype is not None:
        dtype, subshape = dtype.subdtype
        shape = shape + subshape
    value = np.zeros(shape, dtype=dtype, order="C")
    aid.read(value, mtype=mtype)
    if value.ndim or h5py.check_string_dtype(dtype) is None:
        return None
    text = value[()]
    return text.decode("utf-8", "replace") if isinstance(text, bytes) else str(text)


def _json_depth(text: str) -> int:
    """Deepest bracket nesting of a JSON text (brackets inside strings ignored)."""
    depth = top = 0
    in_str = escaped = False
    for ch in text:
        if in_str:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_str = False
        elif ch == '"':
            in_str = True
        elif ch in "[{":
            depth += 1
            top = max(top, depth)
        elif ch in "]}":
            depth -= 1
    return top


def _dataset(f: h5py.File, name: str, required: bool) -> h5py.Dataset | None:
    obj = f.get(name)
    if obj is None:
        if required:
            raise TrajectoryFileError(f"/{name}", "missing (docs/output-format.md)")
        return None
    if not isinstance(obj, h5py.Dataset):
        raise TrajectoryFileError(f"/{name}", "must be a dataset, not a group")
    return obj


def _names(ds: h5py.Dataset, where: str, columns: int) -> None:
    names = ds.attrs.get("names")
    if names is None:
        return
    names = np.atleast_1d(np.asarray(names))
    if names.ndim != 1 or len(names) != columns:
        raise TrajectoryFileError(f"{where} attribute names",
                                  f"{len(names)} names for {columns} columns")


def _check_layout(f: h5py.File) -> None:
    time = _dataset(f, "time", True)
    if time.ndim != 1 or time.dtype.kind != "f":
        raise TrajectoryFileError("/time", f"must be a 1-D float array (is {time.ndim}-D "
                                  f"{time.dtype})")
    n = time.shape[0]  # 0: a run that failed at its first sample (a valid file)
    t = time[()]
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise TrajectoryFileError("/time", "times must be finite and non-decreasing")
    for name in ("state", "input"):
        ds = _dataset(f, name, True)
        if ds.ndim != 2 or ds.dtype.kind != "f":
            raise TrajectoryFileError(f"/{name}", f"must be a 2-D float array (is "
                                      f"{ds.ndim}-D {ds.dtype})")
        if ds.shape[0] != n:
            raise TrajectoryFileError(f"/{name}", f"{ds.shape[0]} rows for {n} times")
        if name == "state" and ds.shape[1] == 0:
            raise TrajectoryFileError("/state", "has no columns")
        _names(ds, f"/{name}", ds.shape[1])
    for name in ("multipliers", "residuals/holonomic", "residuals/nonholonomic", "energy",
                 "work/input", "work/dissipated"):
        ds = _dataset(f, name, False)
        if ds is None:
            continue
        if ds.ndim not in (1, 2) or ds.dtype.kind != "f" or ds.shape[0] != n:
            raise TrajectoryFileError(f"/{name}", f"must be a float array with {n} rows "
                                      f"(is {ds.shape} {ds.dtype})")
        if ds.ndim == 2:
            _names(ds, f"/{name}", ds.shape[1])

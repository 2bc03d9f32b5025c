"""A rerun ``.rrd`` writer on rerun's compiled core (``rerun_bindings``) and pyarrow
alone, without importing the ``rerun`` Python package; the recording's columns built
without ``pyarrow.array``.

Why: ``import rerun`` costs 0.5-1 s of Python (it builds every archetype, component and
blueprint class of the SDK at import), and the SDK converts its inputs with
``pyarrow.array``, whose first call imports pandas (0.35 s) only to ask whether the
input is a pandas object. For a run of 2-3 s that was a third of its whole process
spent writing the recording (docs/output-format.md, "Size and speed"). The native
module loads in ~10 ms, pyarrow in ~80 ms, and arrays built from numpy buffers
(:func:`values`, :func:`fixed`, :func:`strings`, :func:`rows`) never ask for pandas.

What it relies on: the native module's stream functions (``new_recording``, ``save``,
``send_arrow_chunk``, ``log_arrow_msg``, ``new_blueprint``, ``send_blueprint``) and
rerun's component descriptors and Arrow types (:data:`COMPONENTS`), both of the pinned
rerun-sdk (pyproject: ``rerun-sdk~=0.41.0``). tests/io/test_recording_arrow.py checks
every descriptor and type here against rerun's own archetypes and a blueprint written
here against the one rerun's blueprint API writes: an SDK upgrade that changes one
fails there, not in the viewer.
"""

from __future__ import annotations

import atexit
import os
import time
from collections.abc import Sequence

import numpy as np
import pyarrow as pa
import rerun_bindings as bindings

__all__ = ["COMPONENTS", "RrdStream", "color", "fixed", "rows", "strings", "values"]

# what `import rerun` installs for the process, installed here instead: a clean shutdown
# at exit (flushes a stream left open) and, in a forked child, the parent's streams dropped
atexit.register(bindings.shutdown)
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=bindings.cleanup_if_forked_child)

_ARROW = {
    np.dtype(np.float64): pa.float64(),
    np.dtype(np.float32): pa.float32(),
    np.dtype(np.uint32): pa.uint32(),
    np.dtype(np.uint8): pa.uint8(),
    np.dtype(np.int32): pa.int32(),
    np.dtype(np.int64): pa.int64(),
}

# component -> (archetype, component type), as rerun's own archetypes describe them
_A, _C = "rerun.archetypes.", "rerun.components."
_BA, _BC = "rerun.blueprint.archetypes.", "rerun.blueprint.components."
COMPONENTS: dict[str, tuple[str, str]] = {
    "RecordingInfo:name": (_A + "RecordingInfo", _C + "Name"),
    "RecordingInfo:start_time": (_A + "RecordingInfo", _C + "Timestamp"),
    "Scalars:scalars": (_A + "Scalars", _C + "Scalar"),
    "SeriesLines:names": (_A + "SeriesLines", _C + "Name"),
    "Transform3D:translation": (_A + "Transform3D", _C + "Translation3D"),
    "Transform3D:mat3x3": (_A + "Transform3D", _C + "TransformMat3x3"),
    "TransformAxes3D:axis_length": (_A + "TransformAxes3D", _C + "AxisLength"),
    "LineStrips3D:strips": (_A + "LineStrips3D", _C + "LineStrip3D"),
    "LineStrips3D:colors": (_A + "LineStrips3D", _C + "Color"),
    "LineStrips3D:radii": (_A + "LineStrips3D", _C + "Radius"),
    "Points3D:positions": (_A + "Points3D", _C + "Position3D"),
    "Points3D:colors": (_A + "Points3D", _C + "Color"),
    "Points3D:radii": (_A + "Points3D", _C + "Radius"),
    "Points3D:labels": (_A + "Points3D", _C + "Text"),
    "Points3D:show_labels": (_A + "Points3D", _C + "ShowLabels"),
    "Arrows3D:origins": (_A + "Arrows3D", _C + "Position3D"),
    "Arrows3D:vectors": (_A + "Arrows3D", _C + "Vector3D"),
    "Arrows3D:colors": (_A + "Arrows3D", _C + "Color"),
    "Mesh3D:vertex_positions": (_A + "Mesh3D", _C + "Position3D"),
    "Mesh3D:triangle_indices": (_A + "Mesh3D", _C + "TriangleIndices"),
    "Mesh3D:vertex_normals": (_A + "Mesh3D", _C + "Vector3D"),
    "Mesh3D:vertex_colors": (_A + "Mesh3D", _C + "Color"),
    "ViewCoordinates:xyz": (_A + "ViewCoordinates", _C + "ViewCoordinates"),
    "ViewBlueprint:class_identifier": (_BA + "ViewBlueprint", _BC + "ViewClass"),
    "ViewBlueprint:display_name": (_BA + "ViewBlueprint", _C + "Name"),
    "ViewBlueprint:space_origin": (_BA + "ViewBlueprint", _BC + "ViewOrigin"),
    "ViewContents:query": (_BA + "ViewContents", _BC + "QueryExpression"),
    "ContainerBlueprint:container_kind": (_BA + "ContainerBlueprint", _BC + "ContainerKind"),
    "ContainerBlueprint:contents": (_BA + "ContainerBlueprint", _BC + "IncludedContent"),
    "ContainerBlueprint:col_shares": (_BA + "ContainerBlueprint", _BC + "ColumnShare"),
    "ContainerBlueprint:active_tab": (_BA + "ContainerBlueprint", _BC + "ActiveTab"),
    "EyeControls3D:kind": (_BA + "EyeControls3D", _BC + "Eye3DKind"),
    "EyeControls3D:position": (_BA + "EyeControls3D", _C + "Position3D"),
    "EyeControls3D:look_target": (_BA + "EyeControls3D", _C + "Position3D"),
    "EyeControls3D:tracking_entity": (_BA + "EyeControls3D", _C + "EntityPath"),
    "ViewportBlueprint:root_container": (_BA + "ViewportBlueprint", _BC + "RootContainer"),
    "TimePanelBlueprint:timeline": (_BA + "TimePanelBlueprint", _BC + "TimelineName"),
}

PROPERTIES = "__properties"  # the recording's own entity: its RecordingInfo
# rerun.components.ViewCoordinates RIGHT_HAND_Z_UP (rerun's RFU: x right, y forward, z up;
# axis codes Up 1, Down 2, Right 3, Left 4, Forward 5, Back 6)
RIGHT_HAND_Z_UP = (3, 5, 1)
# rerun.blueprint.components.ContainerKind
CONTAINER_KIND = {"tabs": 1, "horizontal": 2, "vertical": 3, "grid": 4}


def _descriptor(component: str) -> bindings.ComponentDescriptor:
    archetype, component_type = COMPONENTS[component]
    return bindings.ComponentDescriptor(component, archetype=archetype,
                                        component_type=component_type)


# --------------------------------------------------------------------------- arrays


def values(data, dtype) -> pa.Array:
    """A flat Arrow array of ``data`` as ``dtype`` (float64, float32, uint32, uint8, int32,
    int64), straight from its numpy buffer."""
    v = np.ascontiguousarray(np.asarray(data, dtype=dtype).ravel())
    return pa.Array.from_buffers(_ARROW[v.dtype], len(v), [None, pa.py_buffer(v)])


def fixed(data, dtype, size: int) -> pa.Array:
    """Rows of ``size`` values (positions, vectors, matrices, indices): rerun's
    ``fixed_size_list<item: T not null>[size]``."""
    inner = values(data, dtype)
    if len(inner) % size:
        raise ValueError(f"{len(inner)} values do not make rows of {size}")
    item = pa.field("item", inner.type, nullable=False)
    return pa.FixedSizeListArray.from_arrays(inner, type=pa.list_(item, size))


def strings(texts: Sequence[str]) -> pa.Array:
    """UTF-8 strings (names, labels, entity paths)."""
    data = [str(s).encode() for s in texts]
    offsets = np.zeros(len(data) + 1, dtype=np.int32)
    np.cumsum([len(d) for d in data], out=offsets[1:])
    return pa.Array.from_buffers(pa.string(), len(data),
                                 [None, pa.py_buffer(offsets), pa.py_buffer(b"".join(data))])


def booleans(flags: Sequence[bool]) -> pa.Array:
    bits = np.packbits(np.asarray(flags, dtype=bool), bitorder="little")
    return pa.Array.from_buffers(pa.bool_(), len(flags), [None, pa.py_buffer(bits)])


def rows(batch: pa.Array, lengths, *, nullable: bool = True) -> pa.Array:
    """``batch`` cut into consecutive lists of ``lengths`` (one list per row, or per line
    strip). ``nullable=False``: the items are not null (rerun's LineStrip3D)."""
    lengths = np.asarray(lengths, dtype=np.int64)
    offsets = np.zeros(len(lengths) + 1, dtype=np.int32)
    np.cumsum(lengths, out=offsets[1:])
    if offsets[-1] != len(batch):
        raise ValueError(f"row lengths add up to {offsets[-1]}, the batch has {len(batch)}")
    kind = pa.list_(pa.field("item", batch.type, nullable=nullable))
    return pa.ListArray.from_arrays(values(offsets, np.int32), batch, type=kind)


def color(rgb) -> np.ndarray:
    """rerun's packed colour (0xRRGGBBAA, opaque) of one (3,) or many (n, 3) RGB bytes."""
    c = np.asarray(rgb, dtype=np.uint32).reshape(-1, 3)
    return (c[:, 0] << 24) | (c[:, 1] << 16) | (c[:, 2] << 8) | np.uint32(255)


def line_strips(strips: Sequence[np.ndarray]) -> pa.Array:
    """LineStrip3D batch: one list of points (k_i, 3) per strip."""
    lengths = [len(s) for s in strips]
    points = np.concatenate([np.asarray(s, dtype=np.float32).reshape(-1, 3) for s in strips]) \
        if strips else np.zeros((0, 3), np.float32)
    return rows(fixed(points, np.float32, 3), lengths, nullable=False)


# --------------------------------------------------------------------------- stream


class RrdStream:
    """One recording written to one ``.rrd`` file (with its footer): temporal columns,
    static rows, one blueprint. Only the given timeline (no ``log_time``)."""

    def __init__(self, path: str | os.PathLike[str], application_id: str, recording_id: str,
                 recording_name: str, timeline: str):
        self._app = application_id
        self._timeline = timeline
        # the recording's properties (name, start time) go in one row below, not two
        self._rec = bindings.new_recording(
            application_id=application_id, recording_id=recording_id, make_default=False,
            make_thread_default=False, default_enabled=True, send_properties=False)
        if not bindings.is_enabled(recording=self._rec):
            raise RuntimeError(
                f"cannot write {path}: rerun logging is disabled in this process "
                f"(RERUN={os.environ.get('RERUN', '')!r}); unset RERUN to write recordings")
        bindings.set_log_time_enabled(False, recording=self._rec)
        bindings.save(os.fspath(path), None, recording=self._rec)
        self.static(PROPERTIES, {"RecordingInfo:name": strings([recording_name]),
                                 "RecordingInfo:start_time": values([time.time_ns()],
                                                                    np.int64)})

    def columns(self, entity: str, times_s: np.ndarray, components: dict[str, pa.Array]) -> None:
        """One chunk: row i at ``times_s[i]`` (seconds, stored as integer nanoseconds)
        holds element i of each component's list array."""
        ns = (np.asarray(times_s, dtype=np.float64) * 1e9).astype(np.int64)
        index = pa.Array.from_buffers(pa.duration("ns"), len(ns), [None, pa.py_buffer(ns)])
        for name, column in components.items():
            if len(column) != len(ns):
                raise ValueError(f"{entity}: {name} has {len(column)} rows, "
                                 f"the index {len(ns)}")
        bindings.send_arrow_chunk(entity, {self._timeline: index},
                                  {_descriptor(c): a for c, a in components.items()},
                                  recording=self._rec)

    def static(self, entity: str, components: dict[str, pa.Array]) -> None:
        """One static row: each component's batch."""
        bindings.log_arrow_msg(entity, {_descriptor(c): a for c, a in components.items()},
                               True, recording=self._rec)

    def blueprint(self, parts: Sequence[tuple[str, dict[str, pa.Array]]]) -> None:
        """The blueprint (``(blueprint entity, components)`` rows, as rerun's blueprint API
        logs them, on its ``blueprint`` timeline), made active and default."""
        bp = bindings.new_blueprint(application_id=self._app, make_default=False,
                                    make_thread_default=False, default_enabled=True)
        bindings.set_log_time_enabled(False, recording=bp)
        bindings.set_time_sequence("blueprint", 0, recording=bp)
        for entity, components in parts:
            bindings.log_arrow_msg(entity, {_descriptor(c): a for c, a in components.items()},
                                   False, recording=bp)
        storage = bindings.memory_recording(recording=bp)
        bindings.send_blueprint(storage, True, True, recording=self._rec)

    def close(self) -> None:
        """Flush everything and finish the file (its footer)."""
        bindings.flush(recording=self._rec)
        bindings.disconnect(recording=self._rec)

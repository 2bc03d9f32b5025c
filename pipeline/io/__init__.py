"""Output writers and readers: the HDF5 result file, the summary tables, the rerun
recording and the results store. The HDF5 layout is a public contract, see
``docs/output-format.md``; the scene vocabulary the recording draws is
:mod:`dde.models.scene`.

The submodules are imported lazily so that reading an HDF5 file never imports
rerun, and writing a recording never requires h5py.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "FORMAT_VERSION": "hdf5",
    "write_trajectory": "hdf5",
    "read_trajectory": "hdf5",
    "trajectory_frame": "hdf5",
    "frame_of": "hdf5",
    "write_recording": "recording",
    "read_recording_entities": "recording",
    "read_recording_timelines": "recording",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)

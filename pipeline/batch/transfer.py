"""Run outputs that travel back to the client instead of through a shared file system.

A Dask worker may run on a host that cannot see the client's results folder (a cloud
VM, a Kubernetes pod). It then runs the point into a private temporary folder on its
own disk, packs the files of that result folder into a :class:`RunBundle` (bytes), and
returns it as the task's result; the client writes the bundle into its own results
folder with :func:`publish` — a hidden temporary folder beside the destination, every
file checked against the SHA-256 the worker recorded in ``run.json``, fsynced, then
swapped into place atomically (:mod:`dde.io.store`), exactly as a local run
publishes. The client never counts a run as done before :func:`missing_outputs` finds
nothing missing in its own folder.

A result folder holds plain files and at most one level of sub-folders
(docs/output-format.md): ``trajectory.h5``, ``summary.csv``, ``summary.md``,
``recording.rrd``, ``spec.yaml``, ``run.json``; an optimization's adds its own files and
its replay's folder ``replay/``. A bundle names each file by its path in the folder.
Large files are sent as Dask frames, which Dask's comm splits itself
(``distributed.comm.shard``); the client gathers them straight from the worker when it
can reach it, else through the scheduler.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import tempfile
import uuid
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from dde.io.store import _fsync_tree, _swap_into_place, read_capped, result_files

# a result folder's file names: a plain file name, or one sub-folder and a plain file name,
# no hidden entries (a worker's bundle is input to the client: "../x" or ".lock" is
# refused, never written)
_PART = r"[A-Za-z0-9_][A-Za-z0-9_.+-]{0,127}"
FILE_NAME = re.compile(rf"^(?:{_PART}/)?{_PART}$")
FOLDER_NAME = re.compile(r"^[0-9a-f]{16}(-failed)?$")  # runs/<spec_hash>[-failed]


class TransferError(RuntimeError):
    """A bundle that cannot be published as it is (bad name, checksum mismatch)."""


@dataclass(frozen=True)
class RunBundle:
    """The files of one result folder: ``runs/<folder_name>/<name>`` = ``files[name]``."""

    folder_name: str
    files: dict[str, bytes]

    @property
    def nbytes(self) -> int:
        return sum(len(b) for b in self.files.values())


def pack(folder: Path, folder_name: str) -> RunBundle:
    """The files of ``folder`` (a finished result folder, its run.json and sub-folders
    included) as a bundle."""
    names = [*result_files(folder), *(["run.json"] if (Path(folder) / "run.json").is_file()
                                      else [])]
    return RunBundle(folder_name, {n: (Path(folder) / n).read_bytes() for n in sorted(names)})


@contextmanager
def private_folder(prefix: str = "dde-run-"):
    """A temporary folder on this host's own disk (the Dask worker's local directory
    when there is one), removed afterwards."""
    base = None
    try:
        from distributed import get_worker

        base = get_worker().local_directory
    except (ImportError, ValueError, AttributeError):
        base = None
    path = Path(tempfile.mkdtemp(prefix=prefix, dir=base))
    try:
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)


def _recorded_checksums(files: dict[str, bytes]) -> dict[str, str]:
    try:
        info = json.loads(files["run.json"])
        recorded = info["files"]
    except (KeyError, ValueError, TypeError) as exc:
        raise TransferError(f"run.json is missing or unreadable ({exc})") from None
    if not isinstance(recorded, dict):
        raise TransferError("run.json has no 'files' checksums")
    return recorded


def check_bundle(bundle: RunBundle) -> None:
    """Every file run.json lists is in the bundle with its recorded checksum, and every
    name is a plain file name; otherwise :class:`TransferError`."""
    if not FOLDER_NAME.match(bundle.folder_name):
        raise TransferError(f"refused folder name {bundle.folder_name!r}")
    bad = [n for n in bundle.files if not FILE_NAME.match(n)]
    if bad:
        raise TransferError(f"refused file names {bad}")
    recorded = _recorded_checksums(bundle.files)
    for name, digest in recorded.items():
        if name not in bundle.files:
            raise TransferError(f"{name} is listed in run.json but was not sent")
        if hashlib.sha256(bundle.files[name]).hexdigest() != digest:
            raise TransferError(f"{name} arrived with another checksum than run.json records")


def publish(bundle: RunBundle, runs_dir: Path) -> Path:
    """Write ``bundle`` as ``runs_dir/<folder_name>`` atomically; return that folder.
    A bundle that fails :func:`check_bundle` publishes nothing."""
    check_bundle(bundle)
    dest = Path(runs_dir) / bundle.folder_name
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.parent / f".{dest.name}.tmp-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    try:
        for name, data in bundle.files.items():
            if "/" in name:
                (tmp / name).parent.mkdir(exist_ok=True)
            fd = os.open(tmp / name, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
            with os.fdopen(fd, "wb") as f:
                f.write(data)
        _fsync_tree(tmp)
        _swap_into_place(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return dest


def missing_outputs(folder: Path, spec_hash: str) -> list[str]:
    """What keeps ``folder`` from being the complete result ``spec_hash``: [] when it is
    (:func:`dde.io.store.is_up_to_date`), else the missing or altered files."""
    folder = Path(folder)
    if folder.is_symlink() or not folder.is_dir():
        return ["the run folder itself"]

    def read(name: str) -> bytes | None:
        try:  # the manifest with a size cap (a planted 400 MB run.json is not read)
            return (read_capped(folder / name) if name == "run.json"
                    else (folder / name).read_bytes())
        except (OSError, ValueError):
            return None

    return missing_in(read, spec_hash)


def missing_in(read, spec_hash: str) -> list[str]:
    """The manifest check of a result wherever it is stored: ``read(name)`` returns a
    file's bytes or None. [] when run.json says complete with ``spec_hash`` and every file
    it lists (plain result file names only) has the recorded SHA-256."""
    raw = read("run.json")
    try:
        info = json.loads(raw) if raw is not None else None
    except ValueError:
        info = None
    if info is None:
        return ["run.json"]
    if not isinstance(info, dict) or not isinstance(info.get("files"), dict):
        return ["run.json (no file checksums)"]
    if info.get("spec_hash") != spec_hash:
        return [f"run.json (spec_hash {info.get('spec_hash')}, expected {spec_hash})"]
    out = []
    for name, digest in sorted(info["files"].items()):
        if not isinstance(name, str) or not FILE_NAME.match(name):
            out.append(f"{name!r} (not a result file name)")
            continue
        data = read(name)
        if data is None:
            out.append(name)
        elif hashlib.sha256(data).hexdigest() != digest:
            out.append(f"{name} (checksum differs)")
    if not out and info.get("complete") is not True:
        out.append("run.json (complete is not true)")
    return out

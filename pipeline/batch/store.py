"""Where a sweep's files live: a folder on this machine, or any fsspec URL.

``results/<sweep>/`` holds ``sweep.yaml``, ``sweep.parquet|csv`` and
``runs/<spec_hash>/`` (docs/output-format.md). :class:`FolderStore` is that folder on
this machine's disk: an advisory ``.lock``, atomic swaps, local workers write their run
folders in place. :class:`UrlStore` is the same layout under an fsspec URL
(``s3://bucket/prefix``, ``gs://...``, ``file:///...``): object stores have no rename,
so a run is published as its data files first and its manifest, ``run.json`` (the
SHA-256 of every file), last; an earlier manifest is deleted before its files are
replaced. A run counts as present only when its manifest is there and every file it
lists has the recorded checksum, so a client killed mid-publish leaves a run that the
next invocation reruns, never one it trusts. Every worker returns its outputs to the
client (:mod:`dde.batch.transfer`), which alone writes to the URL. Object stores
offer no lock: two clients must not run the same sweep into one URL at once.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

from dde.batch.transfer import (
    RunBundle,
    check_bundle,
    missing_in,
    missing_outputs,
    publish,
)
from dde.errors import SpecError, environment_failure, is_environment_error
from dde.io.store import (
    MAX_RECORD_BYTES,
    FolderLock,
    check_file_destination,
    clean_file_debris,
    clean_stale,
    write_file,
)

PERSISTENT_PROTOCOLS = frozenset({
    "file", "local", "s3", "s3a", "gs", "gcs", "abfs", "abfss", "az", "adl", "oss", "hdfs",
    "webhdfs", "viewfs", "sftp", "ssh", "smb", "ftp", "dbfs", "lakefs", "wandb", "hf"})
"""fsspec protocols a sweep may write into: file systems and object stores that keep
what is written after this process ends. ``memory://`` (gone with the process), the
caching and archive wrappers (``simplecache::``, ``zip://``) and read-only ones
(``http://``, ``github://``) are refused (exit 2)."""


def is_url(root: str | Path) -> bool:
    return "://" in str(root)


class FolderStore:
    """A sweep folder on this machine's disk."""

    in_place = True  # local workers may write their run folders here themselves

    def __init__(self, root: str | Path, name: str):
        # the results root may be a symbolic link (the user's choice); the sweep folder
        # itself is never resolved, so a link planted at results/<sweep> is refused
        # instead of followed (dde run refuses the same)
        self.folder = Path(root).resolve() / name
        self.runs = self.folder / "runs"

    @property
    def location(self) -> Path:
        return self.folder

    def check(self) -> None:
        """The sweep folder by the destination rule (before anything is created): not a
        symbolic link, a folder if it exists, not an ordinary run's, and ``runs/`` in it
        a real folder."""
        if self.folder.is_symlink():
            raise SpecError("sweep.name", "the sweep folder is a symbolic link: refusing to "
                            "follow or replace it", str(self.folder))
        if self.folder.exists() and not self.folder.is_dir():
            raise SpecError("sweep.name", "the sweep folder exists and is not a folder",
                            str(self.folder))
        if (self.folder / "run.json").exists() or (self.folder / "run.json").is_symlink():
            raise SpecError("sweep.name", f"{self.folder} holds an ordinary run (dde run): give "
                            "the sweep another name (sweep.name or --name)", self.folder.name)
        if self.runs.is_symlink() or (self.runs.exists() and not self.runs.is_dir()):
            raise SpecError("sweep.name", "runs/ in the sweep folder is not a folder (a "
                            "symbolic link or a file): refusing to follow or replace it",
                            str(self.runs))
        for table in ("sweep.yaml", "sweep.parquet", "sweep.csv"):
            if (self.folder / table).exists() or (self.folder / table).is_symlink():
                check_file_destination(self.folder / table, "sweep.name")

    def prepare(self) -> None:
        self.check()
        try:
            self.runs.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            if is_environment_error(exc):
                raise environment_failure(exc, self.folder) from None
            raise SpecError("--results", f"cannot create the sweep folder: {exc.strerror}",
                            str(self.folder)) from None
        self.check()  # nothing planted meanwhile

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        with FolderLock(self.folder):
            clean_file_debris(self.folder)
            clean_stale(self.runs)
            yield

    def run_location(self, h: str) -> str:
        return str(self.runs / h)

    def missing(self, h: str) -> list[str]:
        return missing_outputs(self.runs / h, h)

    def summary(self, h: str) -> dict | None:
        from dde.io.summary import read_summary

        return read_summary(self.runs / h)

    def publish(self, bundle: RunBundle) -> str:
        return str(publish(bundle, self.runs))

    def write(self, name: str, data: bytes) -> None:
        write_file(self.folder / name, data, "sweep.name")

    def relative(self, location: str | None) -> str | None:
        if not location:
            return None
        p = Path(location)
        return str(p.relative_to(self.folder)) if p.is_relative_to(self.folder) else str(p)

    def logs(self) -> str:
        return str(self.folder / "logs")


class UrlStore:
    """A sweep under an fsspec URL (object storage or any fsspec file system)."""

    in_place = False

    def __init__(self, root: str, name: str):
        check_url(str(root))
        try:
            from fsspec.core import url_to_fs
        except ImportError:
            raise SpecError("--results", "a URL needs fsspec: pip install 'dde[dask]' (plus "
                            "s3fs or gcsfs for s3:// or gs://)", root) from None
        try:
            self.fs, base = url_to_fs(str(root))
        except (ImportError, ValueError) as exc:
            raise SpecError("--results", f"cannot open this URL ({exc})", root) from None
        self.protocol = str(root).split("://", 1)[0]
        self.base = base.rstrip("/")
        self.folder = f"{self.base}/{name}"
        self.url = f"{self.protocol}://{self.folder}"

    @property
    def location(self) -> str:
        return self.url

    def _path(self, *parts: str) -> str:
        return "/".join([self.folder, *parts])

    def _call(self, what: str, fn, *args):
        try:
            return fn(*args)
        except FileNotFoundError:
            raise
        except OSError as exc:
            raise SpecError("--results", f"cannot {what} ({exc})", self.url) from None

    def prepare(self) -> None:
        if self._call("read the results URL", self.fs.exists, self._path("run.json")):
            raise SpecError("sweep.name", f"{self.url} holds an ordinary run (dde run): give the "
                            "sweep another name (sweep.name or --name)", self.folder)
        self._call("create the sweep folder", self.fs.makedirs, self._path("runs"), True)

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        yield  # object stores have no advisory lock (see the module's docstring)

    def run_location(self, h: str) -> str:
        return f"{self.protocol}://{self._path('runs', h)}"

    def _read(self, *parts: str) -> bytes | None:
        try:
            if parts[-1] == "run.json" and (self.fs.size(self._path(*parts)) or 0) \
                    > MAX_RECORD_BYTES:
                return None  # a record is a few kB: a huge one is not read
            return self.fs.cat_file(self._path(*parts))
        except (FileNotFoundError, IsADirectoryError):
            return None

    def missing(self, h: str) -> list[str]:
        """:func:`dde.batch.transfer.missing_in`, read through fsspec."""
        return missing_in(lambda name: self._read("runs", h, name), h)

    def summary(self, h: str) -> dict | None:
        import io


        raw = self._read("runs", h, "summary.csv")
        if raw is None:
            return None
        from dde.io.summary import summary_from_csv

        return summary_from_csv(io.BytesIO(raw))

    def publish(self, bundle: RunBundle) -> str:
        """Data files first, the manifest (run.json) last; an earlier manifest is removed
        before its files are replaced, so a half-published run is never trusted."""
        check_bundle(bundle)
        folder = ("runs", bundle.folder_name)
        with contextlib.suppress(FileNotFoundError):
            self.fs.rm_file(self._path(*folder, "run.json"))
        self._call("create the run folder", self.fs.makedirs, self._path(*folder), True)
        for name, data in sorted(bundle.files.items()):
            if name != "run.json":
                if "/" in name:  # a sub-folder of the result (an optimization's replay/)
                    self._call("create the run folder", self.fs.makedirs,
                               self._path(*folder, name.rpartition("/")[0]), True)
                self._call(f"write {name}", self.fs.pipe_file, self._path(*folder, name), data)
        self._call("write run.json", self.fs.pipe_file, self._path(*folder, "run.json"),
                   bundle.files["run.json"])
        return f"{self.protocol}://{self._path(*folder)}"

    def write(self, name: str, data: bytes) -> None:
        self._call(f"write {name}", self.fs.pipe_file, self._path(name), data)

    def relative(self, location: str | None) -> str | None:
        if not location:
            return None
        prefix = self.url + "/"
        return location[len(prefix):] if location.startswith(prefix) else location

    def logs(self) -> str | None:
        return None  # worker logs stay on the workers


def check_url(root: str, option: str = "--results") -> None:
    """A results URL whose every protocol (``a::b://`` chains included) is persistent
    (:data:`PERSISTENT_PROTOCOLS`); SpecError naming ``option`` otherwise, before
    anything is opened."""
    head = str(root).split("://", 1)[0]
    for protocol in head.split("::"):
        if protocol.lower() not in PERSISTENT_PROTOCOLS:
            raise SpecError(option, f"the {protocol}:// protocol does not keep what a sweep "
                            "writes after this process ends (or cannot be written): use a "
                            "folder or a persistent store", root,
                            sorted(PERSISTENT_PROTOCOLS))


def open_store(root: str | Path, name: str) -> FolderStore | UrlStore:
    """The store of sweep ``name`` under ``root`` (a folder, or an fsspec URL)."""
    if is_url(root):
        return UrlStore(str(root), name)
    root_path = Path(root)
    if root_path.exists() and not root_path.is_dir():
        raise SpecError("--results", "is a file, not a folder", str(root))
    return FolderStore(root_path, name)

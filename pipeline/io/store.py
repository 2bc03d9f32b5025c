"""The results store: one implementation of locking, debris and atomic publishing for
single runs and sweeps alike.

Reliability contract (``docs/reliability.md``):

- **Paths.** ``results/<name>`` is always a direct child of the results folder:
  a name with a path separator, ``.`` or ``..`` is a :class:`SpecError`, and an
  existing ``results/<name>`` (or ``<name>-failed``) that is a symbolic link is
  never followed nor replaced. An explicit ``--out`` may point anywhere, but an
  existing non-empty folder there is replaced only if it is a dde result
  (holds ``run.json``).
- **One writer per destination.** ``fcntl.flock`` on ``.<name>.lock`` beside the
  destination serializes runs of the same destination for the whole run (the
  up-to-date check, the simulation and the swap), so a second concurrent run of
  an unchanged spec finds the first one's result and is skipped. The lock file
  is removed on release (with an inode check so that a waiter never holds a lock
  on an unlinked file). A sweep folder is held by :class:`FolderLock` on
  ``<sweep>/.lock`` (non-blocking: a second sweep is told the folder is busy).
- **Atomic swap.** A new folder replaces the old one with one
  ``renameat2(RENAME_EXCHANGE)`` where the kernel offers it (no moment without a
  result), else two renames with roll-back; SIGINT/SIGTERM are held back during
  the swap. Single files (sweep tables) are written beside and renamed.
- **Debris.** A run killed with SIGKILL may leave ``.<name>.tmp-XXXXXXXX``,
  ``.<name>.old-XXXXXXXX`` or ``.<name>.lock`` (hidden, never ``results/<name>``
  itself); the next run of that destination removes them under the lock.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import shutil
import signal
import uuid
from collections.abc import Iterator
from pathlib import Path

import yaml

from dde.errors import SpecError


class FolderBusy(RuntimeError):
    """Another process holds the folder's lock."""


def result_files(folder: Path) -> list[str]:
    """The files of a result folder, as paths relative to it (``replay/trajectory.h5``):
    every regular file of the folder and of its sub-folders but the folder's own run.json
    (which records them). Symbolic links and hidden entries (a lock, debris) are not
    result files."""
    out: list[str] = []

    def walk(path: Path, prefix: str) -> None:
        for entry in sorted(os.scandir(path), key=lambda e: e.name):
            if entry.name.startswith(".") or entry.is_symlink():
                continue
            rel = f"{prefix}{entry.name}"
            if entry.is_dir(follow_symlinks=False):
                walk(Path(entry.path), rel + "/")
            elif entry.is_file(follow_symlinks=False) and rel != "run.json":
                out.append(rel)

    walk(Path(folder), "")
    return out


def file_checksums(folder: Path, names: list[str] | None = None) -> dict[str, str]:
    """SHA-256 of the files ``names`` of a result folder (default: :func:`result_files`,
    every file but run.json, which records them; sub-folders included)."""
    import hashlib

    if names is None:
        names = result_files(folder)
    out = {}
    for name in names:
        h = hashlib.sha256()
        with open(Path(folder) / name, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        out[name] = h.hexdigest()
    return out


def is_up_to_date(folder: Path, h: str, need: tuple[str, ...] = (),
                  canonical: bool = False) -> bool:
    """The result in ``folder`` has spec_hash ``h``, is complete, and every file its
    run.json lists is there with its recorded checksum (a deleted or edited
    trajectory.h5 makes it stale).

    ``need``: files the request wants that the run must have written (``recording.rrd``
    when recordings are wanted: a result written under ``RERUN=off`` is not up to date
    for a run that wants its recording). ``canonical``: the result must be the spec's
    canonical one (run.json ``canonical: true``), as ``dde reproduce`` asks."""
    meta = folder / "run.json"
    if folder.is_symlink() or not meta.is_file():
        return False
    try:
        info = json.loads(meta.read_text())
    except (OSError, ValueError):
        return False
    if not (isinstance(info, dict) and info.get("spec_hash") == h
            and info.get("complete") is True and isinstance(info.get("files"), dict)):
        return False
    if any(f not in info["files"] for f in need):
        return False
    if canonical and info.get("canonical") is not True:
        return False
    try:  # the recorded outputs (a file a user put beside them does not matter)
        return file_checksums(folder, sorted(info["files"])) == info["files"]
    except (OSError, TypeError):
        return False


RESULT_FILES = {"trajectory.h5", "summary.csv", "summary.md", "recording.rrd", "spec.yaml",
                "run.json"}


def _damaged_result_of(folder: Path, entries: set[str], name: str | None) -> bool:
    """A result of spec ``name`` that lost its run.json (only dde's files, and its
    spec.yaml names that spec): ours to replace."""
    if name is None or not entries <= RESULT_FILES or "spec.yaml" not in entries:
        return False
    try:
        spec = yaml.safe_load((folder / "spec.yaml").read_text())
    except (OSError, yaml.YAMLError):
        return False
    return isinstance(spec, dict) and spec.get("name") == name


def check_destination(folder: Path, field: str = "out", name: str | None = None,
                      failed: bool = False) -> None:
    """Refuse destinations that must not be replaced (SpecError, before any work).

    A symbolic link is never followed nor replaced; a file is not a folder; an
    existing non-empty folder without ``run.json`` (the mark of a dde result) is not
    ours to delete: ``--out ~`` must not wipe a home folder, nor ``name: figures`` the
    reproduced figures. Results have kinds and owners: a run replaces only a result of
    its own spec (``name``, from its run.json), never a sweep's folder, and a failed
    run's partial trajectory (``failed``) never replaces a complete result (that of a
    spec named ``<name>-failed``).
    """
    if folder.name in ("", ".", ".."):
        raise SpecError(field, "must name a folder to create (not '.', '..' or '/')",
                        str(folder))
    if folder.is_symlink():
        raise SpecError(field, "destination is a symbolic link: refusing to follow or "
                        "replace it", str(folder))
    if folder.exists() and not folder.is_dir():
        raise SpecError(field, "destination exists and is not a folder", str(folder))
    if not folder.is_dir():
        return
    try:
        entries = {p.name for p in folder.iterdir()}
    except OSError as exc:
        raise SpecError(field, f"cannot read destination: {exc.strerror}",
                        str(folder)) from None
    if entries & {"sweep.yaml", "sweep.parquet", "sweep.csv"}:
        raise SpecError(field, "destination holds a sweep (dde sweep): a run never replaces "
                        "it; give the spec another name or use --out", str(folder))
    if entries and "run.json" not in entries and not _damaged_result_of(folder, entries, name):
        what = "a non-empty folder that is not a dde result (no run.json)"
        raise SpecError(field, f"destination is {what}: refusing to replace it", str(folder))
    if not entries or name is None:
        return
    try:
        info = json.loads((folder / "run.json").read_text())
    except (OSError, ValueError):
        return  # an unreadable run.json is a broken result of ours: replaced
    owner = info.get("name") if isinstance(info, dict) else None
    complete = isinstance(info, dict) and info.get("complete") is True
    if failed and complete:
        raise SpecError(field, f"destination holds the complete result of spec {owner!r}: "
                        f"the partial trajectory of {name!r} is not written over it",
                        str(folder))
    if not failed and isinstance(owner, str) and owner != name:
        raise SpecError(field, f"destination holds the result of spec {owner!r}, not "
                        f"{name!r}: a run replaces only its own result", str(folder))


@contextlib.contextmanager
def destination_lock(folder: Path, field: str = "out") -> Iterator[None]:
    """Exclusive ``flock`` on ``.<name>.lock`` beside ``folder`` for the duration,
    then removal of stale temporary folders of earlier, killed runs."""
    import fcntl

    parent = folder.parent
    lock = parent / f".{folder.name}.lock"
    try:
        parent.mkdir(parents=True, exist_ok=True)
        while True:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
                mine = os.fstat(fd)
                try:
                    now = os.stat(lock, follow_symlinks=False)
                except FileNotFoundError:
                    now = None
            except BaseException:
                os.close(fd)
                raise
            if now is not None and (now.st_dev, now.st_ino) == (mine.st_dev, mine.st_ino):
                break  # the lock file we hold is still the one at that path
            os.close(fd)  # its holder removed it meanwhile: lock the new one
    except OSError as exc:
        raise SpecError(field, f"cannot write beside the destination: {exc.strerror}",
                        str(lock)) from None
    try:
        clean_debris(folder)
        yield
    finally:
        with _signals_deferred():
            with contextlib.suppress(OSError):
                os.unlink(lock)
            os.close(fd)


_DEBRIS = r"\.(?:tmp|old)-[0-9a-f]{8}"


def clean_debris(folder: Path) -> list[Path]:
    """Remove ``.<name>.tmp-*`` / ``.<name>.old-*`` left by killed runs (call under the lock)."""
    pattern = re.compile(re.escape(f".{folder.name}") + _DEBRIS)
    removed = []
    try:
        entries = list(os.scandir(folder.parent))
    except OSError:
        return removed
    for entry in entries:
        if not pattern.fullmatch(entry.name):
            continue
        path = Path(entry.path)
        if entry.is_symlink() or not entry.is_dir(follow_symlinks=False):
            with contextlib.suppress(OSError):
                path.unlink()
        else:
            shutil.rmtree(path, ignore_errors=True)
        removed.append(path)
    return removed


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold SIGINT/SIGTERM back (delivered on exit) so a critical section completes."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    except (AttributeError, OSError, ValueError):  # pragma: no cover - no POSIX signals
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _fsync_tree(folder: Path) -> None:
    """Flush the new files (sub-folders included) and the folders themselves before they
    are published (a power cut after the rename must not expose empty files under a
    result name)."""
    for p in [*Path(folder).rglob("*"), Path(folder)]:
        if p.is_symlink():
            continue
        with contextlib.suppress(OSError):
            fd = os.open(p, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)


@contextlib.contextmanager
def staging(folder: Path) -> Iterator[Path]:
    """A new, empty temporary folder beside ``folder`` (``.<name>.tmp-<8 hex>``: a name
    :func:`clean_debris` knows) for a result to be written into; removed on the way out
    unless :func:`publish` moved it into place. Call under the destination's lock."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = folder.parent / f".{folder.name}.tmp-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    try:
        yield tmp
    finally:
        if tmp.is_dir() and not tmp.is_symlink():
            shutil.rmtree(tmp, ignore_errors=True)


RECORD = "run.json"  # every result folder's record, written last


def publish(tmp: Path, folder: Path, record: dict) -> dict:
    """The one way a result folder comes into being: ``record`` with the SHA-256 of every
    file in ``tmp`` (``files``) written as ``tmp/run.json`` — last, so that a folder
    with a complete run.json has every other file —, the tree fsynced, then ``tmp``
    swapped into place as ``folder`` atomically (:func:`_swap_into_place`). Returns
    the record written."""
    record = {**record, "files": file_checksums(tmp)}
    (tmp / RECORD).write_text(json.dumps(record, indent=2, default=str))
    _fsync_tree(tmp)
    _swap_into_place(tmp, folder)
    return record


def read_record(folder: Path) -> dict | None:
    """The run.json of a result folder as a dict, or None (missing, unreadable, not an
    object)."""
    try:
        info = json.loads((Path(folder) / RECORD).read_text())
    except (OSError, ValueError):
        return None
    return info if isinstance(info, dict) else None


_RENAME_NOREPLACE, _RENAME_EXCHANGE = 1, 2
_renameat2_fn = None


def _renameat2(src: Path, dst: Path, flags: int) -> bool:
    """Linux renameat2; False where unsupported (other OS, old kernel, filesystem)."""
    global _renameat2_fn
    if _renameat2_fn is None:
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            fn = libc.renameat2
            fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                           ctypes.c_uint]
            fn.restype = ctypes.c_int
            _renameat2_fn = fn
        except (OSError, AttributeError):
            _renameat2_fn = False
    if not _renameat2_fn:
        return False
    at_fdcwd = -100
    if _renameat2_fn(at_fdcwd, os.fsencode(src), at_fdcwd, os.fsencode(dst), flags) == 0:
        return True
    import ctypes

    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(dst))


def _swap_into_place(tmp: Path, folder: Path) -> None:
    """Publish ``tmp`` as ``folder``, replacing an earlier result atomically."""
    with _signals_deferred():
        if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
            raise SpecError("out", "destination exists and is not a folder", str(folder))
        if not folder.exists():
            try:
                if _renameat2(tmp, folder, _RENAME_NOREPLACE):
                    return
            except FileExistsError:
                pass  # appeared meanwhile: exchange below
            else:
                if not folder.exists():
                    os.rename(tmp, folder)
                    return
        if _renameat2(tmp, folder, _RENAME_EXCHANGE):
            shutil.rmtree(tmp, ignore_errors=True)  # tmp now holds the previous result
            return
        old = folder.parent / f".{folder.name}.old-{uuid.uuid4().hex[:8]}"
        os.replace(folder, old)
        try:
            os.replace(tmp, folder)
        except BaseException:
            os.replace(old, folder)
            raise
        shutil.rmtree(old, ignore_errors=True)


class FolderLock:
    """An exclusive advisory lock on ``folder/.lock`` (released even on SIGKILL)."""

    def __init__(self, folder: Path):
        self.path = folder / ".lock"
        self.fd: int | None = None

    def __enter__(self):
        import fcntl

        try:  # never through a symbolic link planted at .lock (its target would be truncated)
            self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC,
                              0o644)
        except OSError as exc:
            raise SpecError("sweep.name", f"cannot lock the sweep folder: {exc.strerror}",
                            str(self.path)) from None
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self.fd)
            raise FolderBusy(f"another sweep is writing {self.path.parent}") from None
        os.ftruncate(self.fd, 0)
        os.write(self.fd, f"{os.getpid()}\n".encode())
        return self

    def __exit__(self, *exc):
        import fcntl

        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)


_RUN_DEBRIS = re.compile(r"^\.(.+?)\.(?:lock|tmp-[0-9a-f]{8}|old-[0-9a-f]{8})$")


def clean_stale(runs_dir: Path) -> int:
    """Remove what killed runs left in runs/ (temporary folders, lock files).

    Done through the runner's own per-destination lock, which deletes that
    destination's debris, so a run still writing somewhere is never disturbed.
    """
    names = sorted({m.group(1) for p in runs_dir.iterdir() if (m := _RUN_DEBRIS.match(p.name))})
    for name in names:
        with destination_lock(runs_dir / name):
            pass
    return len(names)


def atomic_write(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)

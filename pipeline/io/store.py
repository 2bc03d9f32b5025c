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

The destination rule, for every path dde writes (result and sweep folders, ``--out`` of
every command, caches and their locks; docs/reliability.md, "Threat model"):

- regular files and dde's own folders only: a symbolic link is neither followed nor
  replaced, a FIFO, device or socket is refused (:func:`check_file_destination`,
  :func:`write_file`, :func:`check_destination`);
- a folder is replaced only when its record (``run.json``) parses, is dde's (a
  ``spec_hash`` and the ``files`` it lists) and matches its entries
  (:func:`record_problem`); records are read with a size cap (:data:`MAX_RECORD_BYTES`,
  :func:`read_capped`), so a planted 400 MB ``run.json`` is refused, never loaded;
- every lock is opened with ``O_NOFOLLOW`` and never truncated (:func:`open_lock`);
- temporary names are ``.<name>.tmp-<8 hex>``, which :func:`clean_debris` and
  :func:`clean_file_debris` know;
- a write the environment fails (``ENOSPC``, a quota, a read-only file system) is an
  :class:`~dde.errors.EnvironmentFailure` naming the destination (exit 74), its
  temporary files removed.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import shutil
import signal
import stat
import uuid
from collections.abc import Iterator
from pathlib import Path

import yaml

from dde.errors import SpecError, environment_failure, is_environment_error


class FolderBusy(RuntimeError):
    """Another process holds the folder's lock."""


RECORD = "run.json"  # every result folder's record, written last
MAX_RECORD_BYTES = 16 << 20
"""The largest record dde reads back (``run.json``, ``optimize.json``, ``sweep.yaml``):
a real one is a few kB (the checksums of a result's files, its timings)."""


def read_capped(path: Path, limit: int = MAX_RECORD_BYTES) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them: opened without
    following a symbolic link and without blocking (a FIFO), checked on the open
    descriptor (regular, size), read up to ``limit + 1`` bytes. ``OSError`` when it
    cannot be read, ``ValueError`` (the reason) when it is not a small regular file."""
    flags = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise ValueError("is a symbolic link") from None
        raise
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ValueError("is not a regular file")
        if st.st_size > limit:
            raise ValueError(f"is larger than {limit >> 20} MB ({st.st_size / 1e6:.0f} MB)")
        with os.fdopen(os.dup(fd), "rb") as fh:
            data = fh.read(limit + 1)
    finally:
        os.close(fd)
    if len(data) > limit:
        raise ValueError(f"is larger than {limit >> 20} MB")
    return data


def load_json_capped(path: Path, limit: int = MAX_RECORD_BYTES) -> tuple[dict | None, str]:
    """``(the JSON object in path, "")`` or ``(None, why not)``: missing, unreadable, too
    large (:func:`read_capped`), not JSON, not an object."""
    try:
        info = json.loads(read_capped(path, limit))
    except FileNotFoundError:
        return None, "no run.json" if Path(path).name == RECORD else f"no {Path(path).name}"
    except OSError as exc:
        return None, f"{Path(path).name} cannot be read ({exc.strerror})"
    except (ValueError, RecursionError) as exc:
        return None, f"{Path(path).name} {exc}" if str(exc).startswith("is ") else \
            f"{Path(path).name} is not JSON"
    if not isinstance(info, dict):
        return None, f"{Path(path).name} is not a JSON object"
    return info, ""


def open_lock(path: Path) -> int:
    """A descriptor of the lock file ``path`` to ``flock``: created if missing (mode
    0644), never through a symbolic link (``O_NOFOLLOW``), never truncated or written,
    and only a regular file with one link (a FIFO, a device or a hard link to another
    file planted at a lock's name is refused). ``OSError`` otherwise (ELOOP for a
    link)."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC | os.O_NONBLOCK,
                 0o644)
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_nlink > 1:
            raise OSError(errno.EINVAL, "a lock file must be a regular file of its own",
                          str(path))
    except BaseException:
        os.close(fd)
        raise
    return fd


def _kind_of(mode: int) -> str:
    for test, name in ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISDIR, "a folder"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def check_file_destination(path: Path, field: str) -> None:
    """``path`` may receive a file dde writes (``dde equations --out``, a sweep table):
    missing, or a regular file (replaced by a rename, never written through). A symbolic
    link (neither followed nor replaced), a folder, a FIFO, a device or a socket is a
    :class:`SpecError` naming ``field``; so is a parent that is not a folder."""
    path = Path(path)
    if path.name in ("", ".", "..") or "\x00" in str(path):
        raise SpecError(field, "must name a file (no NUL, not '.', '..' or '/')", str(path))
    for ancestor in path.parents:
        if ancestor.exists():
            if not ancestor.is_dir():
                raise SpecError(field, "is inside a file, not a folder", str(ancestor))
            break
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise SpecError(field, f"cannot inspect the destination: {exc.strerror}",
                        str(path)) from None
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise SpecError(field, f"destination is {_kind_of(st.st_mode)}: dde writes only "
                        "regular files, and never through a link", str(path))


def write_file(path: Path, data: bytes, field: str = "out") -> None:
    """Write ``data`` as the file ``path`` atomically by the destination rule
    (:func:`check_file_destination`): a temporary ``.<name>.tmp-<8 hex>`` beside it
    (created exclusively, never through a link), fsynced, renamed over ``path``. A write
    the environment fails is an :class:`~dde.errors.EnvironmentFailure` naming ``path``;
    the temporary file is removed whatever happens."""
    path = Path(path)
    check_file_destination(path, field)
    tmp = path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex[:8]}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC,
                     0o644)
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
        check_file_destination(path, field)  # nothing planted there meanwhile
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if is_environment_error(exc):
            raise environment_failure(exc, path) from None
        raise SpecError(field, f"cannot write the destination: {exc.strerror or exc}",
                        str(path)) from None
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def environment_errors(path: Path) -> Iterator[None]:
    """An OSError the environment caused (``ENOSPC``, a quota, a read-only file system,
    :func:`~dde.errors.is_environment_error`) or a MemoryError in the block becomes an
    :class:`~dde.errors.EnvironmentFailure` naming ``path`` (exit 74); every other
    exception passes unchanged."""
    try:
        yield
    except (OSError, MemoryError) as exc:
        if is_environment_error(exc):
            raise environment_failure(exc, path) from None
        raise


def clean_file_debris(folder: Path) -> list[Path]:
    """Remove the ``.<file>.tmp-<8 hex>`` files :func:`write_file` leaves when killed in
    ``folder`` (the sweep folder's tables; call under the folder's lock). Links and
    folders of that name are removed without being followed."""
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        if re.fullmatch(r"\..+\.tmp-[0-9a-f]{8}", entry.name) and not entry.is_dir(
                follow_symlinks=False):
            with contextlib.suppress(OSError):
                os.unlink(entry.path)
            removed.append(Path(entry.path))
    return removed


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
    if folder.is_symlink():
        return False
    info, _ = load_json_capped(folder / RECORD)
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
OPTIMIZATION_FILES = {"optimization.h5", "optimize.json", "inputs.csv", "replay.yaml",
                      "replay", "correction-inputs.csv", "summary.csv", "summary.md",
                      "run.json"}


def _damaged_result_of(folder: Path, entries: set[str], name: str | None) -> bool:
    """A result of spec ``name`` whose run.json is missing or unreadable: only dde's file
    names, and its own record of the spec names that spec (a run's spec.yaml, an
    optimization's optimize.json; read with a size cap): ours to replace."""
    if name is None:
        return False
    if entries <= RESULT_FILES and "spec.yaml" in entries:
        try:
            spec = yaml.safe_load(read_capped(folder / "spec.yaml"))
        except (OSError, ValueError, yaml.YAMLError, RecursionError):
            return False
        return isinstance(spec, dict) and spec.get("name") == name
    if entries <= OPTIMIZATION_FILES and "optimize.json" in entries:
        info, _ = load_json_capped(folder / "optimize.json")
        return isinstance(info, dict) and info.get("name") == name
    return False


def record_problem(info: dict, entries: set[str]) -> str:
    """Why the record ``info`` (a run.json's object) does not make the folder holding
    ``entries`` a dde result, or "" when it does: a ``spec_hash``, a ``complete`` flag,
    the ``files`` it lists (their SHA-256 by relative path), and nothing in the folder
    but run.json and those files (a ``replay/`` sub-folder for ``replay/...``)."""
    if not isinstance(info.get("spec_hash"), str) or not isinstance(info.get("complete"),
                                                                    bool):
        return "its run.json is not a dde record (no spec_hash, no complete flag)"
    files = info.get("files")
    if not isinstance(files, dict) or not all(isinstance(k, str) for k in files):
        return "its run.json is not a dde record (no files listed)"
    listed = {RECORD, *(k.split("/", 1)[0] for k in files)}
    extra = sorted(entries - listed)
    if extra:
        shown = ", ".join(extra[:5]) + (", ..." if len(extra) > 5 else "")
        return f"it holds entries its run.json does not list ({shown})"
    return ""


def check_destination(folder: Path, field: str = "out", name: str | None = None,
                      failed: bool = False) -> None:
    """Refuse destinations that must not be replaced (SpecError, before any work).

    A symbolic link is never followed nor replaced; a file is not a folder; an
    existing non-empty folder is replaced only when it is a dde result: its run.json
    parses (read with a size cap), is dde's record and, for an explicit ``--out``
    anywhere, lists every entry of the folder (:func:`record_problem`; in
    ``results/<name>``, dde's own namespace, the owner check below is the rule). So
    ``--out ~`` must not wipe a home folder, nor
    ``name: figures`` the reproduced figures, nor ``--out DIR`` a user's folder that
    merely holds a file named ``run.json`` or ``optimize.json``. Results have kinds and
    owners: a run replaces only a result of its own spec (``name``, from its run.json),
    never a sweep's folder, and a failed run's partial result (``failed``) never
    replaces a complete result (that of a spec named ``<name>-failed``). A result of
    spec ``name`` that lost its run.json (dde's file names only, its spec.yaml naming
    the spec) is still ours.
    """
    if folder.name in ("", ".", ".."):
        raise SpecError(field, "must name a folder to create (not '.', '..' or '/')",
                        str(folder))
    try:
        st = os.lstat(folder)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise SpecError(field, f"cannot inspect the destination: {exc.strerror}",
                        str(folder)) from None
    if stat.S_ISLNK(st.st_mode):
        raise SpecError(field, "destination is a symbolic link: refusing to follow or "
                        "replace it", str(folder))
    if not stat.S_ISDIR(st.st_mode):
        raise SpecError(field, f"destination exists and is not a folder (it is "
                        f"{_kind_of(st.st_mode)})" if not stat.S_ISREG(st.st_mode) else
                        "destination exists and is not a folder", str(folder))
    try:
        entries = {p.name for p in folder.iterdir()}
    except OSError as exc:
        raise SpecError(field, f"cannot read destination: {exc.strerror}",
                        str(folder)) from None
    if entries & {"sweep.yaml", "sweep.parquet", "sweep.csv"}:
        raise SpecError(field, "destination holds a sweep (dde sweep): a run never replaces "
                        "it; give the spec another name or use --out", str(folder))
    if not entries:
        return
    info, why = load_json_capped(folder / RECORD)
    if info is not None:
        # results/<name> is dde's own namespace: a file a user dropped into a result goes
        # with it; anywhere else (--out) every entry must be the record's
        why = record_problem(info, entries if name is None else set())
    if why:
        if _damaged_result_of(folder, entries, name):
            return
        raise SpecError(field, f"destination is a non-empty folder that is not a dde result "
                        f"({why}): refusing to replace it", str(folder))
    if name is None:
        return
    owner = info.get("name")
    complete = info.get("complete") is True
    if failed and complete:
        raise SpecError(field, f"destination holds the complete result of spec {owner!r}: "
                        f"the partial trajectory of {name!r} is not written over it",
                        str(folder))
    if not failed and isinstance(owner, str) and owner != name:
        raise SpecError(field, f"destination holds the result of spec {owner!r}, not "
                        f"{name!r}: a run replaces only its own result", str(folder))


_EMERGENCY: list = []
"""What :func:`emergency_cleanup` undoes, innermost last: the staging folders and locks
this process holds (see :func:`dde.run.job.interrupts_win`)."""


@contextlib.contextmanager
def _on_emergency(undo) -> Iterator[None]:
    _EMERGENCY.append(undo)
    try:
        yield
    finally:
        with contextlib.suppress(ValueError):
            _EMERGENCY.remove(undo)


def emergency_cleanup() -> None:
    """Remove this process' staging folders and locks, innermost first, from any thread:
    what an interrupt that C code keeps from the main thread (a long MUMPS factorization
    inside IPOPT) must still undo before the process exits (the previous result is
    never touched)."""
    for undo in reversed(list(_EMERGENCY)):
        with contextlib.suppress(Exception):
            undo()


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
            fd = open_lock(lock)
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
        if is_environment_error(exc) and exc.errno not in (errno.EACCES, errno.EPERM):
            raise environment_failure(exc, lock) from None
        raise SpecError(field, f"cannot write beside the destination: {exc.strerror}",
                        str(lock)) from None
    mine = os.fstat(fd)

    def unlink_if_ours() -> None:
        now = os.stat(lock, follow_symlinks=False)
        if (now.st_dev, now.st_ino) == (mine.st_dev, mine.st_ino):
            os.unlink(lock)

    try:
        with _on_emergency(unlink_if_ours):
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

    def remove() -> None:
        if tmp.is_dir() and not tmp.is_symlink():
            shutil.rmtree(tmp, ignore_errors=True)

    try:
        with _on_emergency(remove):
            yield tmp
    finally:
        remove()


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
    return load_json_capped(Path(folder) / RECORD)[0]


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

        try:  # never through a symbolic link planted at .lock, never truncated
            self.fd = open_lock(self.path)
        except OSError as exc:
            raise SpecError("sweep.name", f"cannot lock the sweep folder: {exc.strerror}",
                            str(self.path)) from None
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self.fd)
            raise FolderBusy(f"another sweep is writing {self.path.parent}") from None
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


def atomic_write(path: Path, data: bytes, field: str = "out") -> None:
    """:func:`write_file` (the name the sweep store used)."""
    write_file(path, data, field)

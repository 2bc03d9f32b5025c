"""Tiered right-hand sides: CasADi's virtual machine first, compiled C when it pays.

The closed-loop ODE (with its work integrals) and its Jacobian can be generated as C,
compiled to a shared library keyed by a hash of the serialized function, and loaded
with ``casadi.external``. Parameters stay inputs of the compiled function, so one
library serves every parameter value.

``solver.compile``:

- ``auto`` (default): **a run never waits for gcc.** It uses the library if the cache
  has one, else the VM. After the run, a cost model decides whether compiling pays
  for later runs (:func:`build_worthwhile`): the VM costs about ``VM_NS_PER_OP`` more
  per instruction and evaluation than compiled code, gcc about ``GCC_S_PER_OP`` per
  instruction of the function and its Jacobian (superlinear above 20k); the library is
  built when the run's evaluations, repeated ``EXPECTED_RUNS`` times, save more than
  the build costs, in a detached background process (``python -m
  dde.simulate.compile_job``, one builder per library through a lock), and
  later runs pick it up. ``dde cache`` lists and clears the libraries.
- ``always``: compile now (waiting for gcc) and use the library;
- ``never``: the VM only.

The two tiers agree to round-off (measured: 8e-14 absolute on the 2D wheel's states
over 5 s, relative to states of order 1-30), not bit for bit: ``run.json`` and the
HDF5 record which tier ran (``rhs_tier``). A sweep pins the tiers of its runs to the
libraries present when it starts (:func:`pin`), so its points are bit-identical
whatever is built meanwhile. ``DDE_CACHE_DIR`` moves the cache, ``DDE_NO_COMPILE=1``
disables compilation.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca

COMPILE_THRESHOLD = 400  # SX instructions below which the VM is as fast as compiled code
# above this many instructions (function + Jacobian) gcc -O1 takes tens of seconds to
# minutes and memory in GB (measured: 1.5 GB, > 3 min for the 3D disk's Jacobian): the
# VM is used instead unless compile = always
COMPILE_MAX = 40_000
# the cost model (measured on the 2-core machine, CasADi 3.8, gcc -O1; see the docstring)
VM_NS_PER_OP = 15.0  # VM minus compiled cost per instruction evaluated [ns]
GCC_S_PER_OP = 4e-4  # gcc time per instruction of the function and its Jacobian [s]
EXPECTED_RUNS = 20  # later runs of the same structure a build is amortized over
_LOADED: dict[str, ca.Function] = {}
_CANDIDATES: dict[str, dict] = {}  # VM functions of this process that could be compiled
_PINNED: frozenset[str] | None = None  # libraries a sweep may use (None: any in the cache)
_GCC_S = [0.0]  # seconds this process waited for gcc (compile: always)


def cache_dir() -> Path:
    """The cache folder (``DDE_CACHE_DIR``, else ``~/.cache/dde/compiled``), created if
    missing; a SpecError naming the variable when it cannot be (a file in the way: exit 2
    for ``dde cache``; a run then uses the VM, :func:`cache_usable`)."""
    from dde.errors import SpecError

    env = os.environ.get("DDE_CACHE_DIR")
    try:
        base = Path(env) if env else Path.home() / ".cache" / "dde" / "compiled"
        base.mkdir(parents=True, exist_ok=True)
    except (OSError, RuntimeError) as exc:
        raise SpecError("DDE_CACHE_DIR" if env else "HOME", "the compile cache folder cannot "
                        f"be created there ({getattr(exc, 'strerror', None) or exc})",
                        env or os.environ.get("HOME")) from None
    return base


def cache_usable() -> bool:
    """Whether the cache folder exists or can be created (else runs use the VM)."""
    from dde.errors import SpecError

    try:
        cache_dir()
    except SpecError:
        return False
    return True


def _open_private(path: Path, mode: str = "w"):
    """``path`` opened for writing as a new file of this process: an existing entry there
    (a symbolic link planted in the cache, a hard link to another file) is replaced,
    never written through nor truncated (issue 31)."""
    with contextlib.suppress(FileNotFoundError):
        os.unlink(path)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC,
                 0o644)
    return os.fdopen(fd, mode)


def _open_lock(path: Path) -> int:
    """The rule of :func:`dde.io.store.open_lock` (a floor above): created if missing,
    never through a symbolic link, never truncated, a regular file with one link."""
    import stat

    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC | os.O_NONBLOCK,
                 0o644)
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode) or st.st_nlink > 1:
        os.close(fd)
        raise OSError(22, "a lock file must be a regular file of its own", str(path))
    return fd


def compiler_available() -> bool:
    return (shutil.which("gcc") is not None and not os.environ.get("DDE_NO_COMPILE")
            and cache_usable())


def dae_function(loop, quadratures: bool = False) -> ca.Function:
    """The closed loop as a CasADi DAE Function (t, x, z, p, u) → (ode, alg, quad, zero).

    The two work integrals are ordinary states of ``ode`` (not CVODES quadratures):
    CasADi evaluates quadratures through a second call of the whole function per
    step, which cost as much as the RHS itself (measured: pendulum 25 → 16.5 ms,
    2D wheel 2.1 → 1.3 ms for the same trajectory). Their error test keeps the
    energy balance accurate; their Jacobian columns are zero.

    ``quadratures``: ``quad`` holds the integrands of the run's integral metrics
    (``loop.integrands``: efforts, tracking integrals). This function is only ever
    given to the integrator on CasADi's virtual machine (never compiled: the library of
    the ODE stays the one without them), where CASADi evaluates ``quad`` apart from
    ``ode``: the integrands only, once per step, outside the error test, so the states
    are those of the run without them, bit for bit
    (:func:`dde.simulate.integrators.with_quadratures`).
    """
    empty = ca.SX.sym("empty", 0)
    quad = (ca.vertcat(*loop.integrands.values()) if quadratures and loop.integrands
            else ca.SX(0, 1))
    return ca.Function(
        "dae", [loop.t, loop.x, empty, loop.p, ca.SX.sym("u_none", 0)],
        [loop.rhs, ca.SX(0, 1), quad, ca.SX(0, 1)],
        ["t", "x", "z", "p", "u"], ["ode", "alg", "quad", "zero"],
    )


def library_key(f: ca.Function, flags: str = "-O1", jacobian: bool = True) -> str:
    return hashlib.sha256((f.serialize() + flags + str(jacobian)).encode()).hexdigest()[:20]


def library_path(key: str) -> Path:
    return cache_dir() / f"dde_{key}.so"


def compiled(f: ca.Function, flags: str = "-O1", jacobian: bool = True,
             key: str | None = None) -> ca.Function:
    """``f`` (with its Jacobian) as a compiled external function, built once per hash."""
    key = key or library_key(f, flags, jacobian)
    if key in _LOADED:
        return _LOADED[key]
    name = f"dde_{key}"
    lib = library_path(key)
    # O_NOFOLLOW, never truncated: a lock planted as a symbolic link truncated its target
    lock = _open_lock(cache_dir() / f"{name}.lock")
    fcntl.flock(lock, fcntl.LOCK_EX)  # one builder per key; the others wait, then load
    try:
        if not lib.exists():
            t0 = time.perf_counter()
            _build(f, name, lib, flags, jacobian)
            _GCC_S[0] += time.perf_counter() - t0
    finally:
        fcntl.flock(lock, fcntl.LOCK_UN)
        os.close(lock)
    ext = ca.external(name, str(lib))
    _LOADED[key] = ext
    return ext


def _build(f: ca.Function, name: str, lib: Path, flags: str, jacobian: bool = True) -> None:
    """Generate C for f and its Jacobian, compile with gcc, move into place atomically."""
    g = ca.Function(name, f.sx_in(), f.call(f.sx_in()), f.name_in(), f.name_out())
    with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        cg.add(g)
        if jacobian:
            cg.add(g.jacobian())
        cg.generate(f"{tmp}/")
        src, out = Path(tmp) / f"{name}.c", Path(tmp) / f"{name}.so"
        subprocess.run(["gcc", flags, "-fPIC", "-shared", str(src), "-o", str(out), "-lm"],
                       check=True, capture_output=True, timeout=600)
        os.replace(out, lib)  # atomic


def maybe_compiled(f: ca.Function, mode: str, jacobian: bool = True) -> ca.Function:
    """The tier of ``f`` for this run: the library (``always``; ``auto`` when the cache
    has it), else the VM function (``auto`` remembers it as a build candidate)."""
    if mode == "never" or not compiler_available():
        return f
    if mode == "always":
        return _compiled_or_vm(f, jacobian)
    n = f.n_instructions()
    if n < COMPILE_THRESHOLD or n > COMPILE_MAX // 4:  # a Jacobian is several times larger
        return f
    key = library_key(f, jacobian=jacobian)
    if key in _LOADED and (_PINNED is None or key in _PINNED):
        return _LOADED[key]
    if _PINNED is not None:  # a sweep: exactly the libraries present at its start
        return _compiled_or_vm(f, jacobian) if key in _PINNED else f
    if library_path(key).exists():
        return _compiled_or_vm(f, jacobian)
    if key not in _CANDIDATES:
        n_jac = f.jacobian().n_instructions() if jacobian else 0
        if n + n_jac <= COMPILE_MAX:
            _CANDIDATES[key] = {"f": f, "jacobian": jacobian, "n": n, "n_jac": n_jac,
                                "evals": 0, "jac_evals": 0}
    return f


def _compiled_or_vm(f: ca.Function, jacobian: bool) -> ca.Function:
    try:
        return compiled(f, jacobian=jacobian)
    except (subprocess.SubprocessError, RuntimeError, OSError):
        return f  # codegen unsupported for some node, or gcc failed: the VM still works


def gcc_waited() -> float:
    """Seconds this process has waited for gcc so far (``compile: always`` only)."""
    return _GCC_S[0]


def tier(f: ca.Function) -> str:
    """``compiled`` for a loaded library, ``vm`` for CasADi's virtual machine."""
    return "compiled" if any(f is g for g in _LOADED.values()) else "vm"


def note_evaluations(f: ca.Function, evals: int, jac_evals: int = 0) -> None:
    """Count evaluations of a VM function that could be compiled (for the cost model)."""
    for c in _CANDIDATES.values():
        if c["f"] is f:
            c["evals"] += int(evals)
            c["jac_evals"] += int(jac_evals)


def gcc_seconds(n_ops: int) -> float:
    """Predicted gcc -O1 time for a function and its Jacobian of ``n_ops`` instructions
    (measured: 5.6k → 2.1 s, 21k → 8.9 s, 99k → 315 s)."""
    return GCC_S_PER_OP * n_ops * max(1.0, n_ops / 20_000.0)


def worth_building(c: dict) -> bool:
    saved = EXPECTED_RUNS * VM_NS_PER_OP * 1e-9 * (c["evals"] * c["n"] + c["jac_evals"]
                                                   * c["n_jac"])
    return saved > gcc_seconds(c["n"] + c["n_jac"])


def build_worthwhile(background: bool = True) -> list[str]:
    """Build (in detached background processes) the libraries the cost model says pay
    for later runs; returns their keys. Nothing when a sweep pinned its tiers."""
    if _PINNED is not None or not compiler_available():
        return []
    started = []
    for key, c in list(_CANDIDATES.items()):
        if not worth_building(c) or library_path(key).exists():
            continue
        _CANDIDATES.pop(key)
        if background:
            _spawn_build(key, c["f"], c["jacobian"])
        else:
            compiled(c["f"], jacobian=c["jacobian"], key=key)
        started.append(key)
    return started


def _spawn_build(key: str, f: ca.Function, jacobian: bool) -> None:
    """Start ``python -m dde.simulate.compile_job`` detached from this process."""
    import sys

    job = cache_dir() / f"dde_{key}.pending"
    if job.exists():
        return  # another process started this build
    tmp = job.with_suffix(f".tmp-{os.getpid()}")
    try:
        with _open_private(tmp) as fh:
            fh.write(f.serialize())
        os.replace(tmp, job)
        log = _open_private(cache_dir() / f"dde_{key}.log")  # handed to the child
    except OSError:
        tmp.unlink(missing_ok=True)
        return  # the cache is not writable: no background build, the VM goes on
    try:
        subprocess.Popen(
            [sys.executable, "-m", "dde.simulate.compile_job", key, "1" if jacobian else "0"],
            stdin=subprocess.DEVNULL, stdout=log, stderr=log, start_new_session=True,
            close_fds=True, env={**os.environ, "PYTHONPATH": _package_root()})
    except OSError:
        job.unlink(missing_ok=True)
    finally:
        log.close()


def _package_root() -> str:
    root = str(Path(__file__).resolve().parents[2])
    extra = os.environ.get("PYTHONPATH")
    return root + (os.pathsep + extra if extra else "")


def pin(libraries: frozenset[str] | None) -> None:
    """Use exactly ``libraries`` (keys) for ``auto`` functions, building any missing one
    locally; ``None`` returns to the default (whatever the cache holds)."""
    global _PINNED
    _PINNED = None if libraries is None else frozenset(libraries)


def snapshot() -> frozenset[str]:
    """The keys of the libraries in the cache now (what a sweep pins)."""
    if not cache_usable():
        return frozenset()
    return frozenset(p.stem.removeprefix("dde_") for p in cache_dir().glob("dde_*.so"))


def cache_entries() -> list[dict]:
    """The cache's libraries and pending builds, for ``dde cache list``."""
    out = []
    for p in sorted(cache_dir().glob("dde_*")):
        if p.suffix in (".so", ".pending"):
            try:
                st = p.stat()
            except OSError:  # a dangling link: not an entry
                continue
            out.append({"key": p.stem.removeprefix("dde_"), "state":
                        "compiled" if p.suffix == ".so" else "building", "bytes": st.st_size,
                        "mtime": st.st_mtime})
    return out


def clear_cache() -> int:
    """Remove every library, pending build, lock and log; returns the files removed."""
    n = 0
    for p in cache_dir().glob("dde_*"):
        if p.is_file() or p.is_symlink():
            try:
                lock = _open_lock(cache_dir() / f"{p.stem}.lock")
            except OSError:  # a link or a special file at the lock's name: removed
                p.unlink(missing_ok=True)
                n += 1
                continue
            try:
                fcntl.flock(lock, fcntl.LOCK_EX)  # never under a running builder
                p.unlink(missing_ok=True)
            finally:
                os.close(lock)
            n += 1
    return n

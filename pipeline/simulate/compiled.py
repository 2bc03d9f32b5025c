"""Compiled right-hand sides: C code from CasADi, built once with gcc, cached on disk.

The closed-loop ODE (with its work integrals) and its Jacobian are generated as C,
compiled to a shared library keyed by a hash of the serialized function, and
loaded with ``casadi.external``; later processes reuse the library (compiling
makes the RHS several times faster; the cache makes it free after the first build;
docs/architecture.md, "Performance"). Parameters stay inputs of the compiled
function, so one library serves every parameter value. Set ``DDE_CACHE_DIR`` to move
the cache, ``DDE_NO_COMPILE=1`` to disable compilation (CasADi's virtual machine is
used instead).
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

COMPILE_THRESHOLD = 400  # SX instructions below which the VM is as fast as compiled code
# above this many instructions (function + Jacobian) gcc -O1 takes tens of seconds to
# minutes and memory in GB (measured: 1.5 GB, > 3 min for the 3D disk's Jacobian): the
# VM is used instead unless compile = always
COMPILE_MAX = 40_000
_LOADED: dict[str, ca.Function] = {}


def cache_dir() -> Path:
    env = os.environ.get("DDE_CACHE_DIR")
    base = Path(env) if env else Path.home() / ".cache" / "dde" / "compiled"
    base.mkdir(parents=True, exist_ok=True)
    return base


def compiler_available() -> bool:
    return shutil.which("gcc") is not None and not os.environ.get("DDE_NO_COMPILE")


def dae_function(loop) -> ca.Function:
    """The closed loop as a CasADi DAE Function (t, x, z, p, u) → (ode, alg, quad, zero).

    The two work integrals are ordinary states of ``ode`` (not CVODES quadratures):
    CasADi evaluates quadratures through a second call of the whole function per
    step, which cost as much as the RHS itself (measured: pendulum 25 → 16.5 ms,
    2D wheel 2.1 → 1.3 ms for the same trajectory). Their error test keeps the
    energy balance accurate; their Jacobian columns are zero.
    """
    empty = ca.SX.sym("empty", 0)
    return ca.Function(
        "dae", [loop.t, loop.x, empty, loop.p, ca.SX.sym("u_none", 0)],
        [loop.rhs, ca.SX(0, 1), ca.SX(0, 1), ca.SX(0, 1)],
        ["t", "x", "z", "p", "u"], ["ode", "alg", "quad", "zero"],
    )


def compiled(f: ca.Function, flags: str = "-O1", jacobian: bool = True) -> ca.Function:
    """``f`` (with its Jacobian) as a compiled external function, built once per hash."""
    key = hashlib.sha256((f.serialize() + flags + str(jacobian)).encode()).hexdigest()[:20]
    if key in _LOADED:
        return _LOADED[key]
    name = f"dde_{key}"
    lib = cache_dir() / f"{name}.so"
    lock = open(cache_dir() / f"{name}.lock", "w")  # noqa: SIM115 - held while building
    fcntl.flock(lock, fcntl.LOCK_EX)  # one builder per key; the others wait, then load
    try:
        if not lib.exists():
            _build(f, name, lib, flags, jacobian)
    finally:
        fcntl.flock(lock, fcntl.LOCK_UN)
        lock.close()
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
    """``compiled(f)`` when it pays off and works; the VM function otherwise."""
    if not should_compile(f, mode, jacobian):
        return f
    try:
        return compiled(f, jacobian=jacobian)
    except (subprocess.SubprocessError, RuntimeError, OSError):
        return f  # codegen unsupported for some node, or gcc failed: the VM still works


def should_compile(f: ca.Function, mode: str, jacobian: bool = True) -> bool:
    if mode == "never" or not compiler_available():
        return False
    if mode == "always":
        return True
    n = f.n_instructions()
    if n < COMPILE_THRESHOLD or n > COMPILE_MAX // 4:  # a Jacobian is several times larger
        return False
    return n + (f.jacobian().n_instructions() if jacobian else 0) <= COMPILE_MAX

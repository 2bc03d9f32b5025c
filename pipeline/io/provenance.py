"""Where a result comes from: dde and its dependencies' versions, the git checkout,
the platform, and how the run was asked for (command line, overrides)."""

from __future__ import annotations

import functools
import platform
import subprocess
import sys
from importlib import metadata
from pathlib import Path

from dde.version import __version__

PACKAGES = ("numpy", "scipy", "casadi", "scikit-sundae", "h5py", "rerun-sdk", "pandas",
            "pydantic")


@functools.cache
def git_state() -> dict[str, object]:
    """``{"commit": short hash, "dirty": bool}`` of the checkout dde runs from, or
    ``{"commit": "not a git checkout"}`` (an installed package). Asked once per process."""
    where = Path(__file__).resolve().parent
    try:
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], capture_output=True,
                             text=True, timeout=5, cwd=where)
        if top.returncode != 0 or not (where.is_relative_to(Path(top.stdout.strip()))):
            return {"commit": "not a git checkout"}
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, timeout=5, cwd=where).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10, cwd=where).stdout
        return {"commit": commit or "unknown", "dirty": bool(dirty.strip())}
    except (OSError, subprocess.SubprocessError, ValueError):
        return {"commit": "not a git checkout"}


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "not installed"


@functools.cache
def versions() -> dict[str, str]:
    """dde, Python and the numerical stack, with SUNDIALS as CasADi ships it."""
    out = {"dde": __version__, "python": platform.python_version()}
    out.update({name: _version(name) for name in PACKAGES})
    # CVODES runs inside CasADi, whose bundled SUNDIALS reports no version; the gear
    # formulation's IDAS runs through scikit-sundae, which does
    out["sundials"] = (f"bundled with casadi {out['casadi']} (cvodes, idas plugins; casadi "
                       "reports no SUNDIALS version)")
    out["sundials_scikit_sundae"] = _sksundae_sundials()
    return out


def _sksundae_sundials() -> str:
    """The SUNDIALS version that scikit-sundae (the gear formulation's IDAS) was built on,
    read from the build configuration it installs (``sksundae/py_config.pxi``) without
    importing it: the import costs 0.55 s (it loads scipy.optimize), every run, and the
    answer must not depend on what this process imported before."""
    import importlib.util
    import re

    try:
        spec = importlib.util.find_spec("sksundae")
    except (ImportError, ValueError):
        spec = None
    if spec is None or not spec.submodule_search_locations:
        return "not installed"
    config = Path(next(iter(spec.submodule_search_locations))) / "py_config.pxi"
    try:
        found = re.search(r'SUNDIALS_VERSION\s*=\s*"([^"]+)"', config.read_text())
    except OSError:
        found = None
    return found.group(1) if found else "unknown"


def provenance(invocation: dict | None = None) -> dict[str, object]:
    """Everything ``run.json`` and the HDF5 file record about the run's origin."""
    return {"versions": versions(), "git": git_state(),
            "platform": f"{platform.system()} {platform.release()} {platform.machine()}",
            "invocation": invocation or {"argv": list(sys.argv)}}

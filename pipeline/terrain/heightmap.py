"""Terrain from a sampled height grid, interpolated by cubic splines."""

from __future__ import annotations

import hashlib
import math
import os
import re
import stat
from pathlib import Path
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from dde.config import ComponentConfig, param, typed
from dde.errors import SpecError
from dde.terrain import _validate as V
from dde.terrain.base import Terrain, register_terrain

SUFFIXES = (".npy", ".csv", ".txt")


MAX_CELLS = 100_000_000  # the loader's own ceiling; a spec's budget is limits.heightmap_cells
CSV_BYTES_PER_CELL = 2  # a CSV cell takes at least a digit and a separator


def _resolve(file: Any, path: str, base_dir: Any) -> Path:
    p = Path(os.path.expanduser(os.fspath(file)))
    if not p.is_absolute() and base_dir is not None:
        p = Path(base_dir) / p
    if p.suffix.lower() not in SUFFIXES:
        raise SpecError(path, "unsupported heightmap file type", value=str(file),
                        valid=list(SUFFIXES))
    try:
        st = p.stat()
    except OSError:
        raise SpecError(path, "heightmap file not found", value=str(p)) from None
    if not stat.S_ISREG(st.st_mode):
        raise SpecError(path, "heightmap must be a regular file (not a directory, device "
                        "or FIFO)", value=str(p))
    return p


def _npy_header(p: Path, path: str) -> tuple[tuple[int, ...], np.dtype, bool]:
    """Shape, dtype and Fortran order of a ``.npy`` file, read from its header only."""
    from numpy.lib import format as npf

    try:
        with open(p, "rb") as fh:
            version = npf.read_magic(fh)
            if version == (1, 0):
                shape, fortran, dtype = npf.read_array_header_1_0(fh)
            else:
                shape, fortran, dtype = npf.read_array_header_2_0(fh)
    except (OSError, ValueError, SyntaxError, TypeError) as exc:
        raise SpecError(path, f"not a readable .npy file ({type(exc).__name__})",
                        value=str(p)) from None
    return tuple(shape), np.dtype(dtype), bool(fortran)


def grid_cells(file: Any, path: str, base_dir: Any = None) -> int:
    """Cells of a heightmap file, from the ``.npy`` header or (``.csv``/``.txt``) an upper
    bound from the file size; nothing else is read. The dtype and rank are checked."""
    p = _resolve(file, path, base_dir)
    if p.suffix.lower() != ".npy":
        return p.stat().st_size // CSV_BYTES_PER_CELL + 1
    shape, dtype, _ = _npy_header(p, path)
    if dtype.kind not in "fiu" or dtype.fields is not None or dtype.subdtype is not None:
        raise SpecError(path, "heightmap values must be real numbers (a float or integer "
                        f".npy array), not dtype {dtype.str}", value=str(p),
                        valid=["float64", "float32", "int64", "..."])
    if len(shape) != 2:
        raise SpecError(path, "must be a 2D grid", value=f"array of shape {shape}")
    return int(math.prod(shape))


def _load_grid(file: str, path: str, base_dir: Any) -> tuple[np.ndarray, Path]:
    """The grid of a heightmap file: header checked first (dtype, rank, cells within
    ``MAX_CELLS``), a ``.npy`` memory-mapped (never unpickled); the file's content is
    never quoted in an error (the path may point at any file)."""
    cells = grid_cells(file, path, base_dir)
    p = _resolve(file, path, base_dir)
    if cells > MAX_CELLS:
        raise SpecError(path, f"heightmap larger than {MAX_CELLS} cells", value=str(p))
    try:
        if p.suffix.lower() == ".npy":
            arr = np.load(p, allow_pickle=False, mmap_mode="r")
        else:
            arr = np.loadtxt(p, delimiter=",", ndmin=2)
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        where = re.search(r"(?:at )?row \d+, column \d+|line \d+", str(exc))
        detail = f" at {where.group(0).removeprefix('at ')}" if where else ""
        raise SpecError(path, "cannot read heightmap file: not a grid of comma-separated "
                        f"numbers{detail}", value=str(p)) from None
    return arr, p


def _required_extent(v: Any, path: str) -> tuple[float, float]:
    if v is None:
        raise SpecError(path, "is required for a heightmap")
    return V.extent(v, path)


class HeightmapTerrain(Terrain):
    """Sampled grid. Parameters: file (.npy 2D array or .csv grid) or values (2D list),
    x_extent [x0, x1] (m, required), y_extent [y0, y1] (m, required), indexing ("ij":
    values[i, j] is the height at (x_i, y_j), default; "xy": rows are y, as in an image or
    numpy.meshgrid), offset (m, default 0), scale (-, default 1).
    z = offset + scale · S(x, y), S the interpolating bicubic spline of the grid (no thesis
    equation).

    The grid is at least 4 x 4 and evenly spaced over the extents. Outside the extents the
    input is clamped to the border, so the height continues constant across it.

    Numpy side: ``scipy.interpolate.RectBivariateSpline`` (s = 0) with its analytic
    derivatives. Symbolic side: ``casadi.interpolant(name, "bspline", ...)``, a CasADi
    Function: ``requires_mx = True`` tells the engine to build the model on MX (CasADi 3.8
    also accepts SX call nodes, but MX is the supported path). The two splines are both
    not-a-knot cubic interpolants and agree to round-off on the tests' grids.

    Only ``offset`` and ``scale`` are symbolic parameters; the grid values and extents are
    baked into the interpolant, so ``structure()`` carries a SHA-256 of them.
    """

    type_name: ClassVar[str] = "heightmap"
    needs_base_dir: ClassVar[bool] = True
    requires_mx: ClassVar[bool] = True
    formula: ClassVar[str] = "z = offset + scale * bicubic_spline(grid)(x, y)"
    thesis: ClassVar[str] = "-"

    class Config(ComponentConfig):
        """Per-field checks; the grid itself (exactly one of file and values, its shape
        and values) is checked when it is read."""

        file: Any = param(None, "-", "path of a .npy 2D array or a .csv grid (or give values)")
        values: Any = param(None, "m", "inline 2D list of heights (instead of file)")
        x_extent: typed(_required_extent) = param(
            None, "m", "required: [x0, x1] of the first and last grid column")
        y_extent: typed(_required_extent) = param(
            None, "m", "required: [y0, y1] of the first and last grid row")
        indexing: typed(V.choice, ["ij", "xy"]) = param(
            "ij", "-", "'ij': values[i][j] at (x_i, y_j); 'xy': rows are y")
        offset: typed(V.number) = param(0.0, "m", "added to the interpolated height")
        scale: typed(V.number) = param(1.0, "-", "multiplies the interpolated height")

    def __init__(
        self,
        file: str | os.PathLike | None = None,
        values: Any = None,
        x_extent: Any = None,
        y_extent: Any = None,
        indexing: str = "ij",
        offset: float = 0.0,
        scale: float = 1.0,
        *,
        spec_path: str = "terrain",
        base_dir: Any = None,
    ):
        c = self.configure(spec_path, file=file, values=values, x_extent=x_extent,
                           y_extent=y_extent, indexing=indexing, offset=offset, scale=scale)
        self.indexing = c.indexing
        if (file is None) == (values is None):
            raise SpecError(
                f"{spec_path}.file",
                "give exactly one of 'file' and 'values'",
                value={"file": file, "values": None if values is None else "..."},
            )
        self.file: str | None = None
        self.resolved_file: Path | None = None
        if file is not None:
            if not isinstance(file, (str, os.PathLike)):
                raise SpecError(f"{spec_path}.file", "must be a path string", value=file)
            self.file = os.fspath(file)
            raw, self.resolved_file = _load_grid(self.file, f"{spec_path}.file", base_dir)
            where = f"{spec_path}.file"
        else:
            where = f"{spec_path}.values"
            try:
                raw = np.asarray(values, dtype=float)
            except (TypeError, ValueError) as exc:
                raise SpecError(where, "must be a 2D list of numbers", value=values) from exc
        if raw.ndim != 2:
            raise SpecError(where, "must be a 2D grid", value=f"array of shape {raw.shape}")
        if not np.all(np.isfinite(raw)):
            raise SpecError(where, "grid contains non-finite values (NaN or inf)")
        grid = np.array(raw.T if self.indexing == "xy" else raw, dtype=float, order="C")
        if min(grid.shape) < 4:
            raise SpecError(
                where,
                "grid must have at least 4 points along x and y for a cubic spline",
                value=f"{grid.shape[0]} x {grid.shape[1]} (x by y)",
            )
        for name, val in (("x_extent", x_extent), ("y_extent", y_extent)):
            if val is None:
                raise SpecError(f"{spec_path}.{name}", "is required for a heightmap")
        self.x_extent, self.y_extent = c.x_extent, c.y_extent
        self.offset, self.scale = c.offset, c.scale

        self.grid = grid  # shape (nx, ny): grid[i, j] = S(x_i, y_j)
        self.grid.setflags(write=False)
        self.xgrid = np.linspace(*self.x_extent, grid.shape[0])
        self.ygrid = np.linspace(*self.y_extent, grid.shape[1])
        h = hashlib.sha256()
        h.update(np.asarray(grid.shape, dtype=np.int64).tobytes())
        h.update(np.asarray(self.x_extent + self.y_extent, dtype=float).tobytes())
        h.update(grid.tobytes())
        self.digest = h.hexdigest()
        from scipy.interpolate import RectBivariateSpline  # lazy: a 1.4 s import

        self._spline = RectBivariateSpline(self.xgrid, self.ygrid, grid, kx=3, ky=3, s=0)
        self._interp: ca.Function | None = None

    # -- evaluation ----------------------------------------------------------------------
    @property
    def interpolant(self) -> ca.Function:
        """The CasADi bspline interpolant S([x; y]) (built on first use)."""
        if self._interp is None:
            self._interp = ca.interpolant(
                f"heightmap_{self.digest[:12]}",
                "bspline",
                [self.xgrid, self.ygrid],
                self.grid.ravel(order="F"),
            )
        return self._interp

    def parameters(self) -> dict[str, float]:
        return {"offset": self.offset, "scale": self.scale}

    def _height(self, x, y, p, m):
        if m.name == "casadi":
            xc = ca.fmin(ca.fmax(x, self.x_extent[0]), self.x_extent[1])
            yc = ca.fmin(ca.fmax(y, self.y_extent[0]), self.y_extent[1])
            s = self.interpolant(ca.vertcat(xc, yc))
        else:
            s = self._ev(x, y, 0, 0)
        return p["offset"] + p["scale"] * s

    def _ev(self, x, y, dx: int, dy: int):
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        xc = np.clip(xb, *self.x_extent)
        yc = np.clip(yb, *self.y_extent)
        out = self._spline.ev(xc.ravel(), yc.ravel(), dx=dx, dy=dy).reshape(xb.shape)
        if dx:
            out = np.where(xc == xb, out, 0.0)
        if dy:
            out = np.where(yc == yb, out, 0.0)
        return out if out.ndim else float(out)

    def _grad_np(self, x, y, p):
        k = p["scale"]
        return k * self._ev(x, y, 1, 0), k * self._ev(x, y, 0, 1)

    def _hess_np(self, x, y, p):
        k = p["scale"]
        return k * self._ev(x, y, 2, 0), k * self._ev(x, y, 1, 1), k * self._ev(x, y, 0, 2)

    # -- identity --------------------------------------------------------------------------
    def structure(self) -> dict:
        return {
            "type": "heightmap",
            "grid_sha256": self.digest,
            "shape": list(self.grid.shape),
            "x_extent": list(self.x_extent),
            "y_extent": list(self.y_extent),
        }

    def to_spec(self) -> dict:
        spec: dict[str, Any] = {"type": "heightmap"}
        if self.file is not None:
            spec["file"] = self.file
        else:
            g = self.grid.T if self.indexing == "xy" else self.grid
            spec["values"] = g.tolist()
        spec.update(
            x_extent=list(self.x_extent),
            y_extent=list(self.y_extent),
            indexing=self.indexing,
            offset=self.offset,
            scale=self.scale,
        )
        return spec


register_terrain(HeightmapTerrain)

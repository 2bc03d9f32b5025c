"""The figure/table registry and what each entry reports to REPRODUCTION.md."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from pipeline.io.hdf5 import read_trajectory
from pipeline.registry import Registry, import_package_modules


@dataclass
class Comparison:
    quantity: str
    thesis: str
    reproduced: str
    note: str = ""


@dataclass
class Outcome:
    """What a drawn figure or table tells the reproduction report."""

    files: list[Path]
    comparisons: list[Comparison] = field(default_factory=list)
    verdict: str = "qualitatively reproduced"
    reason: str = ""
    assumptions: list[str] = field(default_factory=list)
    table_md: str = ""


@dataclass
class Entry:
    key: str  # "fig-4.2" or "table-5.2"
    caption: str
    experiments: list[str]
    draw: Callable[[Path, Path], Outcome]  # draw(results_root, out_folder)


def _discover() -> None:
    import_package_modules("pipeline.figures", skip=("base", "style"))


REGISTRY: Registry[Entry] = Registry("figure", discover=_discover)


def register(key: str, caption: str, experiments: list[str]):
    """Register ``draw(results_root, out_folder) -> Outcome`` as figure/table ``key``."""

    def deco(fn):
        REGISTRY.register(key, Entry(key, caption, experiments, fn))
        return fn

    return deco


def load(results: Path, name: str):
    """Trajectory and attributes of one experiment (figures read HDF5 only)."""
    return read_trajectory(results / name / "trajectory.h5")


def fmt(v: float, digits: int = 4) -> str:
    """A number for the report; NaN (not applicable, not reached) shows as —."""
    return "—" if v != v else f"{v:.{digits}g}"

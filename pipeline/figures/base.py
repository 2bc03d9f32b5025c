"""The figure/table registry and what each entry reports to REPRODUCTION.md.

Every :class:`Outcome` carries one verdict from a fixed vocabulary, checked when the
outcome is made (an unknown verdict is an error, not a row in the report):

- thesis entries: :data:`VERDICTS` (``reproduced``, ``reproduced in shape``, ``differs``,
  ``not a data figure``);
- entries beyond the thesis (registry keys containing ``ext-``, or dde's own studies):
  :data:`BEYOND_VERDICTS` (``target met``, ``consistent with the target``,
  ``target missed``, ``new result``).

The definitions below are printed at the top of results/REPRODUCTION.md.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dde.io.hdf5 import read_trajectory
from dde.registry import Registry, import_package_modules

VERDICTS: dict[str, str] = {
    "reproduced": "the thesis states a number or a formula, and dde's value agrees with it "
                  "within the tolerance stated in the entry",
    "reproduced in shape": "the thesis states only a qualitative result (a trend, a sign, an "
                           "ordering, a shape) or leaves out what is needed to set the run up "
                           "exactly; dde shows that result. No number is claimed to match",
    "differs": "a claim of the thesis does not hold in dde; the entry says what differs and "
               "why, and names its entry in docs/errata.md",
    "not a data figure": "the thesis figure is a schematic or an illustration, not a result; "
                         "the entry says what dde draws in its place",
}
BEYOND_VERDICTS: dict[str, str] = {
    "target met": "a study beyond the thesis reached the target its issue states (a rate "
                  "target: the lower end of its 95 % interval meets it)",
    "consistent with the target": "a rate target that the measured rate meets but the lower "
                                  "end of its 95 % interval does not: too few runs to decide; "
                                  "the entry gives the interval and how many runs would "
                                  "decide it",
    "target missed": "a study beyond the thesis did not reach the target its issue states; "
                     "the entry gives the measured value",
    "new result": "a study beyond the thesis with no stated target: reported, not judged",
}
ALL_VERDICTS = {**VERDICTS, **BEYOND_VERDICTS}


def is_beyond(key: str) -> bool:
    """Whether registry entry ``key`` belongs to "Beyond the thesis" (its key holds 'ext-')."""
    return "ext-" in key


@dataclass
class Comparison:
    quantity: str
    thesis: str
    reproduced: str
    note: str = ""


@dataclass
class Outcome:
    """What a drawn figure or table tells the reproduction report.

    ``verdict`` must be one of :data:`ALL_VERDICTS`. ``reproduced`` needs the
    ``tolerance`` it was judged with; ``differs`` needs a ``reason`` (and, where the
    difference is known, the ``errata`` heading of docs/errata.md that explains it);
    ``not a data figure`` needs a ``reason`` saying what dde shows instead. An entry
    that states a ``tolerance`` is judged by it: ``reproduced`` when met, ``differs``
    (with the reason) when missed, never ``reproduced in shape``.
    """

    files: list[Path]
    comparisons: list[Comparison] = field(default_factory=list)
    verdict: str = "reproduced in shape"
    reason: str = ""
    assumptions: list[str] = field(default_factory=list)
    table_md: str = ""
    tolerance: str = ""
    errata: str = ""

    def __post_init__(self) -> None:
        if self.verdict not in ALL_VERDICTS:
            raise ValueError(f"unknown verdict {self.verdict!r}; valid: "
                             + ", ".join(repr(v) for v in ALL_VERDICTS))
        if self.verdict == "reproduced" and not self.tolerance.strip():
            raise ValueError("verdict 'reproduced' needs the tolerance it was judged with")
        if self.verdict in ("differs", "not a data figure") and not self.reason.strip():
            raise ValueError(f"verdict {self.verdict!r} needs a reason")
        if self.tolerance.strip() and self.verdict not in ("reproduced", "differs"):
            raise ValueError(f"an entry with a stated tolerance is 'reproduced' (met) or "
                             f"'differs' (missed, with the reason), not {self.verdict!r}")


@dataclass
class Entry:
    key: str  # "fig-4.2" or "table-5.2"
    caption: str
    experiments: list[str]
    draw: Callable[[Path, Path], Outcome]  # draw(results_root, out_folder)


def _discover() -> None:
    import_package_modules("dde.figures", skip=("base", "style"))


REGISTRY: Registry[Entry] = Registry("figure", discover=_discover)


def register(key: str, caption: str, experiments: list[str]):
    """Register ``draw(results_root, out_folder) -> Outcome`` as figure/table ``key``."""

    def deco(fn):
        REGISTRY.register(key, Entry(key, caption, experiments, fn))
        return fn

    return deco


class NotCanonical(ValueError):
    """A figure's input is not the canonical result of its spec."""


def is_canonical(folder: Path) -> bool:
    """``folder/run.json`` says ``canonical: true``: the spec as written, in its own
    ``results/<name>/`` (docs/output-format.md, "Run identity")."""
    from dde.io.store import read_record  # a size cap: a planted huge run.json is not read

    info = read_record(folder)
    return isinstance(info, dict) and info.get("canonical") is True


def load(results: Path, name: str):
    """Trajectory and attributes of one experiment (figures read HDF5 only).

    Only a canonical result is read (run.json ``canonical: true``): a run with
    overrides that ``--out`` put at ``results/<name>/`` raises :class:`NotCanonical`.
    A nested name (an optimization's ``<name>/replay``) is its parent's to check."""
    folder = results / name
    if "/" not in name and not is_canonical(folder):
        raise NotCanonical(f"{folder} is not the canonical result of spec {name} "
                           "(canonical: false or no run.json: a run with overrides?); "
                           "rerun the spec as written")
    return read_trajectory(folder / "trajectory.h5")


def input_effort(results: Path, name: str, tr, signal: str, t_end: float | None = None
                 ) -> float:
    """∫ u² dt of the input ``signal`` of run ``name``: the integrator's quadrature
    (``effort_<signal>`` of its summary, carried by CVODES over the run's horizon), up to
    ``t_end`` when that ends before the run does: the quadrature less the tail after
    ``t_end`` (a trapezoid on the output grid of the tail only, where the figures that ask
    for it have a smooth input: the schedules after their planned arrival). A sum on the
    output grid across an optimum's mesh points, where u jumps, is 0.6 % high (Table 5.2:
    4823.4 against 4796.1), hence the quadrature."""
    from dde.io.summary import read_summary

    row = read_summary(results / name) or {}
    quad = row.get(f"effort_{signal}")
    u2 = tr.column(signal) ** 2
    if quad is None or not np.isfinite(quad):  # an integrator without quadratures
        m = tr.t <= (tr.t[-1] if t_end is None else t_end) + 1e-9
        return float(np.trapezoid(u2[m], tr.t[m]))
    if t_end is None or t_end >= tr.t[-1] - 1e-9:
        return float(quad)
    tail = tr.t > t_end
    t_tail = np.concatenate([[t_end], tr.t[tail]])
    u2_tail = np.concatenate([[np.interp(t_end, tr.t, u2)], u2[tail]])
    return float(quad - np.trapezoid(u2_tail, t_tail))


def optimize_record(results: Path, name: str) -> dict:
    """``results/<name>/optimize.json`` (the optimizer's statistics and the replay's
    checks, written by ``dde optimize``), or {} where there is none."""
    from dde.io.store import load_json_capped  # a size cap, as for every record

    return load_json_capped(results / name / "optimize.json")[0] or {}


def not_reached(files: list[Path], x_end: float, needed: float, what: str) -> Outcome:
    """The outcome of a run that stops before the feature its figure is about: the claim
    cannot be seen in the data (a horizon shortened by ``make reproduce QUICK=1``)."""
    return Outcome(
        files, [Comparison("distance travelled", f"past x = {needed:g} m", f"ends at x = "
                           f"{x_end:.3g} m")],
        verdict="differs",
        reason=f"the run ends at x = {x_end:.3g} m, before it has crossed {what} (x = "
               f"{needed:g} m): nothing to judge (a shortened horizon, QUICK mode?)")


def ended_before(files: list[Path], t_end: float, needed: float, what: str) -> Outcome:
    """:func:`not_reached` in time: the run ends at ``t_end``, before ``needed`` s, the
    end of the window its figure's numbers are measured in."""
    return Outcome(
        files, [Comparison("time simulated", f"past t = {needed:.4g} s", f"ends at t = "
                           f"{t_end:.4g} s")],
        verdict="differs",
        reason=f"the run ends at t = {t_end:.4g} s, before {what} (t = {needed:.4g} s): "
               "nothing to judge (a shortened horizon, QUICK mode?)")


def fmt(v: float, digits: int = 4) -> str:
    """A number for the report; NaN (not applicable, not reached) shows as —."""
    return "—" if v != v else f"{v:.{digits}g}"

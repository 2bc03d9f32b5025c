"""results/REPRODUCTION.md: the verdict of every thesis figure and table, beside the thesis.

Layout: the verdict vocabulary (defined at the top, enforced by
:class:`dde.figures.base.Outcome`), the tally, one summary row per thesis entry,
the calibrated parameters with their sensitivity (:mod:`dde.figures.calibrated`),
"Beyond the thesis" (every registry key containing ``ext-``, and dde's own studies, with
their own verdict wording), then one section per entry and the failures.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path

ERRATA = "docs/errata.md"


@dataclass
class Failure:
    """A figure or table that could not be drawn (one clean line for the report)."""

    key: str
    message: str


def anchor(heading: str) -> str:
    """The GitHub anchor of a markdown heading (lower case, punctuation dropped)."""
    out = []
    for ch in heading.strip().lower():
        if ch.isalnum() or ch in "-_":
            out.append(ch)
        elif ch == " ":
            out.append("-")
    return "".join(out)


def tally(outcomes) -> Counter:
    """Verdict -> count over ``outcomes`` [(key, Outcome | Failure)]; failures as 'failed'."""
    return Counter("failed" if isinstance(oc, Failure) else oc.verdict for _, oc in outcomes)


def tally_line(outcomes) -> str:
    """'5 reproduced, 14 reproduced in shape, …; beyond the thesis: …; 0 failed'."""
    from dde.figures import BEYOND_VERDICTS, VERDICTS

    c = tally(outcomes)
    thesis = ", ".join(f"{c[v]} {v}" for v in VERDICTS)
    beyond = ", ".join(f"{c[v]} {v}" for v in BEYOND_VERDICTS)
    return f"{thesis}; beyond the thesis: {beyond}; {c['failed']} failed"


def _sections(outcomes):
    """(thesis, calibrated, beyond) lists of (key, outcome) in registry order."""
    from dde.figures import BEYOND_VERDICTS, is_beyond
    from dde.figures.calibrated import CALIBRATED

    calibrated_keys = {c.figure for c in CALIBRATED if c.figure}
    thesis, calibrated, beyond = [], [], []
    for key, oc in outcomes:
        if key in calibrated_keys:
            calibrated.append((key, oc))
        elif is_beyond(key) or (not isinstance(oc, Failure) and oc.verdict in BEYOND_VERDICTS):
            beyond.append((key, oc))
        else:
            thesis.append((key, oc))
    return thesis, calibrated, beyond


def _verdict_cell(oc) -> str:
    return f"**failed**: {oc.message}" if isinstance(oc, Failure) else oc.verdict


def _summary_table(items, link: bool = True) -> list[str]:
    lines = ["| item | verdict |", "|---|---|"]
    for key, oc in items:
        name = f"[{key}](#{anchor(key)})" if link else key
        lines.append(f"| {name} | {_verdict_cell(oc)} |")
    return lines


def _entry(key: str, oc, results: Path) -> list[str]:
    """The section of one entry: caption, files, table, comparisons, verdict, assumptions."""
    from dde.figures import REGISTRY

    entry = REGISTRY[key]
    lines = ["", f"### {key}", "", entry.caption, ""]
    if isinstance(oc, Failure):
        return lines + [f"**Failed**: {oc.message}"]
    for f in oc.files:
        rel = Path(f).relative_to(results) if Path(f).is_relative_to(results) else f
        if str(f).endswith(".png"):
            lines.append(f"![{key}]({rel})")
    if oc.table_md:
        lines += ["", oc.table_md]
    if oc.comparisons:
        lines += ["", "| quantity | thesis | reproduced | note |", "|---|---|---|---|"]
        for c in oc.comparisons:
            lines.append(f"| {c.quantity} | {c.thesis} | {c.reproduced} | {c.note} |")
    lines += ["", f"**Verdict: {oc.verdict}**" + (f" — {oc.reason}" if oc.reason else "")]
    if oc.tolerance:
        lines += ["", f"Tolerance: {oc.tolerance}."]
    if oc.errata:
        lines += ["", f"Errata: [{oc.errata}](../{ERRATA}#{anchor(oc.errata)}) in {ERRATA}."]
    if oc.assumptions:
        lines += ["", "Assumptions: " + "; ".join(oc.assumptions) + "."]
    return lines


def _vocabulary() -> list[str]:
    from dde.figures import BEYOND_VERDICTS, VERDICTS

    lines = ["## Verdicts", "",
             "Every entry carries exactly one of these verdicts (the code rejects any other):",
             "", "| verdict | meaning |", "|---|---|"]
    lines += [f"| **{v}** | {d} |" for v, d in VERDICTS.items()]
    lines += ["", "Studies beyond the thesis (section \"Beyond the thesis\") use their own:",
              "", "| verdict | meaning |", "|---|---|"]
    lines += [f"| **{v}** | {d} |" for v, d in BEYOND_VERDICTS.items()]
    return lines


def _calibrated(items, results: Path) -> list[str]:
    from dde.figures.calibrated import CALIBRATED

    lines = ["", "## Calibrated parameters", "",
             "The thesis does not give these values; dde chose each so that a thesis number "
             "comes out. The numbers they were fitted to are therefore not predictions, and "
             "the entries that depend on them are judged with that in mind.", "",
             "| parameter | value | set in | fitted to | affects | sensitivity |",
             "|---|---|---|---|---|---|"]
    for c in CALIBRATED:
        errata = f" ([errata](../{ERRATA}#{anchor(c.errata)}))" if c.errata else ""
        lines.append(f"| {c.parameter} | {c.value} | `{c.spec}` | {c.fitted_to} | {c.affects} "
                     f"| {c.sensitivity}{errata} |")
    for key, oc in items:
        lines += _entry(key, oc, results)
    return lines


def _beyond(items, results: Path, thesis_only: bool = False) -> list[str]:
    lines = ["", "## Beyond the thesis", "",
             "Studies the thesis does not make: every registry entry whose key contains "
             "`ext-`, and dde's own comparisons. Judged against the target their issue "
             "states (target met / consistent with the target / target missed), or reported "
             "as new results."]
    if thesis_only:
        lines += ["", "The `ext-` studies were left out of this run (`dde reproduce "
                  "--thesis-only`, `make reproduce-thesis`): run `make reproduce` for them."]
    if not items:
        return lines + ["", "None registered."]
    lines += [""] + _summary_table(items)
    for key, oc in items:
        lines += _entry(key, oc, results)
    return lines


def write_report(outcomes, runs, wall: float, quick: bool, results: Path,
                 quick_fraction: float, thesis_only: bool = False) -> Path:
    """Write results/REPRODUCTION.md from ``outcomes`` [(key, Outcome | Failure)] and
    ``runs`` [(path, status, message)]; return its path."""
    thesis, calibrated, beyond = _sections(outcomes)
    n_failed_items = sum(isinstance(oc, Failure) for _, oc in outcomes)
    lines = ["# Reproduction report", ""]
    command = "make reproduce-thesis" if thesis_only else "make reproduce"
    lines.append(f"Generated by `{command}{' QUICK=1' if quick else ''}` in {wall:.1f} s "
                 f"({sum(1 for r in runs if r[1] == 'ran')} simulations or sweeps run, "
                 f"{sum(1 for r in runs if r[1] == 'skipped')} up to date, "
                 f"{sum(1 for r in runs if r[1] == 'failed')} failed; "
                 f"{len(outcomes)} figures and tables, {n_failed_items} failed).")
    if quick:
        lines += ["", f"**QUICK mode**: horizons shortened to {quick_fraction:.0%}; the "
                  "verdicts below are not meaningful."]
    lines += [""] + _vocabulary()
    lines += ["", f"**Tally**: {tally_line(outcomes)}.", "", "## Thesis figures and tables", ""]
    lines += _summary_table(thesis)
    lines += _calibrated(calibrated, results)
    lines += _beyond(beyond, results, thesis_only)
    lines += ["", "## Entries"]
    for key, oc in thesis:
        lines += _entry(key, oc, results)
    failed_runs = [r for r in runs if r[1] == "failed"]
    failed_items = [(k, oc) for k, oc in outcomes if isinstance(oc, Failure)]
    if failed_runs or failed_items:
        lines += ["", "## Failures", ""]
        lines += [f"- run `{p}`: {msg.splitlines()[0] if msg else ''}" for p, _, msg in failed_runs]
        lines += [f"- {k}: {oc.message}" for k, oc in failed_items]
    path = results / "REPRODUCTION.md"
    results.mkdir(parents=True, exist_ok=True)
    from dde.io.store import write_file  # never through a link planted at its name

    write_file(path, ("\n".join(lines) + "\n").encode(), "results")
    return path

"""Parameters dde chose so that a thesis number comes out: calibrated, not predicted.

results/REPRODUCTION.md lists them under "Calibrated parameters": each with the number
it was fitted to, the entries that depend on it, and its sensitivity. Where a shipped
sweep measures the sensitivity, ``figure`` names the registry entry that draws it (its
numbers are recomputed by every ``make reproduce``); otherwise ``sensitivity`` cites the
measurements of docs/errata.md.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Calibrated:
    parameter: str
    value: str
    spec: str  # where it is set
    fitted_to: str  # the thesis number it was chosen to produce
    affects: str  # the report entries whose numbers depend on it
    sensitivity: str  # measured, or a pointer to the figure
    figure: str = ""  # registry key of the sensitivity figure, if one is shipped
    errata: str = ""  # heading in docs/errata.md


CALIBRATED: list[Calibrated] = [
    Calibrated(
        "Sfeir half axle L", "0.675 m", "experiments/sfeir/_base.yaml",
        "the corrected arc time T_c = 22.1323 s of Section 5.1.2 (dde: 21.95 s)",
        "fig-5.6, fig-5.7, table-5.2 (uncorrected and corrected distances)",
        "swept over L ∈ [0.25, 1.0] m (experiments/sweeps/sfeir-half-axle.yaml): see "
        "fig-sweep-sfeir-L below",
        figure="fig-sweep-sfeir-L",
        errata="Values the thesis does not give (all assumed, marked in the specs and "
               "`dde list models`)"),
    Calibrated(
        "Sfeir disk spin rate α̇_d and arc offset d_turn", "−3.21892 rad/s, ±0.525552 m",
        "experiments/fig-5.6-sfeir-dubins-uncorrected.yaml",
        "the uncorrected durations T_c = 30.4607 s and T_l = 120.1513 s (two unknowns, two "
        "numbers: exact by construction, `fit_to_durations`)",
        "fig-5.4 … fig-5.7, table-5.2",
        "fitted at L = 0.675 m and held in the L sweep, where the uncorrected T_c moves "
        "from 4.2 s to 74 s (fig-sweep-sfeir-L, panel b)",
        figure="", errata="Values the thesis does not give (all assumed, marked in the "
                          "specs and `dde list models`)"),
    Calibrated(
        "rough-terrain axle length l", "2.5 m",
        "experiments/fig-5.11-rough-dubins-flat.yaml, fig-5.13-rough-bump-*.yaml, "
        "table-5.3-rough-rest.yaml",
        "the sign of the heading change over the bump (towards the wheel on it, thesis "
        "5.2.3) and a turning radius small enough for the Dubins run to (30, 30)",
        "fig-5.11, fig-5.12, fig-5.13, table-5.3",
        "heading change over the bump, measured (docs/errata.md): +0.136 rad at l = 1.5 m, "
        "−0.005 rad at 2 m, −0.044 rad at 2.5 m, −0.053 rad at 3 m (the sign flips "
        "between 1.5 and 2 m); not recomputed by make reproduce",
        errata="Table 5.3"),
    Calibrated(
        "rough-terrain bump-run spin rate α̇_d", "−20 rad/s (≈ 2.6 m/s)",
        "experiments/fig-5.13-rough-bump-*.yaml",
        "the vehicle climbing the 0.8 m bump at all (the thesis gives no speed)",
        "fig-5.13",
        "heading change −0.041 … −0.047 rad for α̇_d from −17 to −24 rad/s; at −16 rad/s "
        "(l = 2 m) the vehicle rolls back (docs/errata.md, measured); not recomputed by "
        "make reproduce",
        errata="Section 5.2.3: the runs"),
]

"""Tables: the constraint-drift table of the formulations (Figs. 2.4, 2.5, 3.1, 3.2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from dde.figures.base import Comparison, Outcome, load, register
from dde.io.summary import to_markdown

CASES = ["pendulum-free", "pendulum-driven", "disk-free", "disk-driven"]
METHODS = ["differentiated", "baumgarte", "lambda_dot", "yun_sarkar", "gear"]
DRIFT_RUNS = [f"drift-{c}-{m}" for c in CASES for m in METHODS]


def _work(tr) -> np.ndarray:
    """Work of constant generalized inputs: Σ τ_i (q_i − q_i(0))."""
    w = np.zeros_like(tr.t)
    for j, name in enumerate(tr.input_names):
        q = tr.column(name.removeprefix("tau_"))
        w += tr.inputs[:, j] * (q - q[0])
    return w


@register("table-drift", "Constraint drift of the formulations over 100 s "
          "(Figs. 2.4, 2.5, 3.1, 3.2 made quantitative)", DRIFT_RUNS)
def drift_table(results: Path, out: Path) -> Outcome:
    rows = []
    for case in CASES:
        for m in METHODS:
            tr, attrs = load(results, f"drift-{case}-{m}")
            E = tr.energy
            balance = E - E[0] - _work(tr)  # no dissipation in these systems
            rows.append({
                "system": case,
                "formulation": m,
                "max |H|": float(np.max(np.abs(tr.residuals_holonomic)))
                if tr.residuals_holonomic is not None else float("nan"),
                "max |N|": float(np.max(np.abs(tr.residuals_nonholonomic)))
                if tr.residuals_nonholonomic is not None else float("nan"),
                "energy drift (rel.)": float(np.max(np.abs(balance)) / max(abs(E[0]), 1e-12)),
                "RHS evaluations": int(attrs.get("nfev", 0)),
                "wall [s]": float(attrs.get("wall_s", float("nan"))),
                "complete": bool(attrs.get("complete", True)),
            })
    df = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / "table-drift.csv", index=False)
    md = to_markdown(df)
    (out / "table-drift.md").write_text(md + "\n")
    p = df[df.system == "pendulum-free"].set_index("formulation")
    ratio = p.loc["differentiated", "max |H|"] / p.loc["lambda_dot", "max |H|"]
    return Outcome(
        [out / "table-drift.csv", out / "table-drift.md"],
        [Comparison("differentiated constraints drift, stabilized do not",
                    "drift grows without stabilization (2.2, 3.1)",
                    f"pendulum max |H|: differentiated / lambda_dot = {ratio:.3g}")],
        verdict="reproduced in shape" if ratio > 10 else "differs",
        reason=("the thesis plots drift for the unstabilized formulations without numbers; "
                "dde's differentiated constraints drift more than 10 times as much as λ̇'s"
                if ratio > 10 else "no measurable drift difference"),
        assumptions=["rtol 1e-6, atol 1e-8, 100 s", "Baumgarte gains α = β = γ = 5, σ = 5",
                     "driven: τ_x = 0.05 N (pendulum), τ_φ = 0.05, τ_θ = 0.01 N·m (disk)"],
        table_md=md,
    )

"""A quick look at one run (``Result.plot()``): its path, its states grouped by unit, its
inputs and its constraint residuals, one panel each, every axis labelled with its unit.
Drawn from the trajectory alone (the HDF5 file's numbers), as every figure is."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dde.simulate.trajectory import Trajectory

# the order of the state panels: coordinates, then their velocities, then the rest
UNIT_ORDER = ("m", "rad", "m/s", "rad/s")


def _state_groups(names: Sequence[str], units: Sequence[str]) -> list[tuple[str, list[int]]]:
    groups: dict[str, list[int]] = {}
    for j, unit in enumerate(units or [""] * len(names)):
        groups.setdefault(unit, []).append(j)
    order = [u for u in UNIT_ORDER if u in groups] + [u for u in groups if u not in UNIT_ORDER]
    return [(u, groups[u]) for u in order]


def quicklook(traj: Trajectory, title: str = "", *, max_points: int = 4000):
    """The quick-look figure of ``traj`` (a matplotlib Figure): the path (y against x when
    the states have both, with the reference path of ``x_desired``/``plan_x`` references
    when there is one), one panel per state unit (m, rad, m/s, rad/s, ...), the inputs and
    the residuals |H|, |N| (log scale). ``max_points``: samples drawn per series (evenly
    thinned; the first and last kept)."""
    import matplotlib.pyplot as plt

    t = np.asarray(traj.t)
    n = len(t)
    idx = (np.unique(np.linspace(0, n - 1, min(n, max_points)).round().astype(int))
           if n else np.zeros(0, int))
    X = np.asarray(traj.state)[idx]
    ts = t[idx]
    names, units = list(traj.state_names), list(traj.state_units)
    groups = _state_groups(names, units)
    has_path = "x" in names and "y" in names
    has_inputs = traj.inputs is not None and np.asarray(traj.inputs).shape[1] > 0
    residuals = [(kind, getattr(traj, f"residuals_{kind}"), getattr(traj, f"{kind}_names"))
                 for kind in ("holonomic", "nonholonomic")]
    residuals = [(k, np.asarray(r)[idx], nm) for k, r, nm in residuals
                 if r is not None and np.asarray(r).shape[1] > 0]
    panels = int(has_path) + len(groups) + int(has_inputs) + int(bool(residuals))
    ncols = 2 if panels > 1 else 1
    nrows = (panels + ncols - 1) // ncols
    fig, axes = plt.subplots(nrows, ncols, figsize=(6.0 * ncols, 2.8 * nrows), squeeze=False)
    axes = list(axes.ravel())
    for ax in axes[panels:]:
        ax.remove()
    it = iter(axes)
    if has_path:
        ax = next(it)
        ix, iy = names.index("x"), names.index("y")
        ax.plot(X[:, ix], X[:, iy], label="actual")
        ref = traj.reference
        for rx, ry in (("x_desired", "y_desired"), ("plan_x", "plan_y")):
            if rx in ref and ry in ref:
                ax.plot(np.asarray(ref[rx])[idx], np.asarray(ref[ry])[idx], "--",
                        label="reference")
                break
        ax.set_xlabel(f"x [{units[ix]}]")
        ax.set_ylabel(f"y [{units[iy]}]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title("path")
        ax.legend(loc="best", fontsize=8)
    for unit, cols in groups:
        ax = next(it)
        for j in cols:
            ax.plot(ts, X[:, j], label=names[j])
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"[{unit}]" if unit else "")
        ax.set_title(f"states [{unit}]" if unit else "states")
        ax.legend(loc="best", fontsize=8, ncol=2 if len(cols) > 4 else 1)
    if has_inputs:
        ax = next(it)
        U = np.asarray(traj.inputs)[idx]
        iu = list(traj.input_units) or [""] * U.shape[1]
        for j, name in enumerate(traj.input_names):
            ax.plot(ts, U[:, j], label=f"{name} [{iu[j]}]" if iu[j] else name)
        ax.set_xlabel("t [s]")
        ax.set_title("inputs")
        ax.legend(loc="best", fontsize=8)
    if residuals:
        ax = next(it)
        for kind, r, nm in residuals:
            ru = list(getattr(traj, f"{kind}_units")) or [""] * r.shape[1]
            for j, name in enumerate(nm):
                ax.semilogy(ts, np.maximum(np.abs(r[:, j]), 1e-300),
                            label=f"|{name}| [{ru[j]}]" if ru[j] else f"|{name}|")
        ax.set_xlabel("t [s]")
        ax.set_title("constraint residuals")
        ax.legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(title + ("" if traj.complete else " (incomplete)"))
    fig.tight_layout()
    return fig

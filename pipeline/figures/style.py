"""One consistent matplotlib style for every thesis figure (Agg, PNG; and vector copies
beside each PNG in the formats of ``DDE_FIGURE_FORMATS``: ``dde reproduce --figures
svg,pdf``, ``make reproduce FIGURES=svg``)."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STYLE = {
    "figure.dpi": 110,
    "savefig.dpi": 130,
    "font.size": 10,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.titlesize": 10,
    "legend.fontsize": 8,
    "lines.linewidth": 1.4,
}


def panels(n: int, title: str, ncols: int | None = None, size=(4.6, 3.4)):
    """A figure with ``n`` panels labelled (a), (b), ... and the thesis caption as title."""
    plt.rcParams.update(STYLE)
    ncols = ncols or min(n, 3)
    nrows = (n + ncols - 1) // ncols
    fig, axes = plt.subplots(nrows, ncols, figsize=(size[0] * ncols, size[1] * nrows + 0.6),
                             squeeze=False)
    axes = axes.ravel()
    for ax in axes[n:]:
        ax.remove()
    fig.suptitle(title, fontsize=11)
    return fig, list(axes[:n])


def label(ax, letter: str, text: str, xlabel: str, ylabel: str) -> None:
    ax.set_title(f"({letter}) {text}")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best")


VECTOR_FORMATS = ("svg", "pdf")
FORMATS_VAR = "DDE_FIGURE_FORMATS"


def figure_formats() -> tuple[str, ...]:
    """The vector formats asked for (``DDE_FIGURE_FORMATS=svg,pdf``) beside the PNG that
    every check and REPRODUCTION.md read; ValueError for another format."""
    asked = [f.strip().lower() for f in os.environ.get(FORMATS_VAR, "").split(",")]
    asked = [f for f in asked if f and f != "png"]
    bad = [f for f in asked if f not in VECTOR_FORMATS]
    if bad:
        raise ValueError(f"{FORMATS_VAR}: unknown figure format(s) {bad}; valid: png, "
                         f"{', '.join(VECTOR_FORMATS)}")
    return tuple(dict.fromkeys(asked))


def save(fig, path: Path) -> Path:
    """``path`` (PNG), and ``path`` with the suffix of each :func:`figure_formats` beside
    it (the same figure as vector graphics: fig-4.4.svg, fig-4.4.pdf)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, format="png")
    for fmt in figure_formats():
        fig.savefig(path.with_suffix(f".{fmt}"), format=fmt)
    plt.close(fig)
    return path

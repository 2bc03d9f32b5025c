"""The tutorial notebook (docs/tutorial.ipynb) runs as written: every code cell, in order,
in one namespace, in a fresh folder (as a kernel would run it; without a Jupyter kernel,
so the suite needs no ipykernel)."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
NOTEBOOK = REPO / "docs" / "tutorial.ipynb"


def test_the_tutorial_notebook_runs(tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    cells = [c for c in nb.cells if c.cell_type == "code"]
    assert len(cells) >= 8
    assert all(not c.get("outputs") for c in cells)  # stored without outputs
    monkeypatch.chdir(tmp_path)
    scope: dict = {"__name__": "__main__"}
    for i, cell in enumerate(cells):
        source = cell.source
        assert "!" not in source.split("\n", 1)[0][:1] and "%" not in source[:1], \
            "no shell escapes or magics: the cells are plain Python"
        exec(compile(source, f"tutorial.ipynb cell {i + 1}", "exec"), scope)  # noqa: S102
    plt.close("all")
    low, high = scope["r_range"]
    assert high - low > 1e-3  # the bump changes the radius
    assert set(scope["report"].rank.tolist()) == {8}
    assert scope["stiff"].path.name.startswith("fig-4.4-wheel2d-bump+")
    assert (tmp_path / "tutorial-results").is_dir()

"""Issue 33: a license, a citation of the software and of the thesis, the metadata of a
scientific-Python package, and vector figures on request."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]


def test_license_citation_and_metadata():
    assert "BSD 3-Clause License" in (REPO / "LICENSE").read_text()
    cff = yaml.safe_load((REPO / "CITATION.cff").read_text())
    for key in ("cff-version", "message", "title", "authors", "license", "version"):
        assert cff.get(key), key  # the fields CFF 1.2.0 requires, and ours
    assert cff["license"] == "BSD-3-Clause" and cff["type"] == "software"
    (thesis,) = cff["references"]
    assert thesis["type"] == "thesis" and thesis["authors"][0]["family-names"] == "Alsalman"
    assert "American University of Beirut" in thesis["institution"]["name"]
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert project["license"] == "BSD-3-Clause" and project["license-files"] == ["LICENSE"]
    assert project["version"] == cff["version"]
    assert project["authors"] and any("Science/Research" in c for c in project["classifiers"])
    readme = (REPO / "README.md").read_text()
    assert "## Cite" in readme and "CITATION.cff" in readme
    quick = readme[readme.index("## Quick start"):readme.index("## The command line")]
    assert quick.index("make reproduce-thesis") < quick.index("make reproduce ")  # fast first


def test_figures_are_also_written_as_vector_graphics(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from dde.figures.style import FORMATS_VAR, figure_formats, save

    monkeypatch.setenv(FORMATS_VAR, "svg,pdf")
    assert figure_formats() == ("svg", "pdf")
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    save(fig, tmp_path / "fig-x.png")
    assert (tmp_path / "fig-x.png").read_bytes()[:4] == b"\x89PNG"
    assert b"<svg" in (tmp_path / "fig-x.svg").read_bytes()[:500]
    assert (tmp_path / "fig-x.pdf").read_bytes()[:5] == b"%PDF-"
    monkeypatch.setenv(FORMATS_VAR, "eps")
    with pytest.raises(ValueError, match="unknown figure format"):
        figure_formats()
    from typer.testing import CliRunner

    from dde.cli.main import app

    res = CliRunner().invoke(app, ["reproduce", "--check-figures", "--figures", "gif"])
    assert res.exit_code == 2 and "--figures" in res.output

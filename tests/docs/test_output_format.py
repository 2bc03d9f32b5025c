"""The Python examples of docs/output-format.md ("Reading a file") run as written, on a
fresh result in the folder they name, and read what the file holds."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "output-format.md"
SPEC = REPO / "experiments" / "drift" / "disk-free-baumgarte.yaml"
FOLDER = "results/drift-disk-free-baumgarte"


def examples() -> list[str]:
    """The ```python blocks of the doc that name a concrete result (not ``<name>``)."""
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    return [b for b in blocks if "<name>" not in b]


def test_the_doc_has_examples_for_xarray_the_api_pandas_and_h5py():
    text = "\n".join(examples())
    for needle in ('engine="h5netcdf"', "to_xarray()", "trajectory_frame", "h5py.File",
                   "to_pandas()"):
        assert needle in text, needle
    assert all(FOLDER in b for b in examples() if "results/" in b)


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    import matplotlib

    matplotlib.use("Agg")
    import dde

    work = tmp_path_factory.mktemp("doc")
    dde.run(SPEC, {"horizon.t_end": 1.0}, out=work / FOLDER, recording=False)
    return work


@pytest.mark.parametrize("index", range(len(examples())))
def test_example_runs(index, result, monkeypatch):
    monkeypatch.chdir(result)
    scope: dict = {}
    exec(compile(examples()[index], f"{DOC.name} example {index + 1}", "exec"), scope)  # noqa: S102
    from dde.io.hdf5 import read_trajectory

    traj, _ = read_trajectory(result / FOLDER / "trajectory.h5")
    if "df" in scope:  # the pandas table holds the states by name, time as the index
        np.testing.assert_array_equal(scope["df"]["x"].to_numpy(), traj.column("x"))
        np.testing.assert_array_equal(scope["df"].index.to_numpy(), traj.t)
    if "ds" in scope:
        np.testing.assert_array_equal(scope["ds"]["state"].sel(state_name="theta").values,
                                      traj.column("theta"))
    if "theta" in scope:
        np.testing.assert_array_equal(scope["theta"], traj.column("theta"))
    if "coordinates" in scope:  # the plot recipe: one labelled panel per coordinate
        labels = [ax.get_ylabel() for ax in scope["axes"]]
        units = dict(zip(traj.state_names, traj.state_units, strict=True))
        assert labels == [f"{n} [{units[n]}]" for n in scope["coordinates"]]
        assert (result / FOLDER / "coordinates.png").stat().st_size > 10_000
        import matplotlib.pyplot as plt

        plt.close("all")

"""The trajectory-file check remembers the files that passed (pipeline/io/h5check.py):
a settled file is walked once per process, and any change to it (in place or by a
rename over it) is walked again, so a file made hostile after it passed is refused."""

from __future__ import annotations

import os

import h5py
import pytest

from dde.io import h5check
from dde.io.h5check import TrajectoryFileError, check_trajectory_file
from dde.io.hdf5 import read_trajectory, write_trajectory


@pytest.fixture
def walks(monkeypatch):
    """Count the walks (the full check) and start with nothing remembered."""
    real = h5check._check_file
    seen: list[str] = []

    def counting(p):
        seen.append(os.fspath(p))
        return real(p)

    monkeypatch.setattr(h5check, "_check_file", counting)
    monkeypatch.setattr(h5check, "_PASSED", {})
    return seen


def test_a_settled_file_is_walked_once_and_again_after_a_change(tmp_path, walks, monkeypatch,
                                                                 make_trajectory, make_attrs):
    monkeypatch.setattr(h5check, "SETTLED_NS", 0)
    path = write_trajectory(tmp_path / "t.h5", make_trajectory(), make_attrs())
    for _ in range(3):
        check_trajectory_file(path)
    traj, _ = read_trajectory(path)
    assert len(walks) == 1 and len(traj.t) == 41
    with h5py.File(path, "r+") as f:  # made hostile in place, after it passed
        f.attrs["metrics"] = "[" * 40 + "]" * 40
    with pytest.raises(TrajectoryFileError, match="JSON nested deeper"):
        check_trajectory_file(path)
    assert len(walks) == 2


def test_a_file_renamed_over_a_passed_one_is_walked(tmp_path, walks, monkeypatch,
                                                    make_trajectory, make_attrs):
    monkeypatch.setattr(h5check, "SETTLED_NS", 0)
    path = write_trajectory(tmp_path / "t.h5", make_trajectory(), make_attrs())
    check_trajectory_file(path)
    other = write_trajectory(tmp_path / "u.h5", make_trajectory(seed=1), make_attrs())
    with h5py.File(other, "r+") as f:
        del f["time"]
    os.replace(other, path)
    with pytest.raises(TrajectoryFileError, match="/time"):
        check_trajectory_file(path)
    assert len(walks) == 2


def test_a_file_changed_just_now_is_walked_every_time(tmp_path, walks, make_trajectory,
                                                      make_attrs):
    path = write_trajectory(tmp_path / "t.h5", make_trajectory(), make_attrs())
    check_trajectory_file(path)
    check_trajectory_file(path)  # its times could still move within their tick
    assert len(walks) == 2 and h5check._PASSED == {}


def test_what_is_remembered_is_bounded(tmp_path, walks, monkeypatch, make_trajectory,
                                       make_attrs):
    monkeypatch.setattr(h5check, "SETTLED_NS", 0)
    monkeypatch.setattr(h5check, "MAX_REMEMBERED", 2)
    for k in range(5):
        check_trajectory_file(write_trajectory(tmp_path / f"{k}.h5", make_trajectory(),
                                               make_attrs()))
        assert len(h5check._PASSED) <= 2

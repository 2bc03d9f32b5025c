"""Malformed and malicious trajectory files through ``dde show``: exit 2 naming the dataset,
in bounded memory (nothing big is ever read), never an internal error. The files are
made in the test from one real result (pipeline/io/h5check.py, docs/output-format.md)."""

from __future__ import annotations

import shutil
import zlib

import h5py
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from dde.cli.main import app
from tests.hostile.corpus import PEND


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    root = tmp_path_factory.mktemp("good")
    (root / "s.yaml").write_text(yaml.safe_dump(PEND))
    res = CliRunner().invoke(app, ["run", str(root / "s.yaml"), "-q", "--out",
                                   str(root / "out")])
    assert res.exit_code == 0, res.output
    return root / "out" / "trajectory.h5"


def _replace(name, make):
    def edit(f):
        del f[name]
        make(f)
    return edit


def _n(f):
    return f["time"].shape[0]


def _bomb_chunk(f):
    """One chunk of 160 MB of zeros, stored gzip-compressed (about 160 KB)."""
    n = 20_000_000
    ds = f.create_dataset("reference/bomb", shape=(n,), dtype="f8", chunks=(n,),
                          compression="gzip")
    z = zlib.compressobj(9, zlib.DEFLATED, 15)
    block = bytes(8_000_000)
    data = b"".join(z.compress(block) for _ in range(20)) + z.flush()
    ds.id.write_direct_chunk((0,), data)


def _deep_json(f):
    f.attrs["metrics"] = "[" * 50_000 + "]" * 50_000


EDITS = {
    "time-empty-with-rows": (_replace("time", lambda f: f.create_dataset(
        "time", shape=(0,), dtype="f8")), ["/state", "rows"]),
    "time-strings": (_replace("time", lambda f: f.create_dataset(
        "time", data=np.array([b"a"] * 11))), ["/time", "float"]),
    "time-nan": (_replace("time", lambda f: f.create_dataset(
        "time", data=np.full(11, np.nan))), ["/time", "finite"]),
    "time-2d": (_replace("time", lambda f: f.create_dataset(
        "time", data=np.zeros((11, 2)))), ["/time", "1-D"]),
    "state-1d": (_replace("state", lambda f: f.create_dataset(
        "state", data=np.zeros(_n(f)))), ["/state", "2-D"]),
    "state-3d": (_replace("state", lambda f: f.create_dataset(
        "state", data=np.zeros((_n(f), 2, 2)))), ["/state", "2-D"]),
    "state-group": (_replace("state", lambda f: f.create_group("state")),
                    ["/state", "group"]),
    "state-missing": (lambda f: f.__delitem__("state"), ["/state", "missing"]),
    "state-few-rows": (_replace("state", lambda f: f.create_dataset(
        "state", data=np.zeros((2, 4)))), ["/state", "rows"]),
    "names-shorter-than-columns": (lambda f: f["state"].attrs.__setitem__(
        "names", np.array([b"x"])), ["/state", "names"]),
    "soft-link-loop": (_replace("state", lambda f: f.__setitem__(
        "state", h5py.SoftLink("/state"))), ["/state", "soft link"]),
    "soft-link-elsewhere": (_replace("state", lambda f: f.__setitem__(
        "state", h5py.SoftLink("/input"))), ["/state", "soft link"]),
    "external-link": (_replace("state", lambda f: f.__setitem__(
        "state", h5py.ExternalLink("/etc/passwd", "/x"))), ["/state", "external link"]),
    "external-storage": (_replace("state", lambda f: f.create_dataset(
        "state", shape=(_n(f), 4), dtype="f8", external=[("/etc/passwd", 0, 8 * 4 * _n(f))])),
        ["/state", "external file"]),
    "sparse-9.6-GB": (lambda f: f.create_dataset("reference/huge", shape=(1_200_000_000,),
                                                 dtype="f8", chunks=(1_000_000,)),
                      ["/reference/huge", "GB"]),
    "gzip-bomb-chunk": (_bomb_chunk, ["/reference/bomb", "chunks"]),
    "json-nested-deep": (_deep_json, ["metrics", "nested"]),
    "vlen-dtype": (lambda f: f.create_dataset("reference/obj", shape=(2,),
                                              dtype=h5py.vlen_dtype("f8")),
                   ["/reference/obj", "type"]),
}


@pytest.mark.parametrize("kind", sorted(EDITS))
def test_a_malformed_trajectory_is_refused_by_name(kind, good, tmp_path, hang_guard):
    edit, words = EDITS[kind]
    path = tmp_path / "trajectory.h5"
    shutil.copy(good, path)
    with h5py.File(path, "r+") as f:
        edit(f)
    with hang_guard(30):
        res = CliRunner().invoke(app, ["show", str(path)])
    out = res.stdout + res.stderr
    assert not (res.exception and not isinstance(res.exception, SystemExit)), res.exception
    assert res.exit_code == 2, out[-600:]
    for w in words:
        assert w in out, (kind, out[-600:])
    assert "root:" not in out  # /etc/passwd is never read


def test_a_truncated_file_is_refused(good, tmp_path):
    path = tmp_path / "trajectory.h5"
    path.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    res = CliRunner().invoke(app, ["show", str(path)])
    assert res.exit_code == 2 and "not a dde trajectory file" in res.stderr


def test_the_good_file_still_shows(good):
    res = CliRunner().invoke(app, ["show", str(good)])
    assert res.exit_code == 0 and "samples 11" in res.stdout


def test_attributes_that_are_not_json_are_shown_as_text(good, tmp_path):
    path = tmp_path / "trajectory.h5"
    shutil.copy(good, path)
    with h5py.File(path, "r+") as f:
        f.attrs["metrics"] = "{not json"
        f.attrs["parameters"] = "[1, 2"
        f.attrs["timings"] = b"\xff\xfe{"
    res = CliRunner().invoke(app, ["show", str(path)])
    assert res.exit_code == 0, res.output
    assert "samples 11" in res.stdout


def test_a_file_with_no_samples_shows_as_such(good, tmp_path):
    """A run that failed at its first sample writes a valid file with empty series."""
    path = tmp_path / "trajectory.h5"
    shutil.copy(good, path)
    with h5py.File(path, "r+") as f:
        for name, ds in list(f.items()):
            if isinstance(ds, h5py.Dataset):
                shape, attrs = (0, *ds.shape[1:]), dict(ds.attrs)
                del f[name]
                new = f.create_dataset(name, shape=shape, dtype=ds.dtype)
                for k, v in attrs.items():
                    if k not in ("DIMENSION_LIST", "REFERENCE_LIST", "CLASS", "NAME"):
                        new.attrs[k] = v
        for group in ("residuals", "work", "reference"):
            if group in f:
                del f[group]
    res = CliRunner().invoke(app, ["show", str(path)])
    assert res.exit_code == 0, res.output
    assert "samples 0  no samples" in res.stdout and "final state" not in res.stdout

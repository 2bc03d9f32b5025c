"""Sweep results under an fsspec URL (``file://`` here; s3:// and gs:// go the same way):
manifest-last publishing, resume from the manifests, the same /state as a folder."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from dde.batch.store import UrlStore, open_store
from dde.batch.sweep import plan_from_raw, read_table, run_sweep
from dde.batch.transfer import RunBundle, TransferError, pack
from dde.errors import SpecError
from tests.batch.test_sweep import BASE
from tests.helpers import MANY_PROCESSES

pytest.importorskip("fsspec")


def _plan(name: str, n: int = 4):
    raw = {**BASE, "horizon": {"t_end": 0.3, "dt": 0.01},
           "sweep": {"name": name, "parameters": {
               "model.params.k": [float(k) for k in np.linspace(100, 700, n)]}}}
    return plan_from_raw(raw)


def _state(path) -> bytes:
    with h5py.File(path, "r") as f:
        return np.asarray(f["state"]).tobytes()


@MANY_PROCESSES
def test_a_sweep_into_a_url_matches_the_folder_sweep_and_resumes(tmp_path):
    plan = _plan("url")
    url = f"file://{tmp_path}/bucket/prefix"
    local = run_sweep(plan, tmp_path / "local", jobs=1)  # one worker: one spawn less
    remote = run_sweep(plan, url, jobs=2)
    assert local.ok and remote.ok and remote.ran == 4
    assert remote.folder == f"{url}/url"
    root = tmp_path / "bucket" / "prefix" / "url"
    for r in plan.runs:
        assert _state(root / "runs" / r.spec_hash / "trajectory.h5") == \
            _state(local.folder / "runs" / r.spec_hash / "trajectory.h5")
    ta, tb = read_table(local.folder), read_table(remote.folder)
    cols = [c for c in ta.columns if c not in {"wall_s", "cached"} and not c.startswith("time_")]
    pd.testing.assert_frame_equal(ta[cols], tb[cols])
    assert list(tb["folder"]) == [f"runs/{r.spec_hash}" for r in plan.runs]
    assert yaml.safe_load((root / "sweep.yaml").read_text())["points"] == 4

    again = run_sweep(plan, url, jobs=2)
    assert again.ran == 0 and again.cached == 4
    # a run whose manifest is gone (a client killed mid-publish) or whose data changed
    # is rerun; the others are kept
    h0, h1 = plan.runs[0].spec_hash, plan.runs[1].spec_hash
    (root / "runs" / h0 / "run.json").unlink()
    (root / "runs" / h1 / "trajectory.h5").write_bytes(b"tampered")
    third = run_sweep(plan, url, jobs=1)
    assert third.ok and third.ran == 2 and third.cached == 2
    assert _state(root / "runs" / h1 / "trajectory.h5") == \
        _state(local.folder / "runs" / h1 / "trajectory.h5")


def test_the_manifest_is_published_last_and_a_bad_bundle_writes_nothing(tmp_path, monkeypatch):
    src = tmp_path / "src"
    src.mkdir()
    (src / "trajectory.h5").write_bytes(b"data" * 100)
    from dde.io.store import file_checksums

    (src / "run.json").write_text(json.dumps({"spec_hash": "a" * 16, "complete": True,
                                              "files": file_checksums(src)}))
    bundle = pack(src, "a" * 16)
    store = UrlStore(f"file://{tmp_path}/b", "s")
    store.prepare()
    order = []
    real = store.fs.pipe_file
    monkeypatch.setattr(store.fs, "pipe_file",
                        lambda path, data, **kw: (order.append(path.rsplit("/", 1)[1]),
                                                  real(path, data, **kw)))
    store.publish(bundle)
    assert order == ["trajectory.h5", "run.json"] and store.missing("a" * 16) == []
    bad = RunBundle("a" * 16, {**bundle.files, "trajectory.h5": b"other"})
    order.clear()
    with pytest.raises(TransferError, match="checksum"):
        store.publish(bad)
    assert order == [] and store.missing("a" * 16) == []  # the earlier result is intact


def test_dask_workers_return_their_outputs_into_a_url(tmp_path):
    pytest.importorskip("distributed")
    plan = _plan("url-dask", 2)
    res = run_sweep(plan, f"file://{tmp_path}/objects", dask_local=1)
    assert res.ok and res.ran == 2 and res.returned_bytes > 0
    store = open_store(f"file://{tmp_path}/objects", "url-dask")
    assert all(store.missing(r.spec_hash) == [] for r in plan.runs)


def test_bad_results_roots_are_input_errors_before_anything_is_written(tmp_path, monkeypatch):
    from dde.cli.main import app

    monkeypatch.chdir(tmp_path)
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump({**BASE, "sweep": {"name": "s", "parameters": {
        "model.params.k": [100.0, 200.0]}}}))
    (tmp_path / "f.txt").write_text("a file")
    cases = [(["--results", "f.txt"], "--results"),
             (["--results", f"file://{tmp_path}/u", "--shared-results", "--dask-local", "1"],
              "--shared-results"),
             (["--shared-results"], "--shared-results"),
             (["--results", "nosuchprotocol://x/y"], "--results")]
    for extra, field in cases:
        res = CliRunner().invoke(app, ["sweep", str(spec), "-q", *extra])
        assert res.exit_code == 2, (extra, res.output)
        assert field in res.output, (extra, res.output)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt", "spec.yaml"]
    (tmp_path / "objects" / "s").mkdir(parents=True)
    (tmp_path / "objects" / "s" / "run.json").write_text("{}")  # a `dde run` result
    with pytest.raises(SpecError, match="ordinary run"):
        open_store(f"file://{tmp_path}/objects", "s").prepare()

"""Heightmap ``file:`` paths are confined like ``extends`` (pipeline/spec/confine.py): the
spec's folder tree, the working directory's tree, the shipped experiments."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from dde.errors import SpecError
from dde.run.assemble import resolve
from dde.spec import load_spec
from dde.spec.confine import SPEC_FOLDERS, allowed_roots, confine

WHEEL = {"name": "wheel", "model": {"name": "flexible_wheel_2d"},
         "horizon": {"t_end": 0.1, "dt": 0.01}, "outputs": {"rerun": False}}


def heightmap(file: str) -> dict:
    return {**WHEEL, "terrain": {"type": "heightmap", "file": file, "x_extent": [0, 5],
                                 "y_extent": [-1, 1]}}


@pytest.fixture
def tree(tmp_path, monkeypatch):
    """tmp/project (the spec's folder, holding g.npy), tmp/elsewhere (the working
    directory), tmp/outside (a secret)."""
    for d in ("project", "elsewhere", "outside"):
        (tmp_path / d).mkdir()
    np.save(tmp_path / "project" / "g.npy", np.zeros((6, 6)))
    (tmp_path / "outside" / "secret.csv").write_text("SECRET-1,1\n1,2\n")
    monkeypatch.chdir(tmp_path / "elsewhere")
    monkeypatch.setattr("dde.spec.confine.SPEC_FOLDERS", set())
    monkeypatch.delenv("DDE_SPEC_FOLDERS", raising=False)
    return tmp_path


def test_a_heightmap_in_the_specs_folder_is_read_from_any_working_directory(tree):
    spec = tree / "project" / "s.yaml"
    spec.write_text(yaml.safe_dump(heightmap(str(tree / "project" / "g.npy"))))
    raw = load_spec(spec)
    built = resolve(raw)  # the raw dict of a spec whose folder this process loaded
    assert built.spec.terrain["file"] == str(tree / "project" / "g.npy")


def test_a_heightmap_outside_every_root_is_refused_naming_the_field(tree):
    spec = tree / "project" / "s.yaml"
    spec.write_text(yaml.safe_dump(heightmap("../outside/secret.csv")))
    with pytest.raises(SpecError) as err:
        load_spec(spec)
    assert err.value.path == "terrain.file" and "outside" in str(err.value)
    assert "SECRET" not in str(err.value)


def test_a_raw_spec_naming_a_file_outside_is_refused_by_resolve(tree):
    """A sweep point or an API dict never passed through load_spec: resolve confines it
    to the working directory, the folders of the specs loaded and the shipped ones."""
    raw = heightmap(str(tree / "outside" / "secret.csv"))
    with pytest.raises(SpecError) as err:
        resolve(raw)
    assert err.value.path == "terrain.file" and "outside" in str(err.value)
    raw = heightmap(str(tree / "project" / "g.npy"))  # not loaded from there: refused too
    with pytest.raises(SpecError, match="outside"):
        resolve(raw)
    import dde.spec.confine as confine_module

    confine_module.SPEC_FOLDERS.add((tree / "project").resolve())
    assert resolve(raw).spec.terrain["type"] == "heightmap"


def test_confine_resolves_symlinks_and_home(tree, monkeypatch):
    roots = allowed_roots(tree / "project" / "s.yaml")
    (tree / "project" / "link.csv").symlink_to(tree / "outside" / "secret.csv")
    with pytest.raises(SpecError, match="outside"):
        confine("link.csv", "terrain.file", tree / "project", roots, "a heightmap file")
    monkeypatch.setenv("HOME", str(tree / "outside"))
    with pytest.raises(SpecError, match="outside"):
        confine("~/secret.csv", "terrain.file", tree / "project", roots, "a heightmap file")
    assert confine("g.npy", "terrain.file", tree / "project", roots, "x") \
        == (tree / "project" / "g.npy").resolve()
    assert SPEC_FOLDERS is not None


def test_a_worker_process_inherits_the_spec_folders(tree, monkeypatch):
    """A sweep's local pool is spawned: each worker builds its points from raw dicts and
    knows the driver's spec folders from the environment it inherits."""
    import dde.spec.confine as confine_module

    spec = tree / "project" / "s.yaml"
    spec.write_text(yaml.safe_dump(heightmap(str(tree / "project" / "g.npy"))))
    raw = load_spec(spec)
    inherited = dict(__import__("os").environ)["DDE_SPEC_FOLDERS"]
    monkeypatch.setattr(confine_module, "SPEC_FOLDERS", set())  # a fresh worker
    monkeypatch.setenv("DDE_SPEC_FOLDERS", inherited)
    assert resolve(raw).spec.terrain["type"] == "heightmap"
    monkeypatch.setenv("DDE_SPEC_FOLDERS", "relative/ignored")
    with pytest.raises(SpecError, match="outside"):
        resolve(raw)

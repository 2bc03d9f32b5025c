"""The registries' entry points (pipeline/registry.py): one scan of the installed
distributions serves every registry of a process, and a plugin installed meanwhile is
seen by the next registry that loads."""

from __future__ import annotations

import importlib
import importlib.metadata as md
import sys

import pytest

import dde.registry as registry


@pytest.fixture
def counted_scans(monkeypatch):
    """Count the full scans of installed distributions; start with none cached."""
    real = md.entry_points
    calls: list[dict] = []

    def counting(**params):
        calls.append(params)
        return real(**params)

    monkeypatch.setattr(md, "entry_points", counting)
    monkeypatch.setattr(registry, "_SCANNED", {})
    return calls


def _plugin(folder, name: str, group: str, target: str) -> None:
    """A distribution without pip: its dist-info and a module."""
    (folder / f"{name}.py").write_text("VALUE = 42\n")
    info = folder / f"{name}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{group}]\n{target} = {name}:VALUE\n")


def test_registries_of_several_groups_share_one_scan(counted_scans):
    regs = [registry.Registry(kind, group=f"dde.test-{kind}") for kind in ("a", "b", "c")]
    for reg in regs:
        assert reg.names() == []
    assert counted_scans == [{}]  # one scan of every distribution, no group asked of it


def test_a_plugin_installed_meanwhile_is_seen_by_the_next_registry(counted_scans, tmp_path,
                                                                     monkeypatch):
    site = tmp_path / "site"
    site.mkdir()
    monkeypatch.syspath_prepend(str(site))
    first = registry.Registry("first", group="dde.test-later")
    assert first.names() == []
    _plugin(site, "later_plugin", "dde.test-later", "later")  # the folder changes
    importlib.invalidate_caches()
    second = registry.Registry("second", group="dde.test-later")
    assert second.names() == ["later"] and second["later"] == 42
    assert len(counted_scans) == 2
    third = registry.Registry("third", group="dde.test-later")
    assert third.names() == ["later"] and len(counted_scans) == 2  # nothing changed
    sys.modules.pop("later_plugin", None)


def test_a_new_folder_on_the_path_is_read(counted_scans, tmp_path, monkeypatch):
    site = tmp_path / "elsewhere"
    site.mkdir()
    _plugin(site, "path_plugin", "dde.test-path", "on_path")
    assert registry.Registry("before", group="dde.test-path").names() == []
    monkeypatch.syspath_prepend(str(site))
    assert registry.Registry("after", group="dde.test-path").names() == ["on_path"]
    sys.modules.pop("path_plugin", None)

"""Model registry: every model's code_version covers the shared helpers it imports."""

import inspect

import pytest

from pipeline.models import MODELS, common, registry


def test_helper_modules_are_the_imported_model_helpers():
    uses_common = {n for n, e in MODELS.items()
                   if "pipeline.models.common" in inspect.getsource(e.module)}
    assert {"flexible_wheel_2d", "flexible_disk_3d", "simplified_3d",
            "rough_terrain_vehicle"} <= uses_common
    for name, entry in MODELS.items():
        helpers = registry.helper_modules(entry.module.__name__)
        assert ("pipeline.models.common" in helpers) == (name in uses_common), name
        assert "pipeline.models.registry" not in helpers


@pytest.mark.parametrize("name", sorted(MODELS))
def test_an_edit_of_common_changes_exactly_its_users_code_version(name, monkeypatch):
    entry = MODELS[name]
    before = entry.code_version()
    source = inspect.getsource

    def edited(obj):
        return source(obj) + ("\n# edited\n" if obj is common else "")

    monkeypatch.setattr(registry.inspect, "getsource", edited)
    uses_common = "pipeline.models.common" in registry.helper_modules(entry.module.__name__)
    assert (entry.code_version() != before) == uses_common


def test_a_model_without_helpers_hashes_its_own_file_only():
    import hashlib

    entry = MODELS["pendulum"]
    assert entry.code_version() == hashlib.sha256(
        inspect.getsource(entry.module).encode()).hexdigest()[:16]

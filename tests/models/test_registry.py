"""Model registry: a model's code_version is its module and what it imports, by rule."""

import contextlib

import pytest

from dde import identity
from dde.models import MODELS


@contextlib.contextmanager
def _edited(suffix: str):
    real = identity._source

    def source(path):
        return real(path) + (b"\n# edited\n" if str(path).endswith(suffix) else b"")

    identity.clear_caches()
    identity._source = source
    try:
        yield
    finally:
        identity._source = real
        identity.clear_caches()


def _uses_common(name: str) -> bool:
    return "dde.models.common" in identity.closure([MODELS[name].module_name()])


def test_the_models_that_import_the_shared_helpers_have_them_in_their_closure():
    users = {n for n in MODELS if _uses_common(n)}
    assert {"flexible_wheel_2d", "flexible_disk_3d", "simplified_3d",
            "rough_terrain_vehicle"} <= users
    assert "pendulum" not in users
    for name in MODELS:  # the registry's discovery imports every model: never a dependency
        own = MODELS[name].module_name()  # model files share the module that reads them
        others = {e.module_name() for n, e in MODELS.items() if e.module_name() != own}
        closure = set(identity.closure([MODELS[name].module_name()]))
        assert not closure & others, (name, closure & others)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_an_edit_of_common_changes_exactly_its_users_code_version(name):
    entry = MODELS[name]
    before = entry.code_version()
    with _edited("models/common.py"):
        after = entry.code_version()
    assert (after != before) == _uses_common(name)
    assert entry.code_version() == before


def test_an_edit_of_a_models_own_file_changes_its_code_version_only():
    before = {n: e.code_version() for n, e in MODELS.items()}
    with _edited("models/pendulum.py"):
        after = {n: e.code_version() for n, e in MODELS.items()}
    assert [n for n in MODELS if after[n] != before[n]] == ["pendulum"]

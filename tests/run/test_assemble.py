"""build.py: what joins the spec_hash."""

from __future__ import annotations

import contextlib

from dde import identity
from dde.run import assemble as build_mod


@contextlib.contextmanager
def _edited(*suffixes: str):
    """The source files whose paths end with ``suffixes`` read as edited (a comment
    appended) by the code-identity rule (dde.identity)."""
    real = identity._source

    def source(path):
        data = real(path)
        return data + b"\n# edited\n" if str(path).endswith(suffixes) else data

    identity.clear_caches()
    identity._source = source
    try:
        yield
    finally:
        identity._source = real
        identity.clear_caches()


def _controller_code(kind: str, *edited: str) -> str:
    with _edited(*edited):
        return build_mod._controller_code(kind)


def test_an_edit_of_a_base_controller_module_changes_the_hash():
    before = _controller_code("rough_dubins")
    for module in ("controllers/rough_dubins.py", "controllers/sfeir_dubins.py",
                   "controllers/pd.py", "controllers/base.py"):
        assert _controller_code("rough_dubins", module) != before, module


def test_an_unrelated_module_leaves_the_hash():
    assert _controller_code("pd", "controllers/sfeir_dubins.py") == _controller_code("pd")


PENDULUM = {"name": "h", "model": {"name": "pendulum"}, "horizon": {"t_end": 1.0, "dt": 0.1}}


def _spec_hash(*edited: str, spec: dict = PENDULUM) -> str:
    with _edited(*edited):
        return build_mod.resolve(spec).spec_hash


def test_an_engine_edit_changes_every_spec_hash():
    """Results are keyed by the code that made them: editing an integrator, a writer, the
    configuration types or the spec handling must not let an old result count as up to
    date; a figure, a command or the benchmarks are not part of any result."""
    before = _spec_hash()
    for f in ("simulate/integrators.py", "io/hdf5.py", "pipeline/config.py",
              "spec/schema.py", "run/single.py", "mechanics/lagrange.py"):
        assert _spec_hash(f) != before, f
    for f in ("figures/chapter4.py", "cli/main.py", "bench/main.py", "reproduce/build.py",
              "batch/sweep.py", "optimize/correction.py"):
        assert _spec_hash(f) == before, f
    assert _spec_hash() == before


def test_a_model_edit_reruns_only_its_own_specs():
    """A model is hashed per spec (its module and what it imports): editing the rough
    terrain vehicle leaves a pendulum spec alone, editing the pendulum does not."""
    before = _spec_hash()
    assert _spec_hash("models/rough_terrain_vehicle.py") == before
    assert _spec_hash("models/pendulum.py") != before


def test_a_planner_edit_changes_its_controllers_hash_only():
    """A controller planned at build time is hashed with its planner's modules: editing
    the Dubins timing of sfeir_dubins reruns rough_dubins (which reuses its probe), and
    leaves a pd spec alone."""
    before = {k: _controller_code(k) for k in ("rough_dubins", "pd")}
    after = {k: _controller_code(k, "planners/sfeir_dubins.py") for k in ("rough_dubins", "pd")}
    assert after["rough_dubins"] != before["rough_dubins"]
    assert after["pd"] == before["pd"]

"""A property-based fuzzer (hypothesis) over ``optimize:`` sections, spec values and
override strings (issue 31, docs/reliability.md "Threat model"): through ``dde validate``
and ``dde optimize`` in process, every example ends in exit 0, 2 or 3 — never 1, never
an internal error —, writes nothing outside ``results/<name>[-failed]`` (decoys in the
sandbox), and grows the process' peak resident set by less than 500 MB.

The base problem is small (``limits.nlp_variables = 1000``: a mutation that enlarges the
mesh is refused by the budget, itself a property), and IPOPT's iteration and time limits
are not fuzzed here (tests/hostile/corpus_round3.py checks their ranges), so a valid
example solves in a fraction of a second. Counts scale with ``DDE_FUZZ_SCALE`` and
``DDE_FUZZ_PROFILE=nightly`` as in tests/reliability/test_fuzz.py.
"""

from __future__ import annotations

import copy
import math
import os
import resource
import tempfile
from pathlib import Path

import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from dde.cli.main import app
from dde.spec.ipopt import FILE_OPTIONS, OPTIONS
from tests.helpers import hang_guard
from tests.hostile.corpus_round3 import OPT, plant_decoys
from tests.hostile.test_round_three import snapshot

PROFILE = os.environ.get("DDE_FUZZ_PROFILE", "ci")
SCALE = float(os.environ.get("DDE_FUZZ_SCALE", "20" if PROFILE == "nightly" else "1"))
MAX_RSS_GROWTH_KB = 500_000

BASE = copy.deepcopy(OPT)
BASE["limits"] = {"nlp_variables": 1000}
BASE["optimize"]["ipopt"] = {"max_iter": 30, "max_cpu_time": 20.0}
NOT_FUZZED = {"max_iter", "max_cpu_time", "max_wall_time"}


def fuzz(ci: int) -> settings:
    return settings(deadline=None, database=None, derandomize=PROFILE != "nightly",
                    max_examples=max(1, int(ci * SCALE)), print_blob=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much,
                                           HealthCheck.function_scoped_fixture])


HOSTILE_STRINGS = ["../../etc/passwd", "/etc/passwd", "outside/decoy.txt", "{abs}/outside",
                   "", " ", "yes", "no", "mumps", "ma57", "spral", "memory://x",
                   "results/op/replay", "~", "..", "nan", "inf", "1e400", "-1", "0x10",
                   "a" * 300, "é∂ƒ", "${HOME}", "$(id)", "ipopt.opt", "radau", "legendre",
                   "polynomial", "constant", "controller", "initial", "bisection"]
LEAVES = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6),
    st.sampled_from([0, 1, 2, 3, 9, 10, 5000, 5001, -1, 2**31, 2**63, 10**400]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, 0.5, 1.0, 1.5, 2.0]),
    st.sampled_from(HOSTILE_STRINGS), st.text(max_size=12))
VALUES = st.recursive(LEAVES, lambda inner: st.one_of(
    st.lists(inner, max_size=4),
    st.dictionaries(st.sampled_from(["run", "tau_x", "x", "lower", "upper", "free",
                                     "start", "end", "weight", "a"]) | st.text(max_size=6),
                    inner, max_size=4)), max_leaves=8)
SECTION_PATHS = st.sampled_from([
    "scheme", "degree", "intervals", "mesh", "inputs", "inputs.tau_x",
    "inputs.tau_x.shape", "inputs.tau_x.degree", "inputs.tau_x.continuous",
    "inputs.tau_x.lower", "inputs.tau_x.upper", "inputs.tau_x.initial", "inputs.tau_y",
    "inputs.x_desired", "objective", "objective.effort", "objective.effort.tau_x",
    "objective.time", "objective.tracking", "objective.tracking.weight", "terminal",
    "terminal.x", "terminal.lambda_1", "terminal_tolerance", "final_time",
    "final_time.free", "final_time.lower", "final_time.upper", "final_time.search",
    "final_time.tolerance", "bounds", "bounds.x", "residual_bound", "guess", "guess.run",
    "window", "window.start", "window.end", "correction", "correction.tolerance",
    "correction.rounds", "quick", "quick.intervals", "quick.ipopt", "method", "ipopt",
    "no_such_key"])
IPOPT_KEYS = st.sampled_from(sorted(set(OPTIONS) - NOT_FUZZED) + sorted(FILE_OPTIONS)
                             + ["no_such_option", "ipopt.tol", "Tol", "tol "])
SPEC_PATHS = st.sampled_from(["name", "model.name", "model.params.m", "horizon.t_end",
                              "horizon.dt", "formulation.method", "formulation.alpha",
                              "solver.method", "solver.rtol", "outputs.rerun", "extends",
                              "controller", "controller.type", "initial.q.x"])
OVERRIDE_TEXT = st.one_of(
    st.sampled_from(["{", "[", "]", "{a: 1}", "[1, 2]", "!!python/object:os.system",
                     "*alias", "&a 1", "null", "~", "1e999", ".nan", "'quoted'", "a=b",
                     "-1", "0", "yes"] + HOSTILE_STRINGS),
    st.text(max_size=16))


def _valid_ipopt_value(name: str):
    """A value within the option's type and range (a solve with it must not be exit 1)."""
    opt = OPTIONS[name]
    if opt.kind == "choice":
        return st.sampled_from(opt.choices)
    low = opt.low if opt.low != -math.inf else -1e3
    high = opt.high if opt.high != math.inf else low + 1e3
    if opt.kind == "int":
        lo = int(low)
        return st.integers(lo, int(min(high, lo + 50)))
    return st.floats(low, min(high, max(low, 0.0) + 1e3), exclude_min=opt.low_open,
                     exclude_max=opt.high_open, allow_nan=False)


VALID_IPOPT = st.sampled_from(sorted(set(OPTIONS) - NOT_FUZZED - {"linear_solver"})).flatmap(
    lambda k: st.tuples(st.just("ipopt"), st.just(k), _valid_ipopt_value(k)))
PLAUSIBLE = st.one_of(
    st.tuples(st.just("section"), st.just("intervals"), st.integers(1, 40)),
    st.tuples(st.just("section"), st.just("degree"), st.integers(1, 9)),
    st.tuples(st.just("section"), st.just("scheme"), st.sampled_from(["radau", "legendre"])),
    st.tuples(st.just("section"), st.just("inputs.tau_x.shape"),
              st.sampled_from(["constant", "polynomial"])),
    st.tuples(st.just("section"), st.just("inputs.tau_x.degree"), st.integers(0, 9)),
    st.tuples(st.just("section"), st.just("inputs.tau_x.lower"), st.floats(-10, 0)),
    st.tuples(st.just("section"), st.just("inputs.tau_x.upper"), st.floats(0, 10)),
    st.tuples(st.just("section"), st.just("terminal.x"), st.floats(-1, 1)),
    st.tuples(st.just("section"), st.just("terminal_tolerance"), st.floats(0, 1)),
    st.tuples(st.just("section"), st.just("residual_bound"), st.floats(1e-9, 1.0)),
    st.tuples(st.just("section"), st.just("guess"), st.sampled_from(["initial", "controller"])),
    st.tuples(st.just("section"), st.just("window"), st.fixed_dictionaries(
        {"start": st.floats(0, 0.5), "end": st.floats(0.6, 1.0)})),
    st.tuples(st.just("section"), st.just("final_time"), st.fixed_dictionaries(
        {"free": st.booleans(), "lower": st.floats(0.1, 0.9), "upper": st.floats(1.0, 5.0)})),
    st.tuples(st.just("section"), st.just("correction"), st.fixed_dictionaries(
        {"tolerance": st.floats(1e-6, 1.0), "rounds": st.integers(0, 2)})),
    VALID_IPOPT)


def _set(tree: dict, path: str, value) -> None:
    parts = path.split(".")
    node = tree
    for p in parts[:-1]:
        if not isinstance(node.get(p), dict):
            node[p] = {}
        node = node[p]
    node[parts[-1]] = value


MUTATION = st.one_of(
    PLAUSIBLE, PLAUSIBLE,  # valid changes, so that many examples really solve
    st.tuples(st.just("section"), SECTION_PATHS, VALUES),
    st.tuples(st.just("ipopt"), IPOPT_KEYS, VALUES),
    st.tuples(st.just("spec"), SPEC_PATHS, VALUES),
    st.tuples(st.just("override"), st.one_of(
        SECTION_PATHS.map(lambda p: f"optimize.{p}"),
        IPOPT_KEYS.map(lambda k: f"optimize.ipopt.{k}"), SPEC_PATHS), OVERRIDE_TEXT))


def _example(mutations, root: Path) -> tuple[str | None, list[str]]:
    spec = copy.deepcopy(BASE)
    overrides: list[str] = []
    for where, path, value in mutations:
        if isinstance(value, str):
            value = value.replace("{abs}", str(root))
        if where == "section":
            _set(spec["optimize"], path, value)
        elif where == "ipopt":
            spec["optimize"].setdefault("ipopt", {})
            if not isinstance(spec["optimize"]["ipopt"], dict):
                spec["optimize"]["ipopt"] = {}
            spec["optimize"]["ipopt"][path] = value
        elif where == "spec":
            _set(spec, path, value)
        else:
            overrides.append(f"{path}={value}")
    try:
        text = yaml.safe_dump(spec, sort_keys=False, allow_unicode=True)
    except (yaml.YAMLError, ValueError, OverflowError, RecursionError):
        return None, overrides
    return text, overrides


def _run(argv: list[str]) -> tuple[int, str]:
    res = CliRunner().invoke(app, argv)
    out = res.stdout + res.stderr
    assert not (res.exception and not isinstance(res.exception, SystemExit)), (
        argv, repr(res.exception), out[-1500:])
    assert "internal error" not in out and "Traceback" not in out, (argv, out[-1500:])
    return res.exit_code, out


def _outside(tree: dict) -> dict:
    return {k: v for k, v in tree.items() if k != "results" and not k.startswith("results/")}


@fuzz(90)
@given(mutations=st.lists(MUTATION, min_size=1, max_size=3))
def test_fuzz_optimize_sections_and_overrides(mutations):
    """validate and optimize agree on invalid input (optimize exits 2 only where validate
    does, but a spec whose deep checks only the build can make), never exit 1, write
    nothing outside the result folders, stay within 500 MB of the peak so far."""
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        plant_decoys(root)
        text, overrides = _example(mutations, root)
        if text is None:
            return
        (root / "s.yaml").write_text(text)
        sets = [a for o in overrides for a in ("-s", o)]
        before = snapshot(root)
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        cwd = os.getcwd()
        os.chdir(root)
        try:
            with hang_guard(60):  # a CPU-time guard, not a timing assertion
                v_code, v_out = _run(["validate", "s.yaml", *sets])
                o_code, o_out = _run(["optimize", "s.yaml", "-q", "--no-replay", *sets])
        finally:
            os.chdir(cwd)
        event(f"validate {v_code}, optimize {o_code}")  # --hypothesis-show-statistics
        assert v_code in (0, 2), v_out[-800:]
        assert o_code in (0, 2, 3), o_out[-800:]
        if v_code == 2:  # what validate refuses, optimize refuses (and nothing is written)
            assert o_code == 2, (v_out[-400:], o_out[-400:])
        after = snapshot(root)
        if o_code == 2:
            assert after == before
        else:  # a result (or a failed one) under results/, nothing else
            assert _outside(after) == _outside(before)
        grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - peak
        assert grown < MAX_RSS_GROWTH_KB, (mutations, grown)

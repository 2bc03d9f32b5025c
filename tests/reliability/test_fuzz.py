"""Hostile input: thousands of malformed and adversarial specs.

Every spec ends in a clear error (``SpecError`` in-process, exit code 2 through
the CLI) or a valid run (exit 0, or 3 for a numerical failure) — never a
traceback, an "internal error", a hang, or a file outside the output folder.

Two layers, so the file stays fast in CI:

- in-process (most examples): ``dde.spec.load_spec`` + ``dde.run.assemble.build``
  must raise :class:`SpecError` only (or succeed);
- through the real CLI (``typer.testing.CliRunner`` on ``dde.cli.main.app``, fewer
  examples, very short horizons), each in a fresh directory that is checked
  afterwards for files outside ``results/<name>`` and ``results/<name>-failed``.

Example counts scale with ``DDE_FUZZ_PROFILE`` (``ci``, default, under a minute;
``nightly``: twenty times more and randomized) or ``DDE_FUZZ_SCALE`` (a factor).
Each example runs under a SIGALRM guard (a hang is a failure, not a timeout).
"""

from __future__ import annotations

import copy
import json
import math
import os
import tempfile
import traceback
from pathlib import Path

import h5py
import pytest
import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from dde.errors import SpecError
from dde.run.assemble import build
from dde.spec import load_spec, short
from tests.helpers import hang_guard

REPO = Path(__file__).resolve().parents[2]
PROFILE = os.environ.get("DDE_FUZZ_PROFILE", "ci")
SCALE = float(os.environ.get("DDE_FUZZ_SCALE", "20" if PROFILE == "nightly" else "1"))


def n_examples(ci: int) -> int:
    return max(1, int(ci * SCALE))


BASE_SETTINGS = settings(
    deadline=None,  # the guard below bounds each example; first builds compile models
    database=None,  # never write .hypothesis/ into the repository or the CWD
    derandomize=PROFILE != "nightly",  # CI: the same examples every time
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                           HealthCheck.filter_too_much],
    print_blob=True,
    # DDE_FUZZ_SHRINK=0: report failures unshrunk (faster when exploring)
    phases=list(Phase) if os.environ.get("DDE_FUZZ_SHRINK", "1") == "1" else
    [Phase.explicit, Phase.generate],
)


def fuzz(ci_examples: int) -> settings:
    return settings(BASE_SETTINGS, max_examples=n_examples(ci_examples))


IN_PROCESS_GUARD_S = 10.0  # a spec must be refused or built within this (first builds compile)
CLI_GUARD_S = 20.0


class Hang(Exception):
    pass


def guard(seconds: float):
    """A hang becomes a failure (SIGALRM), not a stuck test run."""
    return hang_guard(seconds, Hang)


# --------------------------------------------------------------------------- valid bases

BASES: dict[str, dict] = {
    "pendulum": {
        "name": "fuzz-pendulum",
        "model": {"name": "pendulum", "params": {"m": 1.0, "l": 1.0}},
        "formulation": {"method": "lambda_dot", "alpha": 5.0, "beta": 5.0},  # no gamma: unused
        "initial": {"q": {"x": 0.3, "y": -0.95}, "qdot": {"x": 0.0}},
        "controller": {"type": "constant", "inputs": {"tau_x": 0.05}},
        "horizon": {"t_end": 0.05, "dt": 0.01},
        "solver": {"method": "cvodes_bdf", "rtol": 1e-6, "atol": 1e-8, "max_residual": 1.0},
        "outputs": {"rerun": False},
    },
    "rolling_disk": {
        "name": "fuzz-disk",
        "model": {"name": "rolling_disk"},
        "initial": {"qdot": {"x": 2.0, "theta": 0.4, "phi": 2.0}},
        "disturbances": [{"t": 0.02, "state": "theta_dot", "impulse": 0.1}],
        "horizon": {"t_end": 0.05, "dt": 0.01},
        "solver": {"method": "cvodes_bdf", "rtol": 1e-6, "atol": 1e-8},
        "outputs": {"rerun": False},
    },
    "wheel": {
        "name": "fuzz-wheel",
        "figure": "4.2",
        "model": {"name": "flexible_wheel_2d",
                  "params": {"m": 1.0, "r0": 1.0, "k": 100.0, "g": 9.81, "mu": 10.0}},
        "formulation": {"method": "lambda_dot", "gamma": 1.0},
        "terrain": {"type": "flat"},
        "initial": {"q": {"x": 0.0, "theta": 0.0}},
        "controller": {"type": "pd", "laws": {"tau_theta": {
            "coordinate": "theta", "kp": 100.0, "kd": 10.0, "feedforward": 1.0,
            "desired": {"type": "ramp", "slope": 0.5}}}},
        "horizon": {"t_end": 0.05, "dt": 0.005},
        "solver": {"method": "cvodes_bdf", "rtol": 1e-9, "atol": 1e-11},
        "outputs": {"rerun": False},
    },
}


def test_bases_are_valid_and_run(tmp_path, monkeypatch):
    """The fuzz mutates specs that are valid to start with (else it tests nothing)."""
    from dde.cli.main import app

    monkeypatch.chdir(tmp_path)
    for key, base in BASES.items():
        (tmp_path / f"{key}.yaml").write_text(yaml.safe_dump(base))
        build(load_spec(tmp_path / f"{key}.yaml"))
        res = CliRunner().invoke(app, ["run", f"{key}.yaml", "-q"])
        assert res.exit_code == 0, (key, res.output, res.exception)
        with h5py.File(tmp_path / "results" / base["name"] / "trajectory.h5", "r") as f:
            assert bool(f.attrs["complete"])


# --------------------------------------------------------------------------- strategies

EVIL_STRINGS = [
    "", " ", "\t", "\n", "\x00", "\x7f", "\ufeff", "\u202e", "💥", "ℕ𝔸ℕ", "é" * 300,
    "../../escaped", "/etc/passwd", "~", "C:\\Windows", "results/../..", ".", "..",
    "nan", ".nan", "-.inf", "1e-9", "1e400", "0x10", "0o17", "1_000", "+1", "-0",
    "yes", "no", "on", "null", "~", "True", "2001-12-14", "12:30:45", "&a", "*a", "!!python",
    "{", "}", "[", "]", ": :", "- -", "'", '"', "%TAG", "---", "...", "x" * 2_000,
    "pendulum", "rolling_disk", "flexible_wheel_2d", "lambda_dot", "gear", "idas",
    "cvodes_bdf", "rk45", "constant", "pd", "flat", "gaussian", "heightmap", "step",
    "theta", "x_dot", "tau_x", "tau_theta", "lambda_1",
]
HUGE_INTS = [2**63, -(2**63) - 1, 2**64, 10**308, 10**309, 10**400, -(10**400), 10**4000]
EVIL_FLOATS = [math.nan, math.inf, -math.inf, 0.0, -0.0, 5e-324, 1e-300, 1.7976931348623157e308,
               -1.7976931348623157e308, 1e300, 1e-12, 1e12, 4.9e-324]

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.sampled_from(HUGE_INTS),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(EVIL_FLOATS),
    st.text(max_size=20),
    st.sampled_from(EVIL_STRINGS),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.dictionaries(st.one_of(st.text(max_size=8), st.sampled_from(EVIL_STRINGS)),
                        inner, max_size=4),
    ),
    max_leaves=12,
)


def deep(depth: int, leaf=1.0, kind: str = "dict"):
    out = leaf
    for _ in range(depth):
        out = {"a": out} if kind == "dict" else [out]
    return out


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _paths(v, (*prefix, i))


def _set(obj, path, value):
    node = obj
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


def _delete(obj, path):
    node = obj
    for p in path[:-1]:
        node = node[p]
    del node[path[-1]]


@st.composite
def mutated_specs(draw) -> dict:
    """A valid base with a few structural mutations (wrong types, huge/NaN numbers,
    unicode, deep nesting, unknown keys, missing keys)."""
    spec = copy.deepcopy(BASES[draw(st.sampled_from(sorted(BASES)))])
    for _ in range(draw(st.integers(1, 4))):
        paths = [p for p in _paths(spec) if p]
        path = draw(st.sampled_from(paths))
        op = draw(st.sampled_from(["value", "value", "value", "number", "delete", "add",
                                   "deep", "wrap"]))
        if op == "value":
            _set(spec, path, draw(values))
        elif op == "number":
            _set(spec, path, draw(st.one_of(st.floats(), st.sampled_from(EVIL_FLOATS),
                                            st.sampled_from(HUGE_INTS))))
        elif op == "delete":
            _delete(spec, path)
        elif op == "add":
            parent = path[:-1]
            node = spec
            for p in parent:
                node = node[p]
            if isinstance(node, dict):
                node[draw(st.one_of(st.text(max_size=10), st.sampled_from(EVIL_STRINGS)))] = \
                    draw(values)
        elif op == "deep":
            _set(spec, path, deep(draw(st.integers(5, 40)), draw(scalars),
                                  draw(st.sampled_from(["dict", "list"]))))
        else:  # wrap the current value in a list / mapping
            node = spec
            for p in path[:-1]:
                node = node[p]
            old = node[path[-1]]
            node[path[-1]] = draw(st.sampled_from([[old], {"value": old}, [old, old]]))
        if not paths or not isinstance(spec, dict):
            break
    return spec


# the text of a mutated spec, written by libyaml's emitter when PyYAML has it: the
# test's own step, not dde's (dde reads it with its own loader); the pure-Python
# emitter was a third of the in-process fuzz's time
_SPEC_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def spec_text(data) -> str:
    return yaml.dump(data, Dumper=_SPEC_DUMPER)


def _dump(data, draw) -> str:
    style = draw(st.sampled_from(["block", "flow", "json"]))
    if style == "json":
        return json.dumps(data, allow_nan=True, default=str)
    return yaml.safe_dump(data, default_flow_style=style == "flow", allow_unicode=draw(
        st.booleans()), sort_keys=draw(st.booleans()))


def billion_laughs(depth: int, width: int) -> str:
    lines = ["name: bomb", "a0: &a0 [" + ",".join(['"lol"'] * width) + "]"]
    for i in range(1, depth):
        lines.append(f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * width) + "]")
    lines.append(f"model: {{name: pendulum, params: *a{depth - 1}}}")
    return "\n".join(lines) + "\n"


TAGS = [
    "!!python/object/apply:os.system ['touch pwned']",
    "!!python/object/new:os.system ['touch pwned']",
    "!!python/name:os.system",
    "!!python/module:os",
    "!!python/object:dde.spec.Spec {}",
    "!!python/tuple [1, 2]",
    "!!binary aGVsbG8=",
    "!!binary '!!!not base64'",
    "!!set {a, b}",
    "!!omap [a: 1, b: 2]",
    "!!pairs [a: 1, a: 2]",
    "!!timestamp 2001-12-14t21:59:43.10-05:00",
    "!!timestamp 2001-13-45",
    "2001-12-14",
    "!!float abc",
    "!!int 0xZZ",
    "!!int 12" + "3" * 5000,
    "!!float 1e400",
    "!!str 5",
    "!!null ''",
    "!!bool maybe",
    "!custom {a: 1}",
    "!<tag:yaml.org,2002:python/object/apply:os.system> ['touch pwned']",
    "&x [*x]",
    "1" * 5000,
    "-" + "9" * 4400,
    "0." + "0" * 5000 + "1",
    "1e99999",
]


@st.composite
def hostile_texts(draw) -> str | bytes:
    """Raw spec text: tags, anchors, aliases, bombs, binary, broken YAML, giants."""
    kind = draw(st.sampled_from([
        "mutated", "mutated", "mutated", "tag", "alias", "merge", "bomb", "nesting",
        "binary", "text", "empty", "spliced", "multi", "bom", "huge",
    ]))
    if kind == "mutated":
        return _dump(draw(mutated_specs()), draw)
    base = copy.deepcopy(BASES[draw(st.sampled_from(sorted(BASES)))])
    text = yaml.safe_dump(base, sort_keys=False)
    if kind == "tag":
        tag = draw(st.sampled_from(TAGS))
        where = draw(st.sampled_from(["name", "horizon", "t_end", "params", "top", "key"]))
        if where == "name":
            return text.replace(f"name: {base['name']}", f"name: {tag}", 1)
        if where == "t_end":
            return text.replace("t_end: 0.05", f"t_end: {tag}", 1)
        if where == "params" and "params:" in text:
            return text.replace("params:", f"params: {tag}\nxparams:", 1)
        if where == "key":
            return text + f"? {tag}\n: 1\n"
        if where == "horizon":
            return text.replace("horizon:", f"horizon: {tag}\nxhorizon:", 1)
        return f"{tag}\n" if draw(st.booleans()) else text + f"extra: {tag}\n"
    if kind == "alias":
        # legitimate-looking anchors and aliases, sometimes pointing at the wrong type
        target = draw(st.sampled_from(["model", "horizon", "solver", "name", "initial"]))
        payload = draw(st.sampled_from([
            "{t_end: 0.05, dt: 0.01}", "{name: pendulum}", "[1, 2, 3]", "0.05", "pendulum",
            "&inner {a: *inner}", "{q: {x: 1.0}}", "*A",
        ]))
        rest = yaml.safe_dump({k: v for k, v in base.items() if k != target}, sort_keys=False)
        return f"_anchor: &A {payload}\n{rest}{target}: *A\n"
    if kind == "merge":
        return ("defaults: &d {t_end: 0.05, dt: 0.01}\n"
                + text.replace("horizon:", "horizon:\n  <<: *d\n  dt2: 1\nold_horizon:", 1))
    if kind == "bomb":
        return billion_laughs(draw(st.integers(2, 12)), draw(st.integers(2, 12)))
    if kind == "nesting":
        n = draw(st.sampled_from([13, 50, 400, 400, 1000]))  # 10**5: the fixed cases
        opener, closer = draw(st.sampled_from([("[", "]"), ("{a: ", "}"), ("- ", "")]))
        if opener == "- ":
            body = "\n".join("  " * i + "-" for i in range(min(n, 2000))) + " 1"
            return text + "deep:\n" + body + "\n"
        return text + "deep: " + opener * n + "1" + closer * n + "\n"
    if kind == "binary":
        return draw(st.binary(max_size=300)) + draw(st.sampled_from([b"", b"\xff\xfe", b"\x00"]))
    if kind == "text":
        return draw(st.text(max_size=200))
    if kind == "empty":
        return draw(st.sampled_from(["", " ", "\n\n", "---\n", "...\n", "# only a comment\n",
                                     "~\n", "null\n", "[]\n", "{}\n", "42\n", "'a string'\n"]))
    if kind == "spliced":
        pos = draw(st.integers(0, len(text)))
        cut = draw(st.integers(0, 30))
        insert = draw(st.one_of(st.text(max_size=10), st.sampled_from(
            [":", "- ", "\t", "&a ", "*a", "!!", "{", "[", "'", '"', "\n  ", "\x00", "#"])))
        return text[:pos] + insert + text[pos + cut:]
    if kind == "multi":
        return text + "---\n" + text
    if kind == "bom":
        return "\ufeff" + text if draw(st.booleans()) else text.replace("\n", "\r\n")
    # huge: just over the size limit, or a giant scalar inside it
    if draw(st.booleans()):
        return text + "description: '" + "x" * 1_000_001 + "'\n"
    return text.replace(f"name: {base['name']}", f"name: {'n' * 3000}", 1)


overrides = st.lists(
    st.one_of(
        st.builds(lambda k, v: f"{k}={v}",
                  st.sampled_from(["horizon.t_end", "horizon.dt", "model.params.m", "name",
                                   "solver.rtol", "solver.method", "initial.q.x", "model",
                                   "controller.type", "nonexistent.key", "horizon", "a..b",
                                   ".x", "x.", "model.params.m.deeper", "disturbances",
                                   "formulation.gamma", "terrain.type", "outputs.hdf5"]),
                  st.one_of(st.sampled_from(EVIL_STRINGS), st.text(max_size=10),
                            st.sampled_from(["[1, 2]", "{a: 1}", "!!python/name:os.system",
                                             "&a [*a]", ".nan", "1e400", "-1", "0", "1" * 5000,
                                             "[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]"]))),
        st.text(max_size=15),
    ),
    max_size=3,
)


# --------------------------------------------------------------------------- known bugs

# Crashes found by this fuzz in code outside the reliability owner's files. Each
# is reproduced by a strict xfail test in this file; while it is open the fuzz
# tolerates exactly that signature (exception type + raising module + message
# fragment) and nothing else. When the fix lands, the xfail test fails: delete
# both the entry and the xfail marker.
#
# None is open. Fixed (issue #10), each with its regression test: an unhashable
# controller.type / signal type (pipeline/control/laws.py, signals.py:
# test_bug_*_type_list_is_a_spec_error), scipy's failures as internal errors
# (pipeline/simulate/integrators.py: test_reliability_numerics.py::test_bug_scipy_*
# and test_bug_radau_nan_jacobian) and SpecError messages of tens of kilobytes
# (pipeline/errors.py: test_bug_spec_error_messages_stay_short). Issue 16: a mass of
# 1.7976931348623157e308 kg (EVIL_FLOATS) in test_fuzz_numbers_run_or_fail_cleanly gave
# a finite state with E = m g y = -inf; the failed run's summary computed inf - inf
# (NaN, a RuntimeWarning). The first non-finite output now ends a run and is named in
# its diagnostics (pipeline/simulate/run.py:
# test_numerics.py::test_bug_fuzz_infinite_energy_is_a_numerical_failure_*).
KNOWN_BUGS: dict[str, tuple[type, str, str]] = {}


def _known(exc: BaseException) -> str | None:
    """The KNOWN_BUGS key of ``exc``: its type and message fragment match and the
    innermost frame of the project's own code is in the named module."""
    tb = [f for f in traceback.extract_tb(exc.__traceback__) if "/pipeline/" in f.filename]
    where = tb[-1].filename if tb else ""
    for key, (etype, module, fragment) in KNOWN_BUGS.items():
        if isinstance(exc, etype) and module in where and fragment in str(exc):
            return key
    return None


MAX_MESSAGE = 4000


def assert_clear(exc: SpecError) -> None:
    msg = str(exc)
    assert msg.strip(), "empty error message"
    assert "Traceback" not in msg
    assert len(msg) < MAX_MESSAGE, f"error message of {len(msg)} characters: {msg[:300]}..."


def check_in_process(path: Path, extra: list[str]) -> str:
    """load + build: SpecError or success, within the guard. Returns the outcome."""
    try:
        with guard(IN_PROCESS_GUARD_S):
            build(load_spec(path, extra))
    except SpecError as exc:
        assert_clear(exc)
        return "error"
    except Hang:
        raise
    except Exception as exc:  # noqa: BLE001 - the point of the test
        if _known(exc):
            return f"known:{_known(exc)}"
        raise AssertionError(
            f"{type(exc).__name__} instead of SpecError for {path.read_bytes()[:300]!r} "
            f"with overrides {short(extra)!r}: {short(str(exc))}") from exc
    return "built"


# --------------------------------------------------------------------------- in-process fuzz


@pytest.fixture(scope="module")
def sandbox(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@fuzz(1300)
@given(spec=mutated_specs(), extra=overrides)
def test_fuzz_mutated_specs_in_process(spec, extra, sandbox):
    path = sandbox / "spec.yaml"
    try:
        text = spec_text(spec)
    except (yaml.YAMLError, RecursionError, UnicodeError):
        return
    path.write_text(text)
    check_in_process(path, extra)


@fuzz(700)
@given(text=hostile_texts(), extra=overrides)
def test_fuzz_hostile_texts_in_process(text, extra, sandbox):
    path = sandbox / "hostile.yaml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
    check_in_process(path, extra)
    assert not (sandbox / "pwned").exists() and not Path("pwned").exists()


# --------------------------------------------------------------------------- through the CLI


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _is_hang(exc: BaseException | None) -> bool:
    """A Hang, possibly wrapped (raised inside a C extension's callback)."""
    seen = 0
    while exc is not None and seen < 10:
        if isinstance(exc, Hang):
            return True
        exc, seen = exc.__cause__ or exc.__context__, seen + 1
    return False


def check_cli(text: str | bytes, extra: list[str], parent: Path, guard_s: float = CLI_GUARD_S,
              hang_is_known: bool = False) -> int:
    """Run ``dde run`` in a fresh directory inside ``parent``; check the outcome."""
    from dde.cli.main import app

    before_parent = set(os.listdir(parent))
    work = Path(tempfile.mkdtemp(dir=parent))
    spec = work / "spec.yaml"
    spec.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
    cwd = os.getcwd()
    os.chdir(work)
    try:
        with guard(guard_s):
            args = [f"--set={o}" for o in extra]
            res = CliRunner().invoke(app, ["run", "spec.yaml", *args, "--no-recording", "-q"])
    finally:
        os.chdir(cwd)
    out = res.output
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        if _is_hang(res.exception):
            if hang_is_known:
                return -1
            raise res.exception
        if not _known(res.exception):
            raise AssertionError(
                f"exception {type(res.exception).__name__}: {res.exception} for "
                f"{spec.read_bytes()[:300]!r} {extra!r}\n"
                + "".join(traceback.format_exception(res.exception)))
        return -1
    assert res.exit_code in (0, 2, 3), (res.exit_code, out)
    assert "Traceback" not in out and "internal error" not in out, out
    if res.exit_code == 2:
        assert res.stderr.startswith("error: "), out
    if res.exit_code == 3:
        assert "simulation failed" in res.stderr, out
    # nothing outside the work folder, nothing in it but the spec and results/<name>[-failed]
    assert set(os.listdir(parent)) == before_parent | {work.name}
    assert not (parent / "escaped").exists() and not (parent.parent / "escaped").exists()
    made = _tree(work) - {"spec.yaml"}
    if res.exit_code == 2:
        assert made <= {"results"}, made
    if made:
        tops = {p.split(os.sep)[1] for p in made if p.count(os.sep) >= 1}
        assert len(tops) <= 2 and all(not t.startswith(".") for t in tops), made
        names = {t.removesuffix("-failed") for t in tops}
        assert len(names) <= 1, made
        for top in tops:
            meta = json.loads((work / "results" / top / "run.json").read_text())
            # with overrides a run goes to results/<name>+<short spec_hash>, never <name>
            own = f"{meta['name']}+{meta['spec_hash'][:8]}" if extra else meta["name"]
            assert top in (own, own + "-failed"), (top, meta)
            assert meta["complete"] is (top == own), (top, meta)
            assert meta["canonical"] is (top == own and not extra), (top, meta)
            assert (res.exit_code == 3) is (top != own), (top, res.exit_code)
            with h5py.File(work / "results" / top / "trajectory.h5", "r") as f:
                assert bool(f.attrs["complete"]) == meta["complete"]
    return res.exit_code


SHORT = ["horizon.t_end=0.03"]


@fuzz(100)
@given(spec=mutated_specs(), extra=overrides, short=st.booleans())
def test_fuzz_mutated_specs_through_the_cli(spec, extra, short, sandbox):
    try:
        text = spec_text(spec)
    except (yaml.YAMLError, RecursionError, UnicodeError):
        return
    check_cli(text, (SHORT if short else []) + extra, sandbox)


@fuzz(100)
@given(text=hostile_texts(), extra=overrides)
def test_fuzz_hostile_texts_through_the_cli(text, extra, sandbox):
    check_cli(text, [*SHORT, *extra], sandbox)
    assert not (sandbox / "pwned").exists()


@fuzz(80)
@given(
    base=st.sampled_from(sorted(BASES)),
    params=st.dictionaries(st.sampled_from(["m", "l", "k", "mu", "r0", "g", "c", "J_theta"]),
                           st.one_of(st.floats(-1e30, 1e30), st.sampled_from(EVIL_FLOATS)),
                           max_size=3),
    rtol=st.sampled_from([1e-12, 1e-6, 0.5, 0.99]),
    # the SUNDIALS integrators only: scipy's step in Python (up to max_num_steps = 1e6
    # steps per output interval, as SUNDIALS), so a stiff hostile case is bounded but
    # can outlast the guard; their failures are tested in test_reliability_numerics.py
    method=st.sampled_from(["cvodes_bdf", "cvodes_adams"]),
    ic=st.floats(-1e6, 1e6),
)
def test_fuzz_numbers_run_or_fail_cleanly(base, params, rtol, method, ic, sandbox):
    """Valid structure, hostile numbers: exit 0, 2 or 3 and a well-formed folder."""
    spec = copy.deepcopy(BASES[base])
    own = {"pendulum": {"m", "l", "g", "c"}, "rolling_disk": {"m", "r", "J_theta"},
           "wheel": {"m", "r0", "k", "g", "mu"}}[base]
    spec["model"]["params"] = {k: v for k, v in params.items() if k in own}
    spec["solver"].update(method=method, rtol=rtol, atol=rtol)
    coord = {"pendulum": "x", "rolling_disk": "theta", "wheel": "r"}[base]
    spec.setdefault("initial", {}).setdefault("q", {})[coord] = ic
    check_cli(yaml.safe_dump(spec), [], sandbox)


# --------------------------------------------------------------------------- character set


def test_error_messages_are_single_line_for_fixed_hostile_inputs(tmp_path):
    """A few fixed cases, so a regression names itself without shrinking."""
    cases = {
        "binary": b"\x00\xff\xfe\x89HDF\r\n\x1a\n",
        "empty": b"",
        "bomb": billion_laughs(9, 10).encode(),
        "deep-flow": b"deep: " + b"[" * 100_000 + b"]" * 100_000 + b"\n",
        "deep-map": b"deep: " + b"{a: " * 5_000 + b"1" + b"}" * 5_000 + b"\n",
        "recursive-anchor": b"name: x\nmodel: &m {name: pendulum, params: *m}\n",
        "python-tag": b"name: !!python/object/apply:os.system ['touch pwned']\n",
        "giant-int": b"name: x\nmodel: {name: pendulum}\nhorizon: {t_end: " + b"1" * 5000
        + b"}\n",
        "timestamp-in-free-form": b"name: x\nmodel: {name: pendulum}\nhorizon: {t_end: 1}\n"
        b"controller: {type: constant, when: 2001-12-14}\n",
        "set-in-free-form": b"name: x\nmodel: {name: pendulum}\nhorizon: {t_end: 1}\n"
        b"sweep: !!set {a, b}\n",
        "bytes-in-free-form": b"name: x\nmodel: {name: pendulum}\nhorizon: {t_end: 1}\n"
        b"sweep: {a: !!binary aGVsbG8=}\n",
        "nul-char": b"name: x\x00y\n",
        "latin1": "name: caf\xe9\n".encode("latin-1"),
        "too-big": b"description: '" + b"x" * 1_000_001 + b"'\n",
    }
    for case, data in cases.items():
        path = tmp_path / f"{case}.yaml"
        path.write_bytes(data)
        with guard(IN_PROCESS_GUARD_S):
            with pytest.raises(SpecError) as info:
                build(load_spec(path))
        assert_clear(info.value)
        assert "\n" not in str(info.value), (case, str(info.value))
    assert not (tmp_path / "pwned").exists()



# --------------------------------------------------------------------------- bugs found


def _spec_file(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_bug_controller_type_list_is_a_spec_error(tmp_path):
    data = copy.deepcopy(BASES["pendulum"])
    data["controller"]["type"] = ["constant"]
    with pytest.raises(SpecError) as info:
        build(load_spec(_spec_file(tmp_path, data)))
    assert info.value.path == "controller.type"


def test_bug_signal_type_list_is_a_spec_error(tmp_path):
    data = copy.deepcopy(BASES["wheel"])
    data["controller"]["laws"]["tau_theta"]["desired"]["type"] = []
    with pytest.raises(SpecError) as info:
        build(load_spec(_spec_file(tmp_path, data)))
    assert info.value.path == "controller.laws.tau_theta.desired.type"


def test_bug_spec_error_messages_stay_short(tmp_path):
    """SpecError repeated repr(value) unclipped: a 10 000-element list as
    controller.laws.*.kd gave a message of tens of kilobytes."""
    data = copy.deepcopy(BASES["wheel"])
    data["controller"]["laws"]["tau_theta"]["kd"] = list(range(10_000))
    with pytest.raises(SpecError) as info:
        build(load_spec(_spec_file(tmp_path, data)))
    assert "controller.laws.tau_theta.kd" in str(info.value)
    assert len(str(info.value)) < MAX_MESSAGE
    assert str(info.value).endswith("…)")  # the value is quoted, cut short
    assert info.value.value == list(range(10_000))  # and kept whole on the exception


def test_spec_error_clips_every_part_but_the_path():
    class Unprintable:
        def __repr__(self):
            raise RuntimeError("no repr")

    long = SpecError("a.b", "m" * 5000, "v" * 5000, ["name"] * 5000)
    assert str(long).startswith("a.b: m") and len(str(long)) < MAX_MESSAGE
    assert str(SpecError("a", "bad", Unprintable())) == "a: bad (got <Unprintable>)"
    assert str(SpecError("a", "bad", 3, ["x", "y"])) == "a: bad (got 3); valid: x, y"


# --------------------------------------------------------------------------- paths


@pytest.fixture
def pathdir(tmp_path, monkeypatch):
    """A working directory holding a valid short spec, and a folder outside it."""
    work = tmp_path / "work"
    outside = tmp_path / "outside"
    work.mkdir()
    outside.mkdir()
    (outside / "precious.txt").write_text("keep me")
    (work / "spec.yaml").write_text(yaml.safe_dump(BASES["pendulum"]))
    monkeypatch.chdir(work)
    return work, outside


def _run(*args):
    from dde.cli.main import app

    return CliRunner().invoke(app, ["run", "spec.yaml", "-q", "--no-recording", *map(str, args)])


def _untouched(root: Path) -> None:
    assert sorted(p.name for p in root.iterdir()) == ["precious.txt"]
    assert (root / "precious.txt").read_text() == "keep me"


@pytest.mark.parametrize("name", ["../escaped", "../../escaped", "/tmp/escaped", "..", ".",
                                  "a/../../escaped", "sub/dir", "nul\x00byte", "x" * 300,
                                  "~", "-rf", ".hidden", "results/../..", "C:\\x"])
def test_a_name_never_writes_outside_results(name, pathdir):
    work, outside = pathdir
    for how in ("spec", "override"):
        if how == "spec":
            data = dict(BASES["pendulum"], name=name)
            (work / "spec.yaml").write_text(yaml.safe_dump(data))
            res = _run()
        else:
            (work / "spec.yaml").write_text(yaml.safe_dump(BASES["pendulum"]))
            res = _run("-s", f"name={name}")
        assert res.exit_code == 2, (name, how, res.output, res.exception)
        assert res.stderr.startswith("error: name"), res.stderr
        assert sorted(p.name for p in work.iterdir()) == ["spec.yaml"]
        _untouched(outside)
        assert not (work.parent / "escaped").exists()


def test_a_symlinked_result_folder_is_neither_followed_nor_replaced(pathdir):
    work, outside = pathdir
    (work / "results").mkdir()
    link = work / "results" / "fuzz-pendulum"
    link.symlink_to(outside, target_is_directory=True)
    for extra in ([], ["--force"]):
        res = _run(*extra)
        assert res.exit_code == 2, (res.output, res.exception)
        assert "symbolic link" in res.stderr and res.stderr.startswith("error: name")
        assert link.is_symlink() and link.resolve() == outside.resolve()
        _untouched(outside)
    assert sorted(p.name for p in (work / "results").iterdir()) == ["fuzz-pendulum"]


def test_a_symlink_to_another_result_is_not_followed_either(pathdir):
    work, _ = pathdir
    other = dict(BASES["pendulum"], name="other")
    (work / "other.yaml").write_text(yaml.safe_dump(other))
    from dde.cli.main import app

    assert CliRunner().invoke(app, ["run", "other.yaml", "-q"]).exit_code == 0
    before = (work / "results" / "other" / "trajectory.h5").read_bytes()
    (work / "results" / "fuzz-pendulum").symlink_to("other", target_is_directory=True)
    res = _run("--force")
    assert res.exit_code == 2 and "symbolic link" in res.stderr
    assert (work / "results" / "other" / "trajectory.h5").read_bytes() == before


def test_a_symlinked_results_root_is_the_users_choice(pathdir):
    """results/ itself may live elsewhere (a big disk): that link is followed."""
    work, outside = pathdir
    store = outside.parent / "store"
    store.mkdir()
    (work / "results").symlink_to(store, target_is_directory=True)
    res = _run()
    assert res.exit_code == 0, res.output
    assert (store / "fuzz-pendulum" / "trajectory.h5").is_file()
    assert sorted(p.name for p in store.iterdir()) == ["fuzz-pendulum"]


def test_results_that_is_a_file_is_an_error(pathdir):
    work, _ = pathdir
    (work / "results").write_text("not a folder")
    res = _run()
    assert res.exit_code == 2, (res.output, res.exception)
    assert (work / "results").read_text() == "not a folder"


def test_an_explicit_out_may_point_anywhere(pathdir):
    work, outside = pathdir
    dest = outside / "chosen" / "run1"
    res = _run("--out", dest)
    assert res.exit_code == 0, res.output
    assert (dest / "trajectory.h5").is_file()
    assert not (work / "results").exists()
    assert sorted(p.name for p in (outside / "chosen").iterdir()) == ["run1"]
    assert _run("--out", dest, "--force").exit_code == 0  # and replace its own result


@pytest.mark.parametrize("target", ["dot", "dotdot", "root", "empty", "outside", "work",
                                    "symlink", "file"])
def test_an_explicit_out_never_replaces_what_is_not_a_result(target, pathdir):
    work, outside = pathdir
    out = {"dot": ".", "dotdot": "..", "root": "/", "empty": "", "outside": outside,
           "work": work, "symlink": work / "link", "file": outside / "precious.txt"}[target]
    if target == "symlink":
        (work / "link").symlink_to(outside, target_is_directory=True)
    res = _run("--out", out)
    assert res.exit_code == 2, (target, res.output, res.exception)
    assert res.stderr.startswith("error: out"), res.stderr
    _untouched(outside)
    assert (work / "spec.yaml").is_file()
    assert not (work / "results").exists()


@fuzz(60)
@given(name=st.text(alphabet=st.sampled_from(list("aZ09._-/\\~ \x00é$*?[]{}:'\"")),
                    min_size=0, max_size=12))
def test_fuzz_names_stay_inside_results(name, sandbox):
    """Any name: refused (exit 2), or results/<name> exactly, a direct child."""
    spec = dict(BASES["pendulum"], name=name, horizon={"t_end": 0.02, "dt": 0.01})
    try:
        text = yaml.safe_dump(spec)
    except yaml.YAMLError:
        return
    code = check_cli(text, [], sandbox)
    assert code in (0, 2)

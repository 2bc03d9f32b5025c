"""The hostile corpus of issue 31 (tests/hostile/corpus_round3.py) and its special cases:
every case exits 2 (input), 3 (numerics), 130 (interrupt) or 74 (the environment), with
a message naming the field or path, never an internal error, and with decoy files
proving that nothing outside the result folder is created, changed, truncated or
deleted (docs/reliability.md, "Threat model").
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from dde.cli.main import app
from tests.helpers import MANY_RUNS
from tests.hostile.corpus_round3 import (
    CASES,
    INVALID_OPTIMIZE,
    OPT,
    R3,
    env_of,
    has_hsl,
    invalid_spec,
    materialize,
    plant_decoys,
)

REPO = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-c", "from dde.cli import main; main()"]


def snapshot(root: Path) -> dict[str, tuple]:
    """Every entry under ``root`` (links not followed): its kind, and a regular file's
    size and SHA-256 (size, inode and mtime for a big one: the sparse 400 MB files)."""
    out: dict[str, tuple] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in [*dirnames, *filenames]:
            p = Path(dirpath) / name
            st = os.lstat(p)
            rel = str(p.relative_to(root))
            if stat.S_ISLNK(st.st_mode):
                out[rel] = ("link", os.readlink(p))
            elif stat.S_ISREG(st.st_mode):
                if st.st_size > 8 << 20:
                    out[rel] = ("file", st.st_size, st.st_ino, st.st_mtime_ns)
                else:
                    out[rel] = ("file", st.st_size, hashlib.sha256(p.read_bytes()).hexdigest())
            elif stat.S_ISDIR(st.st_mode):
                out[rel] = ("dir",)
            else:
                out[rel] = ("special", stat.S_IFMT(st.st_mode))
    return out


def _invoke(argv: list[str], env: dict[str, str] | None = None):
    res = CliRunner().invoke(app, argv, env=env or {})
    return res, res.stdout + res.stderr


def run_case(case: R3, root: Path, monkeypatch) -> tuple:
    plant_decoys(root)
    materialize(case, root)
    cwd = root / case.cwd
    monkeypatch.chdir(cwd)
    env = env_of(case, root)
    for argv in case.setup:
        res, out = _invoke(argv, env)
        assert res.exit_code == 0, (case.id, argv, out[-800:])
    before = snapshot(root)
    res, output = _invoke(case.argv, env)
    return res, output, before, snapshot(root), cwd


def check_case(case: R3, res, output: str, before: dict, after: dict, cwd: Path,
               root: Path) -> None:
    assert not (res.exception and not isinstance(res.exception, SystemExit)), (
        f"{case.id}: internal error {res.exception!r}")
    assert "internal error" not in output and "Traceback" not in output, output[-800:]
    assert res.exit_code == case.exit, f"{case.id}: exit {res.exit_code}: {output[-800:]}"
    for word in case.keywords:
        assert word in output, f"{case.id}: {word!r} not in {output[-800:]!r}"
    for secret in case.forbidden:
        assert secret not in output, f"{case.id}: echoed {secret!r}"
    if case.exit == 2:  # an input error: nothing created, changed or deleted anywhere
        assert after == before, (case.id, _diff(before, after))
        if not case.creates_results:
            assert not (cwd / "results").exists(), f"{case.id}: created results/"
        return
    results = str((cwd / "results").relative_to(root))

    def outside(tree: dict) -> dict:
        return {k: v for k, v in tree.items()
                if k != results and not k.startswith(results + "/")}

    assert outside(after) == outside(before), (case.id, _diff(before, after))


def _diff(before: dict, after: dict) -> list:
    keys = sorted(set(before) | set(after))
    return [(k, before.get(k), after.get(k)) for k in keys if before.get(k) != after.get(k)]


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_round_three_case(case, tmp_path, monkeypatch, hang_guard):
    if "ma57" in case.id and has_hsl():
        pytest.skip("this machine has the HSL solvers")
    with hang_guard(60):  # a CPU-time guard against a hang, not a timing assertion
        res, output, before, after, cwd = run_case(case, tmp_path, monkeypatch)
    check_case(case, res, output, before, after, cwd, tmp_path)


def test_the_corpus_covers_every_surface_of_the_issue():
    kinds = {c.id.split("-")[0] for c in CASES}
    assert kinds >= {"ipopt", "optimize", "run", "equations", "sweep", "cache"}
    assert len(CASES) >= 50


def test_an_ipopt_opt_in_the_working_folder_changes_nothing(tmp_path, monkeypatch):
    """The solve with an ipopt.opt beside it (max_iter 0, an output file) is the solve
    without it: the same optimum, bit for bit, and the same key."""
    case = next(c for c in CASES if c.id == "ipopt-opt-in-working-folder")
    res, output, *_ = run_case(case, tmp_path, monkeypatch)
    assert res.exit_code == 0, output
    with_file = json.loads((tmp_path / "results" / "op" / "optimize.json").read_text())
    (tmp_path / "ipopt.opt").unlink()
    res, output = _invoke(["optimize", "s.yaml", "-q", "--force"])
    assert res.exit_code == 0, output
    without = json.loads((tmp_path / "results" / "op" / "optimize.json").read_text())
    assert with_file["hash"] == without["hash"]
    assert (with_file["objective"], with_file["iterations"]) == (without["objective"],
                                                                without["iterations"])


@pytest.mark.parametrize("name,change,field", INVALID_OPTIMIZE,
                         ids=[c[0] for c in INVALID_OPTIMIZE])
def test_validate_refuses_what_optimize_refuses(name, change, field, tmp_path, monkeypatch,
                                                hang_guard):
    """The same invalid optimize: section through dde validate and dde optimize: both
    exit 2 naming the same field, and neither writes anything."""
    if name == "ipopt-linear-solver" and has_hsl():
        pytest.skip("this machine has the HSL solvers")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(invalid_spec(change), sort_keys=False))
    with hang_guard(60):
        opt_res, opt_out = _invoke(["optimize", "s.yaml", "-q"])
        val_res, val_out = _invoke(["validate", "s.yaml"])
    assert opt_res.exit_code == 2, (name, opt_out[-600:])
    assert val_res.exit_code == 2, (name, val_out[-600:])
    for out in (opt_out, val_out):
        assert "internal error" not in out
        assert f"{field}:" in out, (name, field, out[-600:])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


def test_a_valid_section_is_valid_for_both(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(OPT, sort_keys=False))
    res, out = _invoke(["validate", "s.yaml"])
    assert res.exit_code == 0, out


# ------------------------------------------------------------------ plugins at the door
def _fake_plugin(site: Path) -> None:
    """A distribution (dist-info, no pip) whose entry points yield the wrong types."""
    (site / "r3plugin.py").write_text("NUMBER = 42\n\nclass NotATerrain:\n    pass\n\n"
                                      "def broken():\n    raise RuntimeError('boom')\n")
    info = site / "r3plugin-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: r3plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[dde.models]\nnot_a_model = r3plugin:NUMBER\n\n"
        "[dde.controllers]\nnot_a_controller = r3plugin:NUMBER\n\n"
        "[dde.terrains]\nnot_a_terrain = r3plugin:NotATerrain\n\n"
        "[dde.kinds]\nnot_a_kind = r3plugin:NUMBER\n")


def test_plugins_of_the_wrong_type_are_listed_as_broken(tmp_path):
    site = tmp_path / "site"
    site.mkdir()
    _fake_plugin(site)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "DDE_DEBUG")}
    env["PYTHONPATH"] = os.pathsep.join([str(site), str(REPO)])
    (tmp_path / "s.yaml").write_text(yaml.safe_dump({
        "name": "x", "model": {"name": "not_a_model"}, "horizon": {"t_end": 0.1}}))
    script = textwrap.dedent("""
        import json, sys
        from typer.testing import CliRunner
        from dde.cli.main import app
        out = {}
        for argv in (["list", "models"], ["list", "controllers"], ["list", "terrains"],
                     ["run", "s.yaml", "-q"], ["validate", "s.yaml"]):
            r = CliRunner().invoke(app, argv)
            out[" ".join(argv)] = [r.exit_code, r.stdout + r.stderr,
                                   repr(r.exception) if r.exception else ""]
        json.dump(out, sys.stdout)
    """)
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout)
    code, text, exc = out["list models"]
    assert code == 0, (text, exc)
    assert "not_a_model: BROKEN PLUGIN" in text and "not a ModelEntry" in text
    assert "pendulum:" in text and "rolling_disk:" in text  # everything else still listed
    code, text, _ = out["list controllers"]
    assert code == 0 and "not_a_controller: BROKEN PLUGIN" in text and "pd:" in text
    code, text, _ = out["list terrains"]
    assert code == 0 and "not_a_terrain: BROKEN PLUGIN" in text and "flat:" in text
    for cmd in ("run s.yaml -q", "validate s.yaml"):
        code, text, exc = out[cmd]
        assert code == 2, (cmd, text, exc)
        assert "model.name" in text and "failed to load" in text, text
    assert not (tmp_path / "results").exists()


def test_a_registry_types_its_entry_points(monkeypatch):
    """In process: what an entry point yields is checked by the registry's interface."""
    import dde.registry as registry
    from dde.models.registry import ModelEntry

    class EP:
        def __init__(self, name, obj):
            self.name, self.value, self._obj = name, f"pkg:{name}", obj

        def load(self):
            if isinstance(self._obj, Exception):
                raise self._obj
            return self._obj

    eps = [EP("an_int", 42), EP("a_str", "model"), EP("raises", ImportError("gone")),
           EP("bad name!", ModelEntry.__new__(ModelEntry))]
    monkeypatch.setattr(registry, "_entry_points", lambda group: eps)
    reg = registry.Registry("model", group="dde.test-r3",
                            check=registry.instance_of(ModelEntry, "a ModelEntry"))
    assert reg.names() == []
    assert set(reg.broken) == {"an_int", "a_str", "raises", "bad name!"}
    assert "not a ModelEntry" in reg.broken["an_int"]
    with pytest.raises(LookupError, match="failed to load"):
        reg.get("an_int")


# ------------------------------------------------------------------ the compile cache
def test_compile_cache_locks_and_logs_are_never_followed(tmp_path, monkeypatch):
    import casadi as ca

    from dde.simulate import compiled

    cache = tmp_path / "cache"
    cache.mkdir()
    monkeypatch.setenv("DDE_CACHE_DIR", str(cache))
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    x = ca.SX.sym("x", 2)
    f = ca.Function("r3", [x], [ca.sin(x) * x[0]])
    key = compiled.library_key(f)
    lock = cache / f"dde_{key}.lock"
    lock.symlink_to(victim)
    monkeypatch.setattr(compiled, "_LOADED", {})
    with pytest.raises(OSError):
        compiled.compiled(f, key=key)
    assert compiled._compiled_or_vm(f, True) is f  # the VM goes on
    assert victim.read_text() == "precious\n" and lock.is_symlink()
    log = cache / f"dde_{key}.log"
    log.symlink_to(victim)
    monkeypatch.setattr(subprocess, "Popen", lambda *a, **k: None)  # no real build
    compiled._spawn_build(key, f, True)
    assert victim.read_text() == "precious\n"
    assert log.is_file() and not log.is_symlink()  # replaced by a file of its own
    compiled.clear_cache()
    assert victim.read_text() == "precious\n"
    os.mkfifo(cache / "dde_fifo.lock")
    compiled.clear_cache()  # a FIFO at a lock's name neither blocks nor breaks it
    assert victim.read_text() == "precious\n"


def test_a_cache_dir_that_is_a_file_only_costs_the_cache(tmp_path, monkeypatch):
    from dde.simulate import compiled

    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv("DDE_CACHE_DIR", str(blocker))
    assert not compiled.cache_usable() and not compiled.compiler_available()
    assert compiled.snapshot() == frozenset()
    assert blocker.read_text() == "x"


# ------------------------------------------------------------------ local workers capped
def test_dask_local_is_capped_like_jobs(monkeypatch):
    from dde.batch import executors, sweep

    cores = os.cpu_count() or 1
    assert sweep.local_workers(10_000, 3) == 3
    assert sweep.local_workers(10_000, 10**6) <= sweep.WORKERS_PER_CORE * cores
    assert sweep.local_workers(1, 10**6) == 1
    seen = {}

    class Fake:
        def __init__(self, warm, n_local=None, **kw):
            seen["n_local"] = n_local

    class Plan:
        def representatives(self, recording):
            return []

        def representative_hashes(self):
            return []

    monkeypatch.setattr(executors, "DaskBackend", Fake)
    sweep._backend(Plan(), 5, None, None, 10_000, None)
    assert seen["n_local"] == 5


# ------------------------------------------------------------------ a full disk: exit 74
def _namespaces_work() -> bool:
    if not shutil.which("unshare") or not sys.platform.startswith("linux"):
        return False
    probe = subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs tmpfs /mnt"],
                           capture_output=True, timeout=60)
    return probe.returncode == 0


DISK_FULL = textwrap.dedent("""
    import json, os, subprocess, sys
    from pathlib import Path
    work = Path(sys.argv[1])
    cli = [sys.executable, "-c", "from dde.cli import main; main()"]
    def dde(*args):
        r = subprocess.run([*cli, *args], cwd=work, capture_output=True, text=True)
        return [r.returncode, r.stderr[-1500:]]
    report = {"good_opt": dde("optimize", "opt.yaml", "-q"),
              "good_run": dde("run", "pend.yaml", "-q")}
    before = {p: (work / "results" / p / "run.json").read_bytes()
              for p in ("op", "pend")}
    fd = os.open(work / "filler", os.O_WRONLY | os.O_CREAT)  # the disk full, to the last block
    for size in (1 << 20, 4096, 1):
        try:
            while True:
                os.write(fd, b"\\0" * size)
        except OSError:
            pass
    os.close(fd)
    report["opt"] = dde("optimize", "opt.yaml", "-q", "--force")
    report["run"] = dde("run", "pend.yaml", "-q", "--force", "-s", "horizon.t_end=0.5")
    report["equations"] = dde("equations", "pendulum", "--out", "eq.tex")
    report["sweep"] = dde("sweep", "pend.yaml", "-q", "-j", "1", "-s", "model.params.m=1,2")
    report["entries"] = sorted(os.listdir(work / "results"))
    report["top"] = sorted(os.listdir(work))
    report["unchanged"] = all((work / "results" / p / "run.json").read_bytes() == b
                              for p, b in before.items())
    json.dump(report, sys.stdout)
""")


@pytest.mark.skipif(not _namespaces_work(), reason="needs mount namespaces (unshare -m)")
def test_a_full_disk_is_exit_74_with_nothing_half_written(tmp_path):
    """On a full file system (a 24 MB tmpfs, filled): dde optimize --force, dde run
    --force, dde equations --out and dde sweep exit 74 naming the destination; the
    previous results are intact and no temporary folder, file or lock is left."""
    from tests.hostile.corpus_round3 import PEND

    work = tmp_path / "disk"
    work.mkdir()
    driver = tmp_path / "driver.py"
    driver.write_text(DISK_FULL)
    files = {"opt.yaml": yaml.safe_dump(OPT), "pend.yaml": yaml.safe_dump(PEND)}
    stage = tmp_path / "stage"
    stage.mkdir()
    for name, text in files.items():
        (stage / name).write_text(text)
    env = {k: v for k, v in os.environ.items() if k != "DDE_DEBUG"}
    env["DDE_CACHE_DIR"] = str(tmp_path / "cache")  # the compile cache off the full disk
    script = (f'mount -t tmpfs -o size=24m tmpfs "{work}" && cp "{stage}"/*.yaml "{work}" && '
              f'exec "{sys.executable}" "{driver}" "{work}"')
    done = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True,
                          text=True, env=env, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout)
    assert report["good_opt"][0] == 0 and report["good_run"][0] == 0, report
    for cmd in ("opt", "run", "equations", "sweep"):
        code, err = report[cmd]
        assert code == 74, (cmd, code, err)
        assert "error: environment:" in err and "No space left on device" in err, (cmd, err)
        assert "internal error" not in err and "Traceback" not in err, err
    assert "results/op" in report["opt"][1] and "results/pend" in report["run"][1]
    assert "eq.tex" in report["equations"][1]
    assert report["unchanged"], report
    hidden = [n for n in report["entries"] + report["top"] if n.startswith(".")]
    assert hidden == [], hidden  # no .tmp-*, .old-*, .lock debris
    assert "eq.tex" not in report["top"]


# ------------------------------------------------------------------ a long C call
def _sigterm_at_cpu(proc: subprocess.Popen, cpu_s: float, what: str,
                    ready=lambda: True) -> tuple[str, str]:
    """SIGTERM to ``proc`` once ``ready()`` holds and it has used ``cpu_s`` seconds of CPU
    (a count, not a clock; the loop only polls); its (stdout, stderr). Killed if the test
    fails on the way."""
    import time

    from dde.run.job import GRACE_S
    from tests.helpers import cpu_seconds

    try:
        while proc.poll() is None and (not ready() or cpu_seconds(proc.pid) < cpu_s):
            time.sleep(0.05)
        assert proc.poll() is None, f"{what} ended before the signal"
        proc.send_signal(signal.SIGTERM)
        return proc.communicate(timeout=GRACE_S * 40)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


@MANY_RUNS
def test_sigterm_inside_a_long_factorization_is_exit_130(tmp_path):
    """IPOPT inside one long MUMPS factorization (200 intervals with MUMPS' default
    scaling: half a minute in one C call) never returns to Python, so Python's signal
    handler cannot run: SIGTERM was ignored for 20 minutes. The watchdog ends the run
    with 130 ("stopped without waiting"), its staging folder and lock removed, the
    previous optimum intact. The signal is sent at 3 s of the child's CPU time (a count,
    not a clock): the solve starts at about 1.5 s (imports, the NLP's build) and its first
    factorization lasts half a minute."""

    from dde.io.store import is_up_to_date
    from dde.run.job import prepare

    work = tmp_path / "w"
    work.mkdir()
    default_mumps = {"mumps_scaling": 77, "mumps_permuting_scaling": 7}  # IPOPT's defaults
    good = {**OPT, "optimize": {**OPT["optimize"], "ipopt": default_mumps}}
    (work / "s.yaml").write_text(yaml.safe_dump(good))
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    env.pop("DDE_DEBUG", None)
    done = subprocess.run([*CLI, "optimize", "s.yaml", "-q"], cwd=work, env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    key = prepare(good).key
    (work / "s.yaml").write_text(yaml.safe_dump(
        {**good, "optimize": {**good["optimize"], "intervals": 200}}))
    proc = subprocess.Popen([*CLI, "optimize", "s.yaml", "-q", "--force"], cwd=work, env=env,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    results = work / "results"
    _, err = _sigterm_at_cpu(proc, 3.0, "the solve",
                             ready=lambda: any(".tmp-" in n for n in os.listdir(results)))
    assert proc.returncode == 130, err[-2000:]
    # the watchdog's words when the signal found IPOPT inside one long C call; since issue
    # 29's block-assembled NLP, a factorization of this problem may be short enough for
    # Python's own handler to run first (IPOPT then reports the KeyboardInterrupt and the
    # run ends as any interrupted run): both end in 130 with nothing written. The
    # watchdog's own path is tested deterministically below.
    assert ("stopped without waiting" in err or "interrupted: no results written" in err), \
        err[-2000:]
    assert "internal error" not in err and "Traceback" not in err, err[-2000:]
    assert sorted(os.listdir(results)) == ["op"], os.listdir(results)
    assert is_up_to_date(results / "op", key, need=("replay/trajectory.h5",))


WATCHED = textwrap.dedent("""
    import signal, sys
    import numpy as np
    from dde.cli.options import _sigterm_interrupts
    from dde.run.job import interrupts_win

    signal.signal(signal.SIGTERM, _sigterm_interrupts)  # as the dde command does
    a = np.random.default_rng(0).standard_normal((6000, 6000))
    try:
        with interrupts_win():
            print("inside", flush=True)
            a = a @ a  # one C call of many seconds (one BLAS thread): no bytecode runs
    except KeyboardInterrupt:
        print("interrupted by Python's handler", flush=True)
        sys.exit(130)
    print("not interrupted", flush=True)
""")


def test_the_watchdog_ends_a_run_whose_c_code_keeps_the_interrupt_from_python(tmp_path):
    """SIGTERM while the main thread is inside one long C call (a BLAS product on one
    thread: Python's handler cannot run until it returns): the watchdog thread ends the
    process after GRACE_S with 130 and says so. The signal is sent once the child has
    used 2 s of CPU time inside the block (a count, not a clock)."""

    from tests.helpers import cpu_seconds

    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-c", WATCHED], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        assert proc.stdout.readline().strip() == "inside"
    except BaseException:
        proc.kill()
        proc.communicate()
        raise
    out, err = _sigterm_at_cpu(proc, cpu_seconds(proc.pid) + 2.0, "the products")
    assert proc.returncode == 130, err[-2000:]
    assert "not interrupted" not in out and "Python's handler" not in out, out
    assert "stopped without waiting" in err and "Traceback" not in err, err[-2000:]


# ------------------------------------------------------------------ bounded memory
BOUNDED = ["optimize-mesh-bomb", "optimize-mesh-bomb-validate", "optimize-memory-budget",
           "run-result-record-huge", "run-out-record-huge", "ipopt-option-file-passwd"]


@pytest.mark.parametrize("case", [c for c in CASES if c.id in BOUNDED], ids=lambda c: c.id)
def test_refused_in_bounded_memory(case, tmp_path):
    """Through the real dde command under RLIMIT_AS = 1.5 GB and RLIMIT_CPU = 60 s (the
    trampoline of tests/hostile/test_bounded.py): exit 2 naming the field, the child's
    own peak RSS below 500 MB — refused before anything is allocated (the mesh bomb ran
    past 110 s at 2.7 GB; a 400 MB run.json was read whole, 902 MB)."""
    from tests.hostile.test_bounded import MAX_RSS_KB, TRAMPOLINE

    plant_decoys(tmp_path)
    materialize(case, tmp_path)
    cwd = tmp_path / case.cwd
    before = snapshot(tmp_path)
    log = tmp_path.parent / f"{tmp_path.name}.out"  # beside the sandbox: it stays unchanged
    report = tmp_path.parent / f"{tmp_path.name}.json"
    env = {**os.environ, "DDE_DEBUG": ""}
    with open(log, "wb") as sink:
        subprocess.run([sys.executable, "-c", TRAMPOLINE, str(report), *case.argv], cwd=cwd,
                       stdout=sink, stderr=sink, env=env, check=True)
    child = json.loads(report.read_text())
    text = log.read_bytes().decode(errors="replace")
    assert child["code"] == case.exit, (case.id, child, text[-600:])
    assert "internal error" not in text
    for word in case.keywords:
        assert word in text, (case.id, text[-600:])
    assert snapshot(tmp_path) == before
    assert child["maxrss"] < MAX_RSS_KB, (case.id, child["maxrss"])

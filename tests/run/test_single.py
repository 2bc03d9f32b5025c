"""The runner: skip when up to date, --force, overrides, atomic writes, failures.

All runs happen in a temporary working directory (fixture ``workdir``), so
``results/`` is ``<tmp>/results``.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dde.errors import SimulationFailure, SpecError
from dde.io.hdf5 import read_trajectory
from dde.io.store import is_up_to_date
from dde.run.assemble import build
from dde.run.job import output_folder, run_spec, variant_name
from dde.spec import load_spec

pytestmark = pytest.mark.usefixtures("workdir")

FLAT = "fig-4.2-wheel2d-flat.yaml"
NAME = "fig-4.2-wheel2d-flat"
SHORT = ["-s", "horizon.t_end=0.5"]
RUN = ["run", FLAT, *SHORT, "--no-recording", "-q"]


def folder_of(workdir: Path, overrides: tuple[str, ...] = ("horizon.t_end=0.5",)) -> Path:
    """The folder of a run of FLAT with ``overrides``: ``results/<name>+<short hash>``
    (a run with overrides never writes the canonical ``results/<name>``)."""
    h = build(load_spec(FLAT, list(overrides))).spec_hash
    return workdir / "results" / variant_name(NAME, h)


VARIANT = "fig-4.2-wheel2d-flat+"  # prefix of every override run's folder


def snapshot(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` (hidden ones included) with its bytes."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def stamp(path: Path) -> tuple[int, int]:
    st = path.stat()
    return st.st_ino, st.st_mtime_ns


def run_json(workdir: Path, overrides: tuple[str, ...] = ("horizon.t_end=0.5",)) -> dict:
    return json.loads((folder_of(workdir, overrides) / "run.json").read_text())


def final_state(workdir: Path, overrides: tuple[str, ...] = ("horizon.t_end=0.5",)
                ) -> dict[str, float]:
    traj, _ = read_trajectory(folder_of(workdir, overrides) / "trajectory.h5")
    return traj.final_state()


def only_entry(workdir: Path) -> list[str]:
    return [p.name for p in (workdir / "results").iterdir()]


# --------------------------------------------------------------------------- up to date / force


def test_unchanged_rerun_is_skipped_and_rewrites_nothing(dde, workdir):
    assert dde(*RUN).exit_code == 0
    folder = folder_of(workdir)
    (folder / "marker").write_text("still here")
    stamps = {p.name: stamp(p) for p in folder.iterdir()}
    files = snapshot(folder)
    h = run_json(workdir)["spec_hash"]

    res = dde(*RUN)
    assert res.exit_code == 0
    assert "up to date" in res.stdout and h in res.stdout and "--force" in res.stdout
    assert {p.name: stamp(p) for p in folder.iterdir()} == stamps
    assert snapshot(folder) == files


def test_force_reruns(dde, workdir):
    assert dde(*RUN).exit_code == 0
    folder = folder_of(workdir)
    before = run_json(workdir)
    state_before = final_state(workdir)
    (folder / "marker").write_text("from the first run")

    res = dde(*RUN, "--force")
    assert res.exit_code == 0
    assert "up to date" not in res.output
    assert not (folder / "marker").exists()  # the folder was replaced by a fresh one
    # times, checksums of timestamped files, and how it was asked for (now with --force)
    measured = ("timings", "files", "provenance", "command_line")
    assert run_json(workdir)["command_line"].endswith("--no-recording --force -q")
    assert {k: v for k, v in run_json(workdir).items() if k not in measured} == \
        {k: v for k, v in before.items() if k not in measured}
    assert set(before["timings"]) >= {"resolve_s", "derive_s", "design_s", "integrate_s",
                                      "simulate_s", "write_hdf5_s"}
    assert final_state(workdir) == state_before  # deterministic: same spec, same numbers
    assert only_entry(workdir) == [folder_of(workdir).name]  # no .old/.tmp left


def test_override_changes_hash_and_result(dde, workdir):
    assert dde(*RUN).exit_code == 0
    h100, r100 = run_json(workdir)["spec_hash"], final_state(workdir)["r"]
    first = snapshot(folder_of(workdir))

    res = dde(*RUN, "-s", "model.params.k=150")
    assert res.exit_code == 0
    assert "up to date" not in res.output
    k150 = ("horizon.t_end=0.5", "model.params.k=150")
    h150 = run_json(workdir, k150)["spec_hash"]
    traj, attrs = read_trajectory(folder_of(workdir, k150) / "trajectory.h5")
    assert h150 != h100 and attrs["spec_hash"] == h150
    assert folder_of(workdir, k150).name == f"{NAME}+{h150[:8]}"
    assert json.loads(attrs["parameters"])["k"] == 150.0
    r150 = traj.final_state()["r"]
    assert r150 != pytest.approx(r100, rel=1e-3)
    assert r150 > r100  # stiffer spring: less static sag (r0 - m g / k)

    # each spec has its own folder: the first run's is untouched, so going back to it
    # is up to date, with the first numbers
    assert snapshot(folder_of(workdir)) == first
    res = dde(*RUN)
    assert "up to date" in res.output
    assert run_json(workdir)["spec_hash"] == h100
    assert final_state(workdir)["r"] == r100
    assert sorted(only_entry(workdir)) == sorted([folder_of(workdir).name,
                                                  folder_of(workdir, k150).name])


def test_explicit_default_value_is_still_up_to_date(dde):
    assert dde(*RUN).exit_code == 0
    res = dde(*RUN, "-s", "model.params.k=100", "-s", "model.params.material_no_slip=0")
    assert res.exit_code == 0
    assert "up to date" in res.stdout


@pytest.mark.parametrize("tamper", ["incomplete", "corrupt", "missing"])
def test_damaged_run_json_forces_a_rerun(tamper, dde, workdir):
    assert dde(*RUN).exit_code == 0
    meta = folder_of(workdir) / "run.json"
    if tamper == "incomplete":
        meta.write_text(json.dumps(run_json(workdir) | {"complete": False}))
    elif tamper == "corrupt":
        meta.write_text("{not json")
    else:
        meta.unlink()
    res = dde(*RUN)
    assert res.exit_code == 0
    assert "up to date" not in res.output
    assert run_json(workdir)["complete"] is True


def test_run_spec_api_reports_skips(workdir):
    first = run_spec(FLAT, ["horizon.t_end=0.5"], recording=False)
    assert not first.skipped
    assert first.folder == folder_of(workdir).resolve()
    assert first.folder.name.startswith(VARIANT)
    assert first.trajectory is not None and len(first.trajectory.t) == 101
    assert first.summary["spec_hash"] == first.spec_hash
    second = run_spec(FLAT, ["horizon.t_end=0.5"], recording=False)
    assert second.skipped and second.trajectory is None
    assert second.spec_hash == first.spec_hash


def test_results_root_argument(workdir):
    res = run_spec(FLAT, ["horizon.t_end=0.5"], recording=False, results_root=workdir / "other")
    assert res.folder == (workdir / "other" / folder_of(workdir).name).resolve()
    assert (res.folder / "trajectory.h5").is_file()
    assert not (workdir / "results").exists()


def test_output_folder_refuses_escaping_names(workdir):
    root = workdir / "results"
    assert output_folder("ok", None, root) == (root / "ok").resolve()
    assert output_folder("ok", "somewhere", root) == Path("somewhere")
    assert output_folder("ok", None, root, "0123456789abcdef") == (root / "ok+01234567").resolve()
    assert output_folder("ok", "somewhere", root, "0123456789abcdef") == Path("somewhere")
    for name in ("../x", "..", "a/../../x", "/etc"):
        with pytest.raises(SpecError) as info:
            output_folder(name, None, root)
        assert info.value.path == "name"


# --------------------------------------------------------------------------- atomicity


def _explode_hdf5(monkeypatch, exc: BaseException):
    calls = []

    def half_written(path, traj, attrs):
        calls.append(Path(path))
        Path(path).write_bytes(b"\x89HDF half a file")
        raise exc

    monkeypatch.setattr("dde.io.hdf5.write_trajectory", half_written)
    # a run's file streams while it integrates; its attributes, written last, fail here
    monkeypatch.setattr("dde.io.stream.publish_stream", half_written)
    return calls


def _explode_summary(monkeypatch, exc: BaseException):
    calls = []

    def half_written(folder, rows, units=None, notes=None):
        calls.append(Path(folder))
        (Path(folder) / "summary.csv").write_text("name,spec_hash\n")
        raise exc

    monkeypatch.setattr("dde.run.single.write_summary", half_written)
    return calls


WRITERS = {"hdf5": _explode_hdf5, "summary": _explode_summary}


@pytest.mark.parametrize("writer", sorted(WRITERS))
def test_failing_writer_leaves_no_result_and_no_temp_folder(writer, monkeypatch, workdir):
    calls = WRITERS[writer](monkeypatch, RuntimeError("disk on fire"))
    with pytest.raises(RuntimeError, match="disk on fire"):
        run_spec(FLAT, ["horizon.t_end=0.5"], recording=False)
    assert len(calls) == 1
    assert calls[0].parent != folder_of(workdir)  # it wrote into a temporary folder
    assert not folder_of(workdir).exists()
    assert list((workdir / "results").iterdir()) == []  # no .tmp-* or .old-* leftovers


@pytest.mark.parametrize("writer", sorted(WRITERS))
def test_failing_writer_keeps_the_previous_good_result(writer, dde, monkeypatch, workdir):
    assert dde(*RUN).exit_code == 0
    good = snapshot(workdir / "results")
    WRITERS[writer](monkeypatch, RuntimeError("disk on fire"))
    res = dde(*RUN, "-s", "model.params.k=150")  # a changed spec: really reruns
    assert res.exit_code != 0
    assert isinstance(res.exception, RuntimeError)
    assert snapshot(workdir / "results") == good
    assert only_entry(workdir) == [folder_of(workdir).name]
    # and the good result is still recognised as up to date
    h = build(load_spec(FLAT, ["horizon.t_end=0.5"])).spec_hash
    assert is_up_to_date(folder_of(workdir), h)


def test_interrupt_while_writing_exits_130_and_keeps_the_old_result(dde, monkeypatch, workdir):
    assert dde(*RUN).exit_code == 0
    good = snapshot(workdir / "results")
    _explode_hdf5(monkeypatch, KeyboardInterrupt())
    res = dde(*RUN, "--force")
    assert res.exit_code == 130
    assert "interrupted" in res.stderr
    assert snapshot(workdir / "results") == good
    assert only_entry(workdir) == [folder_of(workdir).name]


# --------------------------------------------------------------------------- numerical failure


def test_numerical_failure_exits_3_and_keeps_a_partial_trajectory(dde, workdir):
    bad = [*RUN, "-s", "solver.max_residual=1.0e-30"]
    res = dde(*bad)
    assert res.exit_code == 3, res.output
    assert "simulation failed" in res.stderr
    assert "nonholonomic" in res.stderr and "residual" in res.stderr
    assert "partial trajectory kept" in res.stderr
    failed = folder_of(workdir, ("horizon.t_end=0.5", "solver.max_residual=1.0e-30"))
    failed = failed.with_name(f"{failed.name}-failed")
    meta = json.loads((failed / "run.json").read_text())
    assert meta["complete"] is False
    assert meta["failure"]["residual"] == "nonholonomic[0]"
    traj, attrs = read_trajectory(failed / "trajectory.h5")
    assert traj.complete is False
    assert traj.t[-1] < 0.5  # stopped early
    assert traj.failure["t"] == traj.t[-1]  # trimmed at the first offending sample
    assert traj.failure == meta["failure"]
    # a failed run never replaces results: only the -failed folder exists
    assert only_entry(workdir) == [failed.name]
    # an incomplete result is never "up to date"
    assert dde(*bad).exit_code == 3


def test_numerical_failure_through_the_api(workdir):
    with pytest.raises(SimulationFailure) as info:
        run_spec(FLAT, ["horizon.t_end=0.5", "solver.max_residual=1.0e-30"], recording=False)
    bad = folder_of(workdir, ("horizon.t_end=0.5", "solver.max_residual=1.0e-30")).resolve()
    assert info.value.partial == bad.parent / f"{bad.name}-failed"
    assert "residual" in info.value.diagnostics["message"]


def test_failed_run_leaves_an_earlier_good_result_intact(dde, workdir):
    # one destination for both runs (--out): the failing one must not replace the good one
    out = workdir / "mine"
    assert dde(*RUN, "--out", out).exit_code == 0
    good = (out / "trajectory.h5").read_bytes()
    assert dde(*RUN, "-s", "solver.max_residual=1.0e-30", "--out", out).exit_code == 3
    assert (out / "trajectory.h5").read_bytes() == good
    assert json.loads((out / "run.json").read_text())["complete"] is True
    assert (workdir / "mine-failed" / "run.json").is_file()


# --------------------------------------------------------------------------- run identity


SHORT_SPEC = """name: short-flat
extends: fig-4.2-wheel2d-flat.yaml
horizon: {t_end: 0.5, dt: 0.01}
"""


def test_override_run_never_writes_over_the_canonical_result(dde, workdir):
    """The canonical results/<name>/ is the spec as written; a run with -s goes to
    results/<name>+<short spec_hash>/ and records its overrides and command line."""
    (workdir / "short.yaml").write_text(SHORT_SPEC)
    assert dde("run", "short.yaml", "--no-recording", "-q").exit_code == 0
    canonical = workdir / "results" / "short-flat"
    before = snapshot(canonical)
    meta = json.loads((canonical / "run.json").read_text())
    assert meta["canonical"] is True and meta["overrides"] == []

    res = dde("run", "short.yaml", "-s", "model.params.k=150", "--no-recording", "-q")
    assert res.exit_code == 0, res.output
    assert snapshot(canonical) == before  # byte-identical: HDF5, run.json, everything
    h = build(load_spec("short.yaml", ["model.params.k=150"])).spec_hash
    variant = workdir / "results" / f"short-flat+{h[:8]}"
    info = json.loads((variant / "run.json").read_text())
    assert info["spec_hash"] == h != meta["spec_hash"]
    assert info["canonical"] is False and info["overrides"] == ["model.params.k=150"]
    assert info["command_line"].endswith("short.yaml -s model.params.k=150 --no-recording -q")
    traj, attrs = read_trajectory(variant / "trajectory.h5")
    assert attrs["canonical"] is False and attrs["overrides"] == ["model.params.k=150"]
    assert json.loads(attrs["parameters"])["k"] == 150.0
    ref, ref_attrs = read_trajectory(canonical / "trajectory.h5")
    assert ref_attrs["canonical"] is True and json.loads(ref_attrs["parameters"])["k"] == 100.0
    assert traj.final_state()["r"] > ref.final_state()["r"]  # stiffer: less sag
    assert sorted(only_entry(workdir)) == ["short-flat", variant.name]

    # the canonical result is still what a plain run finds up to date
    assert "up to date" in dde("run", "short.yaml", "--no-recording", "-q").stdout
    assert snapshot(canonical) == before


def test_only_the_specs_own_folder_is_canonical(workdir):
    (workdir / "short.yaml").write_text(SHORT_SPEC)
    assert run_spec("short.yaml", recording=False, out="results/short-flat").folder.name \
        == "short-flat"  # --out naming the canonical folder: as dde reproduce does
    assert json.loads((workdir / "results/short-flat/run.json").read_text())["canonical"]
    other = run_spec("short.yaml", recording=False, out="elsewhere")
    assert json.loads((other.folder / "run.json").read_text())["canonical"] is False


def test_override_run_before_any_canonical_run_leaves_no_canonical_folder(workdir):
    (workdir / "short.yaml").write_text(SHORT_SPEC)
    res = run_spec("short.yaml", ["model.params.k=150"], recording=False)
    assert res.folder.name.startswith("short-flat+")
    assert not (workdir / "results" / "short-flat").exists()


# --------------------------------------------------------------------------- RERUN=off


def test_rerun_off_skips_recordings_with_one_warning(dde, workdir, monkeypatch):
    from dde.run import single

    monkeypatch.setenv("RERUN", "off")
    monkeypatch.setattr(single, "_WARNED", [])
    res = dde("run", FLAT, *SHORT)  # a recording is asked for (no --no-recording)
    assert res.exit_code == 0, res.output
    assert res.stderr.count("warning: RERUN=off") == 1
    folder = folder_of(workdir)
    assert (folder / "trajectory.h5").is_file() and not (folder / "recording.rrd").exists()
    assert run_json(workdir)["recording"] == "skipped: RERUN=off in the environment"
    res = dde("run", FLAT, *SHORT, "-s", "model.params.k=150", "-q")
    assert res.exit_code == 0 and "warning" not in res.stderr  # once per process
    monkeypatch.delenv("RERUN")
    assert dde("run", FLAT, *SHORT, "-s", "model.params.k=120", "-q").exit_code == 0
    k120 = folder_of(workdir, ("horizon.t_end=0.5", "model.params.k=120"))
    assert (k120 / "recording.rrd").is_file()
    assert run_json(workdir, ("horizon.t_end=0.5", "model.params.k=120"))["recording"] \
        == "recording.rrd"

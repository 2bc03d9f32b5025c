"""summary.csv stays one wide row per run; summary.md is a grouped table a person can read."""

from __future__ import annotations

import pandas as pd

from dde.io.summary import run_markdown, write_summary

ROW = {"name": "demo", "model": "pendulum", "formulation": "baumgarte", "solver": "cvodes_bdf",
       "t_end": 10.0, "complete": True, "spec_hash": "abc", "max_abs_H": 1e-9,
       "energy_drift": 2e-7, "max_err_theta": 0.25, "r_static": 0.9019, "wall_s": 0.01,
       "nfev": 100, "nsteps": 90, "final_x": 0.5, "final_x_dot": -1.0, "final_note": "a|b"}


def _sections(md: str) -> dict[str, list[list[str]]]:
    out, current = {}, None
    for line in md.splitlines():
        if line.startswith("## "):
            current = out.setdefault(line[3:], [])
        elif line.startswith("| ") and current is not None:
            cells = [c.strip() for c in line.strip("|").replace("\\|", "\0").split("|")]
            current.append([c.replace("\0", "|") for c in cells])
    return out


def test_every_value_lands_in_its_group_with_units():
    md = run_markdown(ROW, {"x": "m", "x_dot": "m/s", "note": ""})
    assert md.startswith("# demo")
    sec = _sections(md)
    assert set(sec) == {"Run", "Constraints and energy", "Tracking errors (state − desired)",
                        "Model metrics", "Solver", "Final state", "Timings (wall clock, s)"}
    run = dict(r for r in sec["Run"][1:])
    assert run["model"] == "pendulum" and run["spec_hash"] == "abc"
    final = dict(r for r in sec["Final state"][1:])
    assert final["x (m)"] == "0.5" and final["x_dot (m/s)"] == "-1"
    assert final["note"] == "a|b"  # pipes escaped: the row still has two cells
    assert dict(sec["Model metrics"][1:])["r_static"] == "0.9019"
    every = [r for rows in sec.values() for r in rows[1:]]
    assert all(len(r) == 2 for r in every)
    assert len(every) == len(ROW) - 1  # every key but the title


def test_csv_keeps_the_wide_row(tmp_path):
    write_summary(tmp_path, [ROW], {"x": "m"})
    df = pd.read_csv(tmp_path / "summary.csv")
    timings = [k for k in ROW if k == "wall_s"]
    assert list(df.columns) == [k for k in ROW if k not in timings] + timings and len(df) == 1
    assert (tmp_path / "summary.md").read_text().startswith("# demo")


def test_several_runs_stay_one_row_each(tmp_path):
    write_summary(tmp_path, [ROW, {**ROW, "name": "other"}])
    lines = (tmp_path / "summary.md").read_text().splitlines()
    assert lines[0].startswith("| name |") and len(lines) == 4


def test_not_applicable_numbers_show_as_a_dash_in_markdown_only(tmp_path):
    row = {**ROW, "rms_radial_error": float("nan")}
    write_summary(tmp_path, [row, row])
    assert "| — |" in (tmp_path / "summary.md").read_text()
    assert pd.isna(pd.read_csv(tmp_path / "summary.csv")["rms_radial_error"]).all()


def test_final_metrics_of_a_model_are_metrics_not_states():
    row = {**ROW, "final_position_error": 0.02}
    sec = _sections(run_markdown(row, {"x": "m", "x_dot": "m/s", "note": ""}))
    assert "final_position_error" in dict(sec["Model metrics"][1:])
    assert "position_error" not in dict(sec["Final state"][1:])


def test_summary_csv_is_written_as_pandas_would(tmp_path):
    """summary.csv is written without pandas (a third of a second of every run) and
    reads back exactly as pandas' own to_csv of the same row."""
    import numpy as np
    import pandas as pd

    from dde.io.summary import write_csv

    rows = [{"name": "a,b \"q\"", "t_end": 0.1, "x": 1 / 3, "nan": float("nan"), "none": None,
             "ok": True, "np_ok": np.bool_(False), "n": 7, "np_n": np.int64(3),
             "np_x": np.float64(2.5e-300), "big": 1.2345678901234567e21, "neg": -0.0}]
    write_csv(tmp_path / "ours.csv", rows)
    pd.DataFrame(rows).to_csv(tmp_path / "pandas.csv", index=False)
    assert (tmp_path / "ours.csv").read_bytes() == (tmp_path / "pandas.csv").read_bytes()


def test_timings_are_their_own_block_never_model_metrics(tmp_path):
    """issue 33: where the time went is apart from what the model did."""
    row = {**ROW, "time_derive_s": 0.5, "time_write_s": 0.1, "solve_s": 2.0}
    sec = _sections(run_markdown(row, {"x": "m"}))
    timings = dict(sec["Timings (wall clock, s)"][1:])
    assert {"time_derive_s", "time_write_s", "solve_s"} <= set(timings)
    assert any(k.startswith("wall_s") for k in timings)
    assert not any(k.startswith(("time_", "wall_s", "solve_s"))
                   for k in dict(sec["Model metrics"][1:]))
    write_summary(tmp_path, [row], {"x": "m"})
    cols = list(pd.read_csv(tmp_path / "summary.csv").columns)
    assert cols[-4:] == ["wall_s", "time_derive_s", "time_write_s", "solve_s"]

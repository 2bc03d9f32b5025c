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


# --------------------------------------------------------------------------- reading it back

CELLS = [  # what write_csv writes, and what a hand-edited or foreign table may hold
    "1.5", " 1.5", "+1.5", "1.", ".5", "1e5", "1E-05", "-0.0", "inf", "-inf", "Infinity",
    "nan", "NaN", "1_000", "0x10", "007", "+7", "-0", "0", "3", "12",
    "9223372036854775807", "-9223372036854775808", "True", "true", "False", "FALSE",
    "yes", "1,5", "e5", "None",
    "null", "NA", "n/a", "-nan", "+nan", "", "gear", "idas", "a b", 'x"y', "4.9e-324",
    "1e-400", "line\nbreak", "[1, 2]", "{'a': 1}",
]


def _pandas_rows(text: str) -> list[dict]:
    import io

    df = pd.read_csv(io.StringIO(text))
    return [{k: (v.item() if hasattr(v, "item") else v) for k, v in df.iloc[i].to_dict().items()}
            for i in range(len(df))]


def _alike(a: list[dict], b: list[dict]) -> bool:
    import math

    def same(u, v):
        if type(u) is not type(v):
            return False
        return (isinstance(u, float) and math.isnan(u) and math.isnan(v)) or u == v
    return len(a) == len(b) and all(
        list(x) == list(y) and all(same(x[k], y[k]) for k in x) for x, y in zip(a, b, strict=True))


def test_the_summary_reader_gives_what_pandas_gives_without_importing_it():
    """read_csv_rows against pandas.read_csv(...).iloc[i] on 1000 random tables of 1-4
    columns (repeated names included) and 1-4 rows of the cells above: the same names,
    values and Python types (int stays int, a missing cell NaN, a row of numbers one
    numeric type). Integers beyond int64 are left out: dde never writes them, and pandas'
    uint64 and object fallbacks for them are not followed."""
    import csv
    import io
    import random

    from dde.io.summary import read_csv_rows

    rng = random.Random(20261225)
    for _ in range(1000):  # 30,000 over ten seeds agreed while writing it
        ncol = rng.randint(1, 4)
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow([rng.choice("abca") for _ in range(ncol)])
        for _ in range(rng.randint(1, 4)):
            w.writerow([rng.choice(CELLS) for _ in range(ncol)])
        text = buf.getvalue()
        ours = read_csv_rows(io.BytesIO(text.encode()))
        assert _alike(ours, _pandas_rows(text)), (text, ours, _pandas_rows(text))


def test_a_written_summary_reads_back_as_pandas_reads_it(tmp_path):
    import subprocess
    import sys

    from dde.io.summary import read_summary

    row = {"model": "pendulum", "complete": True, "nfev": 1234, "t_end": 2.0,
           "max_abs_H": 1.5e-12, "energy_drift": float("nan"), "warnings": "",
           "spec_hash": "0123456789abcdef", "time_solve": 0.25}
    write_summary(tmp_path, [row])
    got = read_summary(tmp_path)
    assert _alike([got], _pandas_rows((tmp_path / "summary.csv").read_text()))
    assert type(got["nfev"]) is int and got["complete"] is True and got["t_end"] == 2.0
    # a sweep worker reads its run's summary without pandas (0.4 s of CPU each)
    code = ("import sys; from pathlib import Path; from dde.io.summary import read_summary; "
            f"read_summary(Path({str(tmp_path)!r})); print('pandas' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"

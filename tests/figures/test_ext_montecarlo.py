"""The Monte-Carlo study's table and figure (pipeline/figures/ext_montecarlo.py): the
success criterion of issue 19 (finished, residuals within max_residual, endpoint ≤ 0.2 m)
counted from sweep tables, per field and overall, and the verdict."""

from __future__ import annotations

import math

import pandas as pd
import pytest
import yaml

from dde.figures import ext_montecarlo as mc


def _closed(endpoints, statuses=None, residual=1e-8):
    n = len(endpoints)
    return pd.DataFrame({"run": range(n), "status": statuses or ["ok"] * n,
                         "terrain.seed": [1 + i % 2 for i in range(n)],
                         "endpoint_error": endpoints, "max_cross_track_error": [0.1] * n,
                         "max_heading_error": [0.05] * n, "max_abs_H": [residual] * n,
                         "max_abs_N": [residual] * n})


def test_success_needs_a_finished_run_small_residuals_and_the_endpoint_within_0_2_m():
    df = _closed([0.05, 0.2, 0.2000001, math.nan, 0.01, 0.01],
                 ["ok", "ok", "ok", "ok", "failed", "ok"])
    df.loc[5, "max_abs_N"] = 0.02  # above the default max_residual 0.01
    assert mc.success(df).tolist() == [True, True, False, False, False, False]
    assert mc.success(df, max_residual=0.05).tolist()[5] is True
    opened = df.rename(columns={"endpoint_error": "position_error"})  # the open loop's name
    assert mc.success(opened).tolist() == mc.success(df).tolist()


def test_rows_per_field_and_overall():
    rows = mc.summary_rows("closed", _closed([0.05, 0.3, 0.1, 0.1]), 1e-2)
    by = {r["field"]: r for r in rows}
    assert set(by) == {"1", "2", "all"}
    assert (by["1"]["successes"], by["1"]["runs"]) == (2, 2)  # runs 0, 2
    assert (by["2"]["successes"], by["2"]["runs"]) == (1, 2)  # run 1 misses
    assert by["all"]["success_rate"] == 0.75 and by["all"]["endpoint_error_max_m"] == 0.3
    assert by["all"]["endpoint_error_median_m"] == 0.1
    # exact binomial interval: 3 of 4 (known values), and the ends for 0/n and n/n
    assert (by["all"]["success_rate_ci95_low"], by["all"]["success_rate_ci95_high"]) == \
        pytest.approx((0.19412, 0.99369), abs=1e-5)
    assert mc.clopper_pearson(0, 9)[0] == 0.0 and mc.clopper_pearson(9, 9)[1] == 1.0
    assert mc.clopper_pearson(9, 9)[0] == pytest.approx(0.025 ** (1 / 9))


def _write(results, name, df, max_residual=1e-2):
    folder = results / name
    folder.mkdir(parents=True)
    df.to_csv(folder / "sweep.csv", index=False)
    (folder / "sweep.yaml").write_text(yaml.safe_dump(
        {"base_spec": {"solver": {"max_residual": max_residual}}}))


def test_table_and_figure_judge_the_closed_loop_rate_against_95_percent(tmp_path):
    """Issue 30: a rate target is met only when the lower end of its 95 % interval meets
    it; 19/20 (95 %, interval 75-99.9 %) is only consistent with it, and the reason says
    how many runs would decide it; 10/20 is missed."""
    results = tmp_path / "results"
    _write(results, mc.CLOSED, _closed([0.02] * 19 + [0.5]))  # 95 %, but on 20 runs
    _write(results, mc.OPEN, _closed([2.0] * 20).rename(
        columns={"endpoint_error": "position_error"}))
    oc = mc.montecarlo_table(results, tmp_path / "tables")
    assert oc.verdict == "consistent with the target"
    assert "on 20 runs" in oc.reason and "75%–100%" in oc.reason
    assert mc.runs_to_decide(19, 20, 0.95) is None  # the target rate itself: never decided
    assert "no affordable number of runs decides it" in oc.reason
    table = pd.read_csv(tmp_path / "tables" / "ext-montecarlo.csv")
    assert list(table.columns) == mc.COLUMNS
    overall = table[table["field"] == "all"].set_index("loop")["success_rate"]
    assert overall.tolist() == [0.95, 0.0]
    fig = mc.montecarlo_figure(results, tmp_path / "figures")
    assert fig.verdict == "consistent with the target"
    assert fig.files[0].read_bytes()[:4] == b"\x89PNG"
    (results / mc.CLOSED / "sweep.csv").unlink()
    _closed([0.02] * 100).to_csv(results / mc.CLOSED / "sweep.csv", index=False)
    assert mc.montecarlo_table(results, tmp_path / "tables").verdict == "target met"
    (results / mc.CLOSED / "sweep.csv").unlink()
    _closed([0.02] * 10 + [0.5] * 10).to_csv(results / mc.CLOSED / "sweep.csv", index=False)
    assert mc.montecarlo_table(results, tmp_path / "tables").verdict == "target missed"


def test_the_runs_that_would_decide_a_rate_target():
    assert mc.runs_to_decide(9, 9, 0.95) == 72  # 0.025^(1/n) >= 0.95 from n = 72
    assert mc.rate_verdict(72, 72, 0.95) == "target met"
    assert mc.rate_verdict(71, 71, 0.95) == "consistent with the target"
    assert mc.rate_verdict(9, 9, 0.95) == "consistent with the target"  # 66-100 %
    n = mc.runs_to_decide(8, 9, 0.95)  # 89 %: decided against the target
    assert mc.clopper_pearson(int(8 / 9 * n), n)[1] < 0.95
    assert mc.rate_verdict(0, 0, 0.95) == "target missed"


def test_the_full_study_is_drawn_once_both_of_its_tables_exist(tmp_path):
    results = tmp_path / "results"
    _write(results, mc.CLOSED, _closed([0.5] * 4))
    _write(results, mc.OPEN, _closed([0.5] * 4))
    assert mc.study_names(results) == mc.LOOPS
    _write(results, mc.CLOSED + mc.FULL_SUFFIX, _closed([0.01] * 80))
    assert mc.study_names(results) == mc.LOOPS  # one table of the two: not yet
    _write(results, mc.OPEN + mc.FULL_SUFFIX, _closed([1.0] * 80))
    oc = mc.montecarlo_table(results, tmp_path / "tables")
    assert oc.verdict == "target met" and "80 runs" in oc.reason

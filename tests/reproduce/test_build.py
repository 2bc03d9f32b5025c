"""make reproduce: shipped sweeps report what they did (ran, up to date, failed)."""

from __future__ import annotations

import yaml

from dde.reproduce import build as reproduce

SWEEP = {"name": "tiny-point", "model": {"name": "pendulum"},
         "initial": {"q": {"x": 1.0, "y": 0.0}}, "horizon": {"t_end": 0.2, "dt": 0.01},
         "outputs": {"rerun": False},
         "sweep": {"name": "tiny", "method": "grid",
                   "parameters": {"model.params.m": [1.0, 2.0]}}}


def test_a_finished_sweep_counts_as_up_to_date(tmp_path, monkeypatch):
    sweeps = tmp_path / "sweeps"
    sweeps.mkdir()
    (sweeps / "tiny.yaml").write_text(yaml.safe_dump(SWEEP))
    monkeypatch.setattr(reproduce, "SWEEPS", sweeps)
    monkeypatch.setattr(reproduce, "RESULTS", tmp_path / "results")
    monkeypatch.chdir(tmp_path)
    (first,) = reproduce.run_sweeps(jobs=1, quick=False)
    assert first[1] == "ran" and "2 runs made" in first[2]
    (second,) = reproduce.run_sweeps(jobs=1, quick=False)
    assert second[1] == "skipped" and "0 runs made, 2 up to date" in second[2]

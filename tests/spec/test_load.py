"""The YAML reader of specs (pipeline/spec/load.py): the per-process memo of parsed texts
gives every caller its own copy and stays bounded."""

from __future__ import annotations

import pytest

import dde.spec.load as load
from dde.errors import SpecError


def test_a_text_parsed_again_is_an_equal_independent_copy():
    text = "name: memo-test\nmodel: {name: pendulum}\nhorizon: {t_end: 1.0, dt: 0.1}\n"
    first = load.parse_yaml(text)
    first["model"]["name"] = "changed by the caller"
    first["extra"] = 1
    second = load.parse_yaml(text)
    assert second == {"name": "memo-test", "model": {"name": "pendulum"},
                      "horizon": {"t_end": 1.0, "dt": 0.1}}
    second["horizon"]["dt"] = 5.0
    assert load.parse_yaml(text)["horizon"]["dt"] == 0.1


def test_the_memo_is_bounded_and_skips_large_texts(monkeypatch):
    monkeypatch.setattr(load, "_PARSED", {})
    monkeypatch.setattr(load, "PARSE_MEMO_ENTRIES", 3)
    for k in range(10):
        load.parse_yaml(f"name: spec-{k}\n")
    assert len(load._PARSED) == 3
    assert list(load._PARSED) == [f"name: spec-{k}\n" for k in (7, 8, 9)]
    big = "name: big\nnote: " + "x" * (load.PARSE_MEMO_TEXT + 1) + "\n"
    assert load.parse_yaml(big)["name"] == "big"
    assert big not in load._PARSED


def test_a_malformed_text_is_an_error_every_time():
    for _ in range(2):
        with pytest.raises(SpecError, match="malformed YAML"):
            load.parse_yaml("name: [unclosed\n")

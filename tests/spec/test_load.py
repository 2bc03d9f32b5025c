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


DEEP = [  # nested far past MAX_EVENT_DEPTH: 1000 levels of flow sequences, of flow
    "deep: " + "[" * 1000 + "1" + "]" * 1000 + "\n",  # mappings, of block sequences,
    "deep: " + "[" * 1000 + "\n",  # and an unclosed one
    "deep: " + "{a: " * 1000 + "1" + "}" * 1000 + "\n",
    "deep:\n" + "\n".join("  " * i + "-" for i in range(200)) + " 1\n",
]


@pytest.mark.skipif(not getattr(__import__("yaml"), "__with_libyaml__", False),
                    reason="PyYAML without libyaml: the event stream is read in Python")
@pytest.mark.parametrize("text", DEEP, ids=["flow-seq", "flow-seq-open", "flow-map", "block"])
def test_deep_nesting_is_refused_from_the_event_stream_before_composing(text, monkeypatch):
    """The pure-Python scanner is quadratic in flow depth ([[[... 1000 levels took 0.9 s):
    such a text is refused from libyaml's events, the loader never runs."""
    def no_loading(*args, **kwargs):
        raise AssertionError("the document was composed")

    monkeypatch.setattr(load.yaml, "load", no_loading)
    with pytest.raises(SpecError, match=r"nesting too deep \(more than 12 levels\)"):
        load.parse_yaml(text)


@pytest.mark.parametrize("text", DEEP, ids=["flow-seq", "flow-seq-open", "flow-map", "block"])
def test_deep_nesting_is_refused_without_libyaml_too(text, monkeypatch):
    monkeypatch.delattr(load.yaml, "CSafeLoader", raising=False)
    with pytest.raises(SpecError, match="nesting too deep"):
        load.parse_yaml(text)


def test_nesting_just_past_the_limit_names_its_path():
    """13 to MAX_EVENT_DEPTH levels: the plain-data check refuses them, naming the field."""
    text = "name: x\nsweep: {deep: " + "[" * 20 + "1" + "]" * 20 + "}\n"
    with pytest.raises(SpecError, match="nesting too deep") as err:
        load.parse_yaml(text)
    assert err.value.path.startswith("sweep.deep[0]")
    assert load.MAX_EVENT_DEPTH > load.MAX_DEPTH + 20


def test_valid_specs_parse_as_before_the_event_check():
    """The event check reads, never changes: every shipped spec parses to what the
    loader alone gives."""
    from pathlib import Path

    import yaml

    for path in sorted((Path(__file__).resolve().parents[2] / "experiments").rglob("*.yaml")):
        text = path.read_text()
        assert load._parse_yaml(text) == yaml.load(text, Loader=load._SafeLoader), path

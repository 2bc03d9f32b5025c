"""The YAML reader of specs (pipeline/spec/load.py): the per-process memo of parsed texts
gives every caller its own copy and stays bounded."""

from __future__ import annotations

import re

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
    _pure_python_parser(monkeypatch)
    with pytest.raises(SpecError, match="nesting too deep"):
        load.parse_yaml(text)


def _pure_python_parser(monkeypatch) -> None:
    """The loader as it is on a PyYAML built without libyaml."""
    import yaml

    monkeypatch.setattr(load, "_PARSER", yaml.SafeLoader)
    monkeypatch.setattr(load, "_SafeLoader", load.spec_loader(yaml.SafeLoader))
    monkeypatch.setattr(load, "_PARSED", {})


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


def _shipped_texts() -> list[str]:
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    return [p.read_text() for folder in ("experiments", "pipeline/models/files")
            for p in sorted((root / folder).rglob("*.yaml"))]


def test_libyaml_and_the_pure_python_parser_read_every_shipped_spec_alike():
    """One parser per installation (libyaml when PyYAML has it): both give the same data,
    types included (YAML 1.2 floats, integers with underscores), for every shipped spec
    and, as further texts, the model files (which models/declared.py reads itself)."""
    import yaml

    if not getattr(yaml, "__with_libyaml__", False):
        pytest.skip("PyYAML without libyaml: only the pure-Python parser is here")
    assert load._PARSER is yaml.CSafeLoader
    pure = load.spec_loader(yaml.SafeLoader)
    texts = _shipped_texts()
    assert len(texts) > 90
    for text in texts:
        fast, slow = yaml.load(text, Loader=load._SafeLoader), yaml.load(text, Loader=pure)
        assert fast == slow
        assert repr(fast) == repr(slow)  # 1 and 1.0, True and 1 are equal but not alike


REFUSED = {  # refused by either parser, each for the same reason
    "tab": ("name: x\n\tmodel: y\n", "malformed YAML at line 2"),
    "unclosed": ("name: [x\n", "malformed YAML"),
    "twice": ("name: x\nname: y\n", "key given twice (lines 1 and 2)"),
    "control": ("name: x\x07\n", "malformed YAML"),
    "aliases": ("a: &a [1]\nb: [" + ", ".join(["*a"] * 101) + "]\n",
                "more than 100 YAML aliases"),
    "tag": ("name: !!python/object:os.system x\n", "malformed YAML"),
}


@pytest.mark.parametrize("parser", ["installed", "pure-python"])
@pytest.mark.parametrize("case", sorted(REFUSED))
def test_both_parsers_refuse_the_same_texts_with_the_same_reason(case, parser, monkeypatch):
    if parser == "pure-python":
        _pure_python_parser(monkeypatch)
    text, reason = REFUSED[case]
    with pytest.raises(SpecError, match=re.escape(reason)):
        load.parse_yaml(text)


def test_aliases_are_counted_before_composing_in_files_and_values(monkeypatch):
    """More than MAX_ALIASES aliases is refused from the event stream, before the loader
    runs: in a spec text and in an override or sweep value."""
    def no_loading(*args, **kwargs):
        raise AssertionError("the document was composed")

    text = "[&a [1], " + ", ".join(["*a"] * (load.MAX_ALIASES + 1)) + "]"
    monkeypatch.setattr(load.yaml, "load", no_loading)
    with pytest.raises(SpecError, match="YAML aliases"):
        load.parse_yaml("a: " + text + "\n")
    with pytest.raises(SpecError, match="YAML aliases"):
        load.load_value(text)


def test_a_value_that_is_not_utf8_is_not_yaml():
    """A command-line byte that is not UTF-8 arrives as a lone surrogate: the value is not
    YAML (an override then keeps the text itself, which the plain-data check refuses by
    its path), never an encoder's traceback."""
    import yaml

    with pytest.raises(yaml.YAMLError):
        load.load_value("caf\udce9")

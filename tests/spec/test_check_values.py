"""The plain-data check of every spec (pipeline/spec/load.py ``check_values``): a mapping
or list met again (a YAML alias) is not walked again, with the same verdict, first error
(field and message) and node budget as the walk of every node after alias expansion,
on random nested data with shared and cyclic parts, good and hostile; an alias bomb is
refused after its distinct nodes."""

from __future__ import annotations

import datetime
import math
import random

import pytest

import dde.spec.load as load
from dde.errors import SpecError
from dde.spec.load import MAX_DEPTH, MAX_KEY, MAX_NODES, check_values


class _Forgetful(dict):
    """A memo of passed containers that keeps nothing: every node is walked."""

    def __setitem__(self, key, value) -> None:
        pass


def reference(obj, budget: list[int] | None = None) -> None:
    """The check walking every node after alias expansion: the same per-node rules with
    nothing remembered (what check_values did before it remembered containers)."""
    load._check_node(obj, "", 0, [MAX_NODES] if budget is None else budget, _Forgetful())


GOOD_LEAVES = [0, -3, 10**300, 1.5, 1e308, True, None, "", "wheel", "ü ß", 2**1023]
BAD_LEAVES = [math.nan, math.inf, 10**400, "nul\x00", "\ud835", b"bytes", {1, 2},
              datetime.date(2026, 12, 25), (1, 2)]
KEYS = ["a", "b", "", "k.x", "ü", "x" * MAX_KEY]
BAD_KEYS = [1, None, ("t",), "x" * (MAX_KEY + 1), "n\x00ul"]


class _Gen:
    """Random nested data whose mappings and lists are often shared (aliases), at any
    depth, sometimes with a cycle back to an enclosing container."""

    def __init__(self, rng: random.Random, bad: float):
        self.rng, self.bad, self.made, self.open = rng, bad, [], []

    def value(self, depth: int):
        rng = self.rng
        if self.made and rng.random() < 0.3:
            return rng.choice(self.made)  # an alias of a finished container
        if self.open and rng.random() < 0.01:
            return rng.choice(self.open)  # a cycle
        roll = rng.random()
        if depth < MAX_DEPTH + 2 and roll < 0.6:
            out: dict | list = {} if roll < 0.3 else []
            self.open.append(out)
            for _ in range(rng.randrange(5)):
                v = self.value(depth + 1)
                if isinstance(out, dict):
                    key = rng.choice(BAD_KEYS) if rng.random() < self.bad / 3 else \
                        rng.choice(KEYS)
                    out[key] = v
                else:
                    out.append(v)
            self.open.pop()
            self.made.append(out)
            return out
        return rng.choice(BAD_LEAVES) if rng.random() < self.bad else rng.choice(GOOD_LEAVES)


def _verdict(check, obj, budget: int | None):
    try:
        check(obj, budget=None if budget is None else [budget])
    except SpecError as exc:
        return exc.path, str(exc)
    return None


@pytest.mark.parametrize("seed", range(3))
def test_shared_parts_get_the_verdict_of_the_full_walk(seed):
    rng = random.Random(seed)
    verdicts = {"ok": 0, "error": 0, "budget": 0, "nesting": 0}
    for _ in range(2000):
        obj = _Gen(rng, bad=rng.choice([0.0, 0.0, 0.02, 0.2])).value(0)
        budget = rng.choice([None, None, rng.randrange(1, 300), rng.randrange(1, 30)])
        want = _verdict(reference, obj, budget)
        assert _verdict(check_values, obj, budget) == want, budget
        verdicts["ok" if want is None else "error"] += 1
        verdicts["budget"] += want is not None and "expands" in want[1]
        verdicts["nesting"] += want is not None and "nesting" in want[1]
    assert min(verdicts.values()) > 40, verdicts  # each kind of verdict met often


def test_an_alias_bomb_is_refused_after_its_distinct_nodes(monkeypatch):
    level = list(range(9))
    for _ in range(8):  # 9 ** 9 leaves after expansion, 81 distinct nodes
        level = [level] * 9
    visits = []
    real = load._check_node

    def counting(obj, *args):
        visits.append(1)
        return real(obj, *args)

    monkeypatch.setattr(load, "_check_node", counting)
    with pytest.raises(SpecError, match=f"more than {MAX_NODES} nodes"):
        check_values({"bomb": level})
    assert len(visits) < 200


def test_an_alias_deeper_than_where_it_passed_is_refused_at_its_own_path():
    leaf = {"x": [[1]]}  # three levels
    shallow = {"a": leaf}
    deep = shallow
    for _ in range(MAX_DEPTH - 3):
        deep = {"d": deep}
    spec = {"first": leaf, "then": deep}
    with pytest.raises(SpecError, match="nesting too deep") as exc:
        check_values(spec)
    assert exc.value.path == "then" + ".d" * (MAX_DEPTH - 3) + ".a.x[0]"  # depth 13
    assert _verdict(reference, spec, None) == (exc.value.path, str(exc.value))

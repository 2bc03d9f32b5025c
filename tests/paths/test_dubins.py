"""Tests for dde.paths.dubins (thesis Fig. 3.3 and 5.1.2, Dubins path following)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from dde.paths import WORDS, DubinsPath, PathSamples, all_words, dubins_path, wrap_angle

TOL = 1e-9
TURN = {"L": 1.0, "S": 0.0, "R": -1.0}


# --------------------------------------------------------------------------- helpers


def random_cases(n: int, seed: int, spread: float = 10.0) -> list[tuple]:
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n):
        start = (*rng.uniform(-spread, spread, 2), rng.uniform(-np.pi, np.pi))
        goal = (*rng.uniform(-spread, spread, 2), rng.uniform(-np.pi, np.pi))
        rho = float(rng.uniform(0.1, 5.0))
        cases.append((start, goal, rho))
    return cases


# Close-range pairs (distance below 4 rho) so that CCC words are feasible too.
def close_cases(n: int, seed: int) -> list[tuple]:
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n):
        rho = float(rng.uniform(0.2, 3.0))
        start = (*rng.uniform(-5, 5, 2), rng.uniform(-np.pi, np.pi))
        r = rng.uniform(0.0, 3.0 * rho)
        phi = rng.uniform(-np.pi, np.pi)
        goal = (start[0] + r * np.cos(phi), start[1] + r * np.sin(phi), rng.uniform(-np.pi, np.pi))
        cases.append((start, goal, rho))
    return cases


CASES = random_cases(150, seed=1) + close_cases(150, seed=2)


def pose_error(a, b) -> float:
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return max(float(np.max(np.abs(a[:2] - b[:2]))), abs(float(wrap_angle(a[2] - b[2]))))


def exact_step(x, y, h, k, ds):
    """Exact integration of x' = cos h, y' = sin h, h' = k over ds (k constant)."""
    if k == 0.0:
        return x + ds * math.cos(h), y + ds * math.sin(h), h
    h1 = h + k * ds
    return x + (math.sin(h1) - math.sin(h)) / k, y - (math.cos(h1) - math.cos(h)) / k, h1


def integrate_samples(samples: PathSamples, start) -> tuple[float, float, float]:
    """Integrate the sampled curvature from ``start``; checks each sample on the way."""
    x, y, h = (float(v) for v in start)
    for i in range(len(samples) - 1):
        ds = samples.s[i + 1] - samples.s[i]
        x, y, h = exact_step(x, y, h, float(samples.curvature[i]), float(ds))
        got = (samples.x[i + 1], samples.y[i + 1], samples.heading[i + 1])
        assert pose_error((x, y, h), got) < TOL, f"sample {i + 1} drifts from integral"
    return x, y, h


def advance(pose, letter, length, rho):
    x, y, h = pose
    return exact_step(x, y, h, TURN[letter] / rho, length)


def circle_center(pose, turn, rho):
    x, y, h = pose
    return np.array([x - turn * rho * math.sin(h), y + turn * rho * math.cos(h)])


def brute_force_lengths(start, goal, rho, n_grid: int = 1500) -> dict[str, list[float]]:
    """Independent world-frame solver: all path lengths of every word.

    The first arc angle ``t`` is scanned on a grid; for CSC words the straight
    after it must be tangent to the goal circle, for CCC words the middle circle
    must touch the goal circle. Roots are refined with Brent's method. CCC words
    return both branches of the middle circle, so this also checks that the
    closed forms keep the only branch that can be optimal.
    """
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    out: dict[str, list[float]] = {}
    grid = np.linspace(0.0, 2 * np.pi, n_grid)
    for word in WORDS:
        s1, s3 = TURN[word[0]], TURN[word[2]]
        cg = circle_center(goal, s3, rho)

        def p2(t, letter=word[0]):
            return advance(start, letter, rho * t, rho)

        if word[1] == "S":

            def f(t, s3=s3, cg=cg, p2=p2):
                x, y, h = p2(t)
                u = np.array([math.cos(h), math.sin(h)])
                w = cg - np.array([x, y])
                return u[0] * w[1] - u[1] * w[0] - s3 * rho

        else:

            def f(t, s1=s1, cg=cg, p2=p2):
                c1 = circle_center(p2(t), -s1, rho)
                return float(np.hypot(*(c1 - cg))) - 2 * rho

        vals = np.array([f(t) for t in grid])
        roots = [
            brentq(f, grid[i], grid[i + 1], xtol=1e-14)
            for i in range(n_grid - 1)
            if vals[i] * vals[i + 1] < 0
        ]
        lengths = []
        for t in roots:
            x, y, h = p2(t)
            if word[1] == "S":
                u = np.array([math.cos(h), math.sin(h)])
                n_left = np.array([-math.sin(h), math.cos(h)])
                p3 = cg - s3 * rho * n_left
                p = float(np.dot(u, p3 - np.array([x, y])))
                if p < -1e-9:
                    continue  # tangent behind the vehicle
                q = (s3 * (goal[2] - h)) % (2 * np.pi)
                lengths.append(rho * (t + q) + p)
            else:
                c1 = circle_center((x, y, h), -s1, rho)
                mid = 0.5 * (c1 + cg)
                rvec = s1 * (mid - c1)
                h3 = math.atan2(rvec[1], rvec[0]) - np.pi / 2
                p = (-s1 * (h3 - h)) % (2 * np.pi)
                q = (s1 * (goal[2] - h3)) % (2 * np.pi)
                lengths.append(rho * (t + p + q))
        out[word] = lengths
    return out


# ------------------------------------------------------------------------ endpoints


@pytest.mark.parametrize("start,goal,rho", CASES)
def test_pose_at_length_reaches_goal_for_every_word(start, goal, rho):
    for word, path in all_words(start, goal, rho).items():
        if path is None:
            continue
        assert path.word == word
        assert pose_error(path.pose_at(path.length), goal) < TOL, word
        assert pose_error(path.segment_end_poses()[2], goal) < TOL, word
        assert pose_error(path.pose_at(0.0), start) < TOL, word


@pytest.mark.parametrize("start,goal,rho", CASES[::5])
def test_integrated_samples_reach_goal(start, goal, rho):
    path = dubins_path(start, goal, rho)
    samples = path.sample(ds=rho / 7.0)
    assert pose_error(integrate_samples(samples, start), goal) < TOL
    assert pose_error(samples.poses[-1], goal) < TOL
    assert pose_error(samples.poses[0], start) < TOL


def test_segment_end_poses_match_segment_boundaries():
    path = dubins_path((1.0, -2.0, 0.4), (6.0, 3.0, -2.0), 1.3)
    p2, p3, p4 = path.segment_end_poses()
    l0, l1, l2 = path.segment_lengths
    assert pose_error(p2, path.pose_at(l0)) < TOL
    assert pose_error(p3, path.pose_at(l0 + l1)) < TOL
    assert pose_error(p4, path.pose_at(l0 + l1 + l2)) < TOL
    # P2 -> P3 is a straight for this CSC word: P3 lies along P2's heading.
    assert path.word[1] == "S"
    assert abs(float(wrap_angle(p2[2] - p3[2]))) < TOL
    assert np.hypot(p3[0] - p2[0], p3[1] - p2[1]) == pytest.approx(l1, abs=TOL)


# ---------------------------------------------------------------------- optimality


@pytest.mark.parametrize("start,goal,rho", CASES)
def test_shortest_is_not_longer_than_any_feasible_word(start, goal, rho):
    best = dubins_path(start, goal, rho)
    feasible = {w: p for w, p in all_words(start, goal, rho).items() if p is not None}
    assert {"LSL", "RSR"} <= feasible.keys()
    for path in feasible.values():
        assert best.length <= path.length + 1e-11 * (1 + path.length)
    assert best.length == pytest.approx(min(p.length for p in feasible.values()), abs=1e-10)


@pytest.mark.parametrize("start,goal,rho", CASES[::6])
def test_against_independent_brute_force_solver(start, goal, rho):
    brute = brute_force_lengths(start, goal, rho)
    words = all_words(start, goal, rho)
    for word in ("LSL", "LSR", "RSL", "RSR"):
        # A CSC word has at most one forward solution.
        assert len(brute[word]) <= 1, (word, brute[word])
        if words[word] is None:
            assert brute[word] == [], word
        else:
            assert brute[word] and words[word].length == pytest.approx(brute[word][0], abs=1e-7)
    for word in ("LRL", "RLR"):
        if words[word] is not None:
            assert any(abs(words[word].length - b) < 1e-7 for b in brute[word]), word
    # No solution of any word (both CCC branches included) beats the chosen path.
    all_brute = [b for lengths in brute.values() for b in lengths]
    assert dubins_path(start, goal, rho).length == pytest.approx(min(all_brute), abs=1e-7)


# ------------------------------------------------------------------ analytic lengths


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.9, np.pi])
def test_straight_along_heading(heading):
    start = (1.0, 2.0, heading)
    goal = (1.0 + 7.0 * np.cos(heading), 2.0 + 7.0 * np.sin(heading), heading)
    path = dubins_path(start, goal, 1.5)
    assert path.length == pytest.approx(7.0, abs=TOL)
    assert path.segment_types[1] == "S"
    assert path.segment_lengths == pytest.approx((0.0, 7.0, 0.0), abs=TOL)
    assert path.word == "LSL"  # all CSC words tie; the first in WORDS is kept
    samples = path.sample(0.5)
    assert np.all(samples.curvature == 0.0)


@pytest.mark.parametrize("rho", [0.5, 1.0, 3.0])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_half_circle_u_turn(rho, side):
    start = (0.0, 0.0, 0.0)
    goal = (0.0, side * 2.0 * rho, np.pi)
    path = dubins_path(start, goal, rho)
    assert path.length == pytest.approx(np.pi * rho, abs=TOL)
    expected = "L" if side > 0 else "R"
    for letter, length in zip(path.segment_types, path.segment_lengths, strict=True):
        if length > TOL:
            assert letter == expected
    word = "LSL" if side > 0 else "RSR"
    assert all_words(start, goal, rho)[word].length == pytest.approx(np.pi * rho, abs=TOL)


def test_lsl_closed_form():
    # rho = 2, start (0, 0, 0), goal (8, 10, pi/2): start circle centre (0, 2), goal
    # circle centre (6, 10); the straight is their centre line of length 10 at angle
    # phi = atan2(8, 6), so LSL = (rho phi, 10, rho (pi/2 - phi)) with length 10 + pi.
    rho = 2.0
    phi = math.atan2(8.0, 6.0)
    path = all_words((0.0, 0.0, 0.0), (8.0, 10.0, np.pi / 2), rho)["LSL"]
    assert path.segment_lengths == pytest.approx((rho * phi, 10.0, rho * (np.pi / 2 - phi)))
    assert path.length == pytest.approx(10.0 + np.pi, abs=1e-12)
    forced = dubins_path((0.0, 0.0, 0.0), (8.0, 10.0, np.pi / 2), rho, word="LSL")
    assert forced.segment_lengths == path.segment_lengths


def test_lsr_closed_form():
    # rho = 1, start (0, 0, 0), goal (4, 2, 0): start circle centre (0, 1), goal
    # (right) circle centre (4, 1), 4 apart. Inner tangent p = sqrt(4^2 - 2^2) =
    # sqrt(12); its heading is atan2(2, sqrt(12)) = pi/6, so t = q = pi/6.
    bend = all_words((0.0, 0.0, 0.0), (4.0, 2.0, 0.0), 1.0)["LSR"]
    assert bend.segment_lengths == pytest.approx((np.pi / 6, math.sqrt(12.0), np.pi / 6))
    # Goal straight ahead: LSR degenerates to the straight (0, 4, 0).
    ahead = all_words((0.0, 0.0, 0.0), (4.0, 0.0, 0.0), 1.0)["LSR"]
    assert ahead.segment_lengths == pytest.approx((0.0, 4.0, 0.0), abs=1e-12)


def test_mirror_symmetry_swaps_left_and_right():
    swap = str.maketrans("LR", "RL")
    for start, goal, rho in CASES[::10]:
        mstart = (start[0], -start[1], -start[2])
        mgoal = (goal[0], -goal[1], -goal[2])
        words = all_words(start, goal, rho)
        mirrored = all_words(mstart, mgoal, rho)
        for word, path in words.items():
            other = mirrored[word.translate(swap)]
            assert (path is None) == (other is None), word
            if path is not None:
                assert path.length == pytest.approx(other.length, abs=1e-9)


def test_rigid_motion_and_scale_invariance():
    start, goal, rho = (0.3, -1.0, 0.5), (2.0, 1.5, -2.5), 1.2
    base = all_words(start, goal, rho)
    c, s, dx, dy, ang, k = np.cos(1.1), np.sin(1.1), 5.0, -3.0, 1.1, 2.5

    def move(p):
        return (k * (c * p[0] - s * p[1]) + dx, k * (s * p[0] + c * p[1]) + dy, p[2] + ang)

    moved = all_words(move(start), move(goal), k * rho)
    for word, path in base.items():
        assert (path is None) == (moved[word] is None)
        if path is not None:
            assert moved[word].length == pytest.approx(k * path.length, abs=1e-9)


# -------------------------------------------------------------- continuity, curvature


@pytest.mark.parametrize("start,goal,rho", CASES[::7])
def test_heading_continuity_and_curvature(start, goal, rho):
    path = dubins_path(start, goal, rho)
    samples = path.sample(ds=rho / 20.0)
    s = samples.s
    assert s[0] == 0.0 and s[-1] == pytest.approx(path.length, abs=1e-12)
    assert np.all(np.diff(s) > 0)
    assert np.all(np.diff(samples.segment) >= 0)
    assert np.all(np.abs(samples.heading) <= np.pi) and np.all(samples.heading > -np.pi)
    heading = np.unwrap(samples.heading)
    assert np.all(np.abs(np.diff(heading)) <= np.diff(s) / rho + 1e-9)
    dh = np.diff(heading) / np.diff(s)
    assert dh == pytest.approx(samples.curvature[:-1], abs=1e-7)
    # Position moves by at most the arc length between samples (no jumps).
    step = np.hypot(np.diff(samples.x), np.diff(samples.y))
    assert np.all(step <= np.diff(s) + 1e-9)
    # |curvature| is 1/rho on arcs and 0 on the straight.
    for i, letter in enumerate(path.segment_types):
        k = samples.curvature[samples.segment == i]
        expected = TURN[letter] / rho
        assert np.all(k == expected)
    # Transition points are sample points.
    for b in np.cumsum(path.segment_lengths)[:2]:
        if 0 < b < path.length:
            assert np.min(np.abs(s - b)) < 1e-12


def test_sample_without_transitions_is_regular():
    path = dubins_path((0.0, 0.0, 0.0), (5.0, 5.0, 2.0), 1.0)
    samples = path.sample(0.25, include_transitions=False)
    assert np.diff(samples.s)[:-1] == pytest.approx(0.25)
    assert samples.s[-1] == pytest.approx(path.length)


# ---------------------------------------------------------------------- degenerate


@pytest.mark.parametrize("rho", [0.1, 1.0, 10.0])
def test_same_pose_gives_zero_length(rho):
    pose = (3.0, -4.0, 1.2)
    path = dubins_path(pose, pose, rho)
    assert path.length == 0.0
    assert path.segment_lengths == (0.0, 0.0, 0.0)
    samples = path.sample(0.1)
    assert len(samples) == 1
    assert pose_error(samples.poses[0], pose) < TOL
    assert pose_error(path.pose_at(0.0), pose) < TOL
    timed = path.sample_time([0.0, 1.0, 2.0], speed=1.0)
    assert np.all(timed.s == 0.0)


def test_same_pose_with_heading_alias():
    path = dubins_path((0.0, 0.0, np.pi), (0.0, 0.0, -np.pi), 1.0)
    assert path.length == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("offset", [1e-12, 1e-9, 1e-6])
@pytest.mark.parametrize("dheading", [0.0, 1e-10, -1e-7])
def test_very_close_poses(offset, dheading):
    start = (1.0, 1.0, 0.3)
    goal = (1.0 + offset * np.cos(0.3), 1.0 + offset * np.sin(0.3), 0.3 + dheading)
    for word, path in all_words(start, goal, 1.0).items():
        if path is not None:
            assert pose_error(path.pose_at(path.length), goal) < TOL, word
    best = dubins_path(start, goal, 1.0)
    if abs(dheading) * 1.0 < offset:
        # A short path exists (the heading change fits within the offset): no loop.
        assert best.length < 2 * offset
    else:
        assert best.length <= 2 * np.pi + 2 * offset
    assert pose_error(best.sample(0.01).poses[-1], goal) < TOL


def test_goal_just_behind_start_is_reachable():
    start = (0.0, 0.0, 0.0)
    goal = (-1e-3, 0.0, 0.0)
    path = dubins_path(start, goal, 1.0)
    assert pose_error(path.pose_at(path.length), goal) < TOL
    assert path.length > 2 * np.pi  # must loop around


def test_poses_closer_than_turning_radius_use_ccc():
    # Goal close by and facing back towards the start: CSC words are long, CCC wins.
    start, goal, rho = (0.0, 0.0, 0.0), (0.5, 0.0, np.pi), 1.0
    words = all_words(start, goal, rho)
    assert words["LRL"] is not None and words["RLR"] is not None
    assert words["LSR"] is None and words["RSL"] is None
    path = dubins_path(start, goal, rho)
    assert path.word in ("LRL", "RLR")
    assert path.segment_lengths[1] > np.pi * rho  # middle arc of an optimal CCC
    assert pose_error(path.pose_at(path.length), goal) < TOL
    with pytest.raises(ValueError, match="infeasible"):
        dubins_path(start, goal, rho, word="LSR")


def test_ccc_infeasible_when_far():
    words = all_words((0.0, 0.0, 0.0), (20.0, 0.0, 0.0), 1.0)
    assert words["LRL"] is None and words["RLR"] is None
    with pytest.raises(ValueError, match=r"'RLR' is infeasible"):
        dubins_path((0.0, 0.0, 0.0), (20.0, 0.0, 0.0), 1.0, word="RLR")


def test_ccc_at_feasibility_limit():
    # Outer circles exactly 4 rho apart: middle arc is a half circle.
    rho = 1.0
    start, goal = (0.0, 0.0, 0.0), (0.0, 4.0, 0.0)
    path = all_words(start, goal, rho)["RLR"]
    assert path is not None
    assert path.segment_lengths[1] == pytest.approx(np.pi * rho, abs=1e-6)
    assert pose_error(path.pose_at(path.length), goal) < 1e-6


@pytest.mark.parametrize("rho", [0.5, 2.0])
def test_u_turn_then_straight(rho):
    # Left half circle to (0, 2 rho, pi), then 5 m straight: LSL = (pi rho, 5, 0).
    start, goal = (0.0, 0.0, 0.0), (-5.0, 2.0 * rho, np.pi)
    lsl = all_words(start, goal, rho)["LSL"]
    assert lsl.segment_lengths == pytest.approx((np.pi * rho, 5.0, 0.0), abs=1e-12)
    best = dubins_path(start, goal, rho)
    assert best.length == pytest.approx(np.pi * rho + 5.0, abs=1e-12)
    assert pose_error(best.pose_at(best.length), goal) < TOL


# -------------------------------------------------------------------- forced words


@pytest.mark.parametrize("word", WORDS)
def test_forced_word_matches_all_words(word):
    start, goal, rho = (0.0, 0.0, 0.2), (1.5, 1.0, 2.0), 1.0
    expected = all_words(start, goal, rho)[word]
    if expected is None:
        with pytest.raises(ValueError, match="infeasible"):
            dubins_path(start, goal, rho, word=word)
    else:
        forced = dubins_path(start, goal, rho, word=word)
        assert forced == expected
        assert dubins_path(start, goal, rho, word=word.lower()) == expected


def test_unknown_word_lists_valid_words():
    with pytest.raises(ValueError) as info:
        dubins_path((0, 0, 0), (1, 1, 0), 1.0, word="LSX")
    for word in WORDS:
        assert word in str(info.value)
    with pytest.raises(ValueError, match="valid words"):
        dubins_path((0, 0, 0), (1, 1, 0), 1.0, word=3)  # type: ignore[arg-type]


# ------------------------------------------------------------------ invalid input


@pytest.mark.parametrize("rho", [0.0, -1.0, float("nan"), float("inf"), "abc", None])
def test_invalid_rho(rho):
    with pytest.raises(ValueError, match="rho"):
        dubins_path((0, 0, 0), (1, 0, 0), rho)
    with pytest.raises(ValueError, match="rho"):
        all_words((0, 0, 0), (1, 0, 0), rho)


@pytest.mark.parametrize(
    "bad", [(0.0, float("nan"), 0.0), (0.0, 0.0, float("inf")), (1.0, 2.0), "xyz", None]
)
def test_invalid_poses(bad):
    with pytest.raises(ValueError, match="start"):
        dubins_path(bad, (1, 0, 0), 1.0)
    with pytest.raises(ValueError, match="goal"):
        dubins_path((0, 0, 0), bad, 1.0)


def test_invalid_sampling_arguments():
    path = dubins_path((0, 0, 0), (3, 1, 1), 1.0)
    for bad in (0.0, -0.1, float("nan")):
        with pytest.raises(ValueError, match="ds"):
            path.sample(bad)
        with pytest.raises(ValueError, match="speed"):
            path.sample_time([0.0], bad)
        with pytest.raises(ValueError, match="speed"):
            path.segment_durations(bad)
    with pytest.raises(ValueError, match="s must"):
        path.pose_at(path.length + 1.0)
    with pytest.raises(ValueError, match="s must"):
        path.pose_at(-0.5)
    with pytest.raises(ValueError, match="t must"):
        path.sample_time([0.0, float("nan")], 1.0)


def test_path_is_frozen_and_validated():
    path = dubins_path((0, 0, 0), (3, 1, 1), 1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        path.rho = 2.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="segment_lengths"):
        DubinsPath((0, 0, 0), (1, 0, 0), 1.0, "LSL", (0.0, -1.0, 0.0))
    with pytest.raises(ValueError, match="valid words"):
        DubinsPath((0, 0, 0), (1, 0, 0), 1.0, "SSS", (0.0, 1.0, 0.0))


def test_headings_are_wrapped():
    a = dubins_path((0, 0, 0.3 + 4 * np.pi), (4, 2, -7.0), 1.0)
    b = dubins_path((0, 0, 0.3), (4, 2, -7.0 + 2 * np.pi), 1.0)
    assert a.start[2] == pytest.approx(0.3) and -np.pi < a.goal[2] <= np.pi
    assert a.word == b.word and a.length == pytest.approx(b.length, abs=1e-12)
    assert wrap_angle(np.pi) == pytest.approx(np.pi)
    assert wrap_angle(-np.pi) == pytest.approx(np.pi)
    assert np.allclose(wrap_angle(np.array([3 * np.pi, -0.5])), [np.pi, -0.5])


# ------------------------------------------------------------------------ timing


@pytest.mark.parametrize("speed", [0.3, 1.0, 4.0])
def test_sample_time_covers_length_over_speed(speed):
    path = dubins_path((0.0, 0.0, 0.5), (6.0, -2.0, -1.0), 1.5)
    duration = path.length / speed
    t = np.linspace(0.0, duration, 200)
    timed = path.sample_time(t, speed)
    assert np.array_equal(timed.t, t)
    assert timed.s == pytest.approx(speed * t)
    assert timed.s[-1] == pytest.approx(path.length)
    assert pose_error(timed.poses[-1], path.goal) < TOL
    assert pose_error(timed.poses[0], path.start) < TOL
    assert path.segment_durations(speed).sum() == pytest.approx(duration)
    assert path.segment_durations(speed) == pytest.approx(np.array(path.segment_lengths) / speed)
    # Clamped at both ends.
    late = path.sample_time([-1.0, duration + 5.0], speed)
    assert late.s[0] == 0.0 and late.s[1] == pytest.approx(path.length)
    assert pose_error(late.poses[1], path.goal) < TOL
    # Positions match arc-length sampling at the same s.
    for ti in t[::37]:
        assert pose_error(path.sample_time(ti, speed).poses[0], path.pose_at(speed * ti)) < TOL

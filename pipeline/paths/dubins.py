"""Dubins shortest paths for a forward-only vehicle with bounded curvature.

A Dubins path joins two poses ``(x, y, heading)`` with three segments, each a
left arc (``L``), right arc (``R``) or straight (``S``) of turning radius ``rho``.
The shortest path is one of the six words ``LSL, LSR, RSL, RSR, RLR, LRL``
(Dubins 1957). Each word is solved in closed form in normalized coordinates
(Shkel & Lumelsky 2001; LaValle, *Planning Algorithms* §15.3.1): the start is
moved to the origin, the line to the goal is rotated onto the x-axis and
lengths are divided by ``rho``, so that a problem is described by

* ``d = |goal - start| / rho``,
* ``alpha = heading_start - theta`` and ``beta = heading_goal - theta`` (mod 2π),

with ``theta`` the direction of the line from start to goal. A word gives the
three normalized segment parameters ``(t, p, q)``; the arc lengths are
``rho * (t, p, q)``. Path geometry and the transition points ``P2, P3, P4``
follow thesis Fig. 3.3 and 5.1.2 (Dubins path following).

Headings returned by this module are wrapped to ``(-pi, pi]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "WORDS",
    "DubinsPath",
    "PathSamples",
    "all_words",
    "dubins_path",
    "wrap_angle",
]

#: The six candidate words, in the order used to break exact ties.
WORDS: tuple[str, ...] = ("LSL", "LSR", "RSL", "RSR", "RLR", "LRL")

_TWO_PI = 2.0 * math.pi
# An angle within this of 0 (mod 2π) is treated as a rounding artefact of 0; the
# resulting endpoint error is at most about _ANGLE_SNAP * path length.
_ANGLE_SNAP = 1e-12
# Normalized straight lengths below this mean the two circles coincide.
_COINCIDENT = 1e-12
# Slack on the feasibility tests (normalized units) before a word is rejected; it
# grows with d because the circle centres carry rounding errors of order eps * d.
_FEASIBILITY_SLACK = 1e-12
_EPS = float(np.finfo(float).eps)
# A first or last arc within this of a full turn is retried as an empty arc (see
# _refine); the retry is kept only if it still reaches the goal to _RESIDUAL.
_LOOP_RETRY = 1e-6
_RESIDUAL = 1e-12
# Relative tolerance under which two word lengths count as a tie.
_TIE = 1e-12
# Refuse to allocate absurd sample grids.
_MAX_SAMPLES = 10_000_000

_TURN = {"L": 1.0, "S": 0.0, "R": -1.0}


# --------------------------------------------------------------------------- helpers


def wrap_angle(angle: ArrayLike) -> np.ndarray | float:
    """Wrap an angle (or array of angles) to ``(-pi, pi]``.

    Parameters
    ----------
    angle
        Angle(s) in radians.

    Returns
    -------
    float or numpy.ndarray
        The wrapped angle(s); a float for scalar input.
    """
    a = np.asarray(angle, dtype=float)
    # Angles already in range are returned unchanged (no rounding).
    wrapped = np.where((a > -math.pi) & (a <= math.pi), a, math.pi - np.mod(math.pi - a, _TWO_PI))
    if wrapped.ndim == 0:
        return float(wrapped)
    return wrapped


def _mod2pi(angle: float) -> float:
    """Reduce to ``[0, 2pi)``, snapping rounding noise around 0 (and just below 2π) to 0."""
    r = angle % _TWO_PI
    if r <= _ANGLE_SNAP or r >= _TWO_PI - _ANGLE_SNAP:
        return 0.0
    return r


def _as_pose(value: ArrayLike, name: str) -> tuple[float, float, float]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a pose (x, y, heading) of 3 numbers") from exc
    if arr.shape != (3,):
        raise ValueError(
            f"{name} must be a pose (x, y, heading) of 3 numbers, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {tuple(arr.tolist())}")
    return (float(arr[0]), float(arr[1]), float(wrap_angle(arr[2])))


def _as_positive(value: float, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}") from exc
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return v


def _check_word(word: str) -> str:
    if not isinstance(word, str) or word.upper() not in WORDS:
        raise ValueError(f"unknown Dubins word {word!r}; valid words: {', '.join(WORDS)}")
    return word.upper()


def _advance(
    x: float | np.ndarray,
    y: float | np.ndarray,
    h: float | np.ndarray,
    turn: float,
    length: float | np.ndarray,
    rho: float,
) -> tuple:
    """Move along a segment of signed turn ``turn`` (+1 L, -1 R, 0 S) by ``length``.

    Uses the chord form ``2 rho sin(u / 2 rho)`` along the mid-chord heading, which
    is exact for arcs, reduces to ``u`` for straights and is well conditioned for
    short arcs. The returned heading is not wrapped.
    """
    if turn == 0.0:
        return x + length * np.cos(h), y + length * np.sin(h), h + 0.0 * length
    dphi = turn * length / rho
    chord = 2.0 * rho * np.sin(length / (2.0 * rho))
    mid = h + 0.5 * dphi
    return x + chord * np.cos(mid), y + chord * np.sin(mid), h + dphi


# ------------------------------------------------------------ normalized closed forms


def _normalize(
    start: tuple[float, float, float], goal: tuple[float, float, float], rho: float
) -> tuple[float, float, float]:
    """Return ``(d, alpha, beta)`` of Shkel & Lumelsky for the pose pair."""
    dx = goal[0] - start[0]
    dy = goal[1] - start[1]
    d = math.hypot(dx, dy) / rho
    theta = math.atan2(dy, dx) if d > 0.0 else 0.0
    return d, (start[2] - theta) % _TWO_PI, (goal[2] - theta) % _TWO_PI


def _csc_same(
    d: float, a: float, b: float, turn: float
) -> tuple[float, float, float]:
    """LSL (``turn=+1``) or RSR (``turn=-1``).

    With unit radius the start circle centre is ``turn * (-sin a, cos a)`` and the
    goal circle centre ``(d, 0) + turn * (-sin b, cos b)``. The straight is their
    outer tangent: parallel to the centre line and as long as it, i.e.
    ``p^2 = 2 + d^2 - 2 cos(a - b) + 2 turn d (sin a - sin b)``.
    """
    sa, ca, sb, cb = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
    vx = d + turn * (sa - sb)
    vy = turn * (cb - ca)
    p = math.hypot(vx, vy)
    # (Nearly) coincident circles: the straight has no reliable direction; run it
    # along the start heading so that the first arc is empty.
    h = a if p < _COINCIDENT else math.atan2(vy, vx)
    t = _mod2pi(turn * (h - a))
    q = _mod2pi(turn * (b - h))
    return t, p, q


def _csc_cross(
    d: float, a: float, b: float, turn: float
) -> tuple[float, float, float] | None:
    """LSR (``turn=+1``) or RSL (``turn=-1``); ``None`` if the circles overlap.

    The straight is the inner tangent of the start circle (turning ``turn``) and
    the goal circle (turning ``-turn``):
    ``p^2 = -2 + d^2 + 2 cos(a - b) + 2 turn d (sin a + sin b)``, feasible for
    ``p^2 >= 0``.
    """
    sa, ca, sb, cb = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
    vx = d + turn * (sa + sb)
    vy = -turn * (ca + cb)
    p_sq = vx * vx + vy * vy - 4.0
    if p_sq < -(_FEASIBILITY_SLACK + 64.0 * _EPS * (d + 2.0) ** 2):
        return None
    p = math.sqrt(max(p_sq, 0.0))
    h = math.atan2(vy, vx) + turn * math.atan2(2.0, p)
    t = _mod2pi(turn * (h - a))
    q = _mod2pi(turn * (h - b))
    return t, p, q


def _ccc(d: float, a: float, b: float, turn: float) -> tuple[float, float, float] | None:
    """LRL (``turn=+1``) or RLR (``turn=-1``); ``None`` if the circles are too far apart.

    With unit radius the outer circles (turning ``turn``) have centres ``D`` apart,
    ``D^2 = 2 + d^2 - 2 cos(a - b) + 2 turn d (sin a - sin b)``; the middle circle
    touches both, which needs ``D <= 4``. The middle arc is
    ``p = 2 pi - acos(1 - D^2 / 8)`` (the branch with ``p > pi``, the only one that
    can be optimal).
    """
    sa, ca, sb, cb = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
    vx = d + turn * (sa - sb)
    vy = turn * (cb - ca)
    # cos(gamma) = 1 - D^2 / 8, evaluated as gamma = 2 asin(D / 4), which stays
    # accurate when the outer circles nearly coincide (D -> 0).
    half_chord = math.hypot(vx, vy) / 4.0
    if half_chord > 1.0 + _FEASIBILITY_SLACK + 4.0 * _EPS * (d + 2.0):
        return None
    gamma = 2.0 * math.asin(min(1.0, half_chord))
    p = _TWO_PI - gamma
    phi = math.atan2(vy, vx)
    t = _mod2pi(turn * (phi - a) + 0.5 * p)
    q = _mod2pi(turn * (b - a) - t + p)
    return t, p, q


def _closed_form(
    word: str, d: float, a: float, b: float
) -> tuple[float, float, float] | None:
    if word == "LSL":
        return _csc_same(d, a, b, 1.0)
    if word == "RSR":
        return _csc_same(d, a, b, -1.0)
    if word == "LSR":
        return _csc_cross(d, a, b, 1.0)
    if word == "RSL":
        return _csc_cross(d, a, b, -1.0)
    if word == "LRL":
        return _ccc(d, a, b, 1.0)
    if word == "RLR":
        return _ccc(d, a, b, -1.0)
    raise ValueError(f"unknown Dubins word {word!r}; valid words: {', '.join(WORDS)}")


def _end_residual(
    word: str, d: float, a: float, b: float, params: tuple[float, float, float]
) -> float:
    """Normalized distance between the end of ``params`` and the goal ``(d, 0, beta)``."""
    x, y, h = 0.0, 0.0, a
    for letter, length in zip(word, params, strict=True):
        x, y, h = _advance(x, y, h, _TURN[letter], length, 1.0)
    return max(math.hypot(x - d, y), abs(math.pi - ((math.pi - (h - b)) % _TWO_PI)))


def _refine(
    word: str, d: float, a: float, b: float, params: tuple[float, float, float]
) -> tuple[float, float, float]:
    """Drop spurious full loops caused by ill-conditioning.

    When the circles of a word nearly coincide, the direction of the line joining
    them carries an angular error of order ``eps / p``; a first or last arc whose
    true value is ``+0`` can then come out as ``2 pi - tiny``. Such an arc is
    retried as empty, the heading change being absorbed by the other outer arc,
    and the retry is kept if it still reaches the goal to ``_RESIDUAL``.
    """
    t, p, q = params
    if t < _TWO_PI - _LOOP_RETRY and q < _TWO_PI - _LOOP_RETRY:
        return params
    s1, s2, s3 = (_TURN[c] for c in word)
    mid_turn = s2 * p  # heading change over the middle segment (0 for a straight)
    candidates = []
    if t >= _TWO_PI - _LOOP_RETRY:
        candidates.append((0.0, _mod2pi(s3 * (b - a - mid_turn))))
    if q >= _TWO_PI - _LOOP_RETRY:
        candidates.append((_mod2pi(s1 * (b - a - mid_turn)), 0.0))
    if len(candidates) == 2:
        candidates.append((0.0, 0.0))
    best, best_len = params, t + p + q
    for t_new, q_new in candidates:
        p_new = p
        if s2 == 0.0:
            # Re-fit the straight between the end of the first arc and the start of
            # the last arc (least-squares along the heading).
            x2, y2, h2 = _advance(0.0, 0.0, a, s1, t_new, 1.0)
            x3, y3, _ = _advance(d, 0.0, b, s3, -q_new, 1.0)
            p_new = max(0.0, (x3 - x2) * math.cos(h2) + (y3 - y2) * math.sin(h2))
        cand = (t_new, p_new, q_new)
        tol = _RESIDUAL * (4.0 + d)
        if t_new + p_new + q_new < best_len and _end_residual(word, d, a, b, cand) <= tol:
            best, best_len = cand, t_new + p_new + q_new
    return best


def _solve_word(
    word: str, d: float, a: float, b: float
) -> tuple[float, float, float] | None:
    params = _closed_form(word, d, a, b)
    return None if params is None else _refine(word, d, a, b, params)


# ----------------------------------------------------------------------- data types


@dataclass(frozen=True, eq=False)
class PathSamples:
    """Samples of a Dubins path.

    Attributes
    ----------
    s
        Arc length from the start [m], non-decreasing.
    x, y
        Position [m].
    heading
        Heading [rad], wrapped to ``(-pi, pi]`` (use ``numpy.unwrap`` for a
        continuous signal).
    curvature
        Signed curvature [1/m]: ``+1/rho`` on left arcs, ``-1/rho`` on right arcs,
        ``0`` on straights. Sample ``i`` carries the value in effect on
        ``[s[i], s[i+1])``; the final sample carries that of the last segment.
    segment
        Segment index 0, 1 or 2 with the same convention as ``curvature``.
    t
        Time [s] for samples from :meth:`DubinsPath.sample_time`, else ``None``.
    """

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray
    segment: np.ndarray
    t: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.s.shape[0])

    @property
    def poses(self) -> np.ndarray:
        """Samples as an ``(N, 3)`` array of ``(x, y, heading)``."""
        return np.column_stack([self.x, self.y, self.heading])


@dataclass(frozen=True)
class DubinsPath:
    """A three-segment Dubins path (thesis Fig. 3.3 and 5.1.2, Dubins path following).

    Attributes
    ----------
    start, goal
        Poses ``(x, y, heading)``, heading wrapped to ``(-pi, pi]``.
    rho
        Turning radius [m].
    word
        One of :data:`WORDS`, e.g. ``"LSR"``.
    segment_lengths
        Arc lengths of the three segments [m]; for CSC words the middle one is
        the straight. Zero-length segments are allowed.
    """

    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    rho: float
    word: str
    segment_lengths: tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _as_pose(self.start, "start"))
        object.__setattr__(self, "goal", _as_pose(self.goal, "goal"))
        object.__setattr__(self, "rho", _as_positive(self.rho, "rho"))
        object.__setattr__(self, "word", _check_word(self.word))
        lengths = tuple(float(v) for v in self.segment_lengths)
        if len(lengths) != 3 or not all(math.isfinite(v) and v >= 0.0 for v in lengths):
            raise ValueError(
                f"segment_lengths must be 3 finite non-negative numbers, got {lengths!r}"
            )
        object.__setattr__(self, "segment_lengths", lengths)

    # ---------------------------------------------------------------- structure

    @property
    def length(self) -> float:
        """Total path length [m]."""
        return float(sum(self.segment_lengths))

    @property
    def segment_types(self) -> tuple[str, str, str]:
        """Segment letters, e.g. ``("L", "S", "R")``."""
        return (self.word[0], self.word[1], self.word[2])

    @property
    def segment_curvatures(self) -> tuple[float, float, float]:
        """Signed curvature of each segment [1/m] (+1/rho L, -1/rho R, 0 S)."""
        k0, k1, k2 = (_TURN[c] / self.rho for c in self.word)
        return (k0, k1, k2)

    def _breaks(self) -> np.ndarray:
        """Cumulative arc length at the segment starts and the end: ``[0, s1, s2, L]``."""
        return np.concatenate([[0.0], np.cumsum(self.segment_lengths)])

    def _segment_starts(self) -> list[tuple[float, float, float]]:
        """Poses P1..P4 with continuous (unwrapped) headings."""
        poses = [self.start]
        for letter, length in zip(self.word, self.segment_lengths, strict=True):
            x, y, h = poses[-1]
            nxt = _advance(x, y, h, _TURN[letter], length, self.rho)
            poses.append((float(nxt[0]), float(nxt[1]), float(nxt[2])))
        return poses

    def segment_end_poses(self) -> np.ndarray:
        """Transition poses ``P2, P3, P4`` of thesis Fig. 3.3.

        ``P1`` is the start; ``P2`` ends the first arc, ``P3`` ends the middle
        segment and ``P4`` ends the path (equal to the goal up to rounding).

        Returns
        -------
        numpy.ndarray
            ``(3, 3)`` array, rows ``P2, P3, P4`` as ``(x, y, heading)``.
        """
        poses = np.array(self._segment_starts()[1:], dtype=float)
        poses[:, 2] = wrap_angle(poses[:, 2])
        return poses

    def segment_durations(self, speed: float) -> np.ndarray:
        """Time spent on each segment at constant ``speed`` [m/s].

        Returns
        -------
        numpy.ndarray
            Three durations [s].
        """
        v = _as_positive(speed, "speed")
        return np.asarray(self.segment_lengths, dtype=float) / v

    # ---------------------------------------------------------------- evaluation

    def _evaluate(self, s: np.ndarray, t: np.ndarray | None = None) -> PathSamples:
        """Evaluate at arc lengths ``s`` already clipped to ``[0, length]``."""
        s = np.asarray(s, dtype=float)
        breaks = self._breaks()
        total = breaks[-1]
        positive = [i for i, v in enumerate(self.segment_lengths) if v > 0.0]
        last = positive[-1] if positive else 0
        seg = np.searchsorted(breaks[1:3], s, side="right")
        seg = np.where(s >= total, last, seg).astype(np.int64)
        starts = self._segment_starts()
        x = np.empty_like(s)
        y = np.empty_like(s)
        h = np.empty_like(s)
        for i, letter in enumerate(self.word):
            mask = seg == i
            if not np.any(mask):
                continue
            x0, y0, h0 = starts[i]
            u = s[mask] - breaks[i]
            xi, yi, hi = _advance(x0, y0, h0, _TURN[letter], u, self.rho)
            x[mask], y[mask], h[mask] = xi, yi, hi
        curv = np.asarray(self.segment_curvatures, dtype=float)[seg]
        return PathSamples(
            s=s, x=x, y=y, heading=np.asarray(wrap_angle(h)), curvature=curv, segment=seg, t=t
        )

    def pose_at(self, s: float) -> np.ndarray:
        """Pose at arc length ``s`` [m] from the start.

        Parameters
        ----------
        s
            Arc length in ``[0, length]`` (a relative slack of 1e-9 is clipped).

        Returns
        -------
        numpy.ndarray
            ``(x, y, heading)``, heading wrapped to ``(-pi, pi]``.
        """
        try:
            sv = float(s)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"s must be a finite number, got {s!r}") from exc
        total = self.length
        slack = 1e-9 * max(1.0, total)
        if not math.isfinite(sv) or sv < -slack or sv > total + slack:
            raise ValueError(f"s must lie in [0, {total}], got {s!r}")
        out = self._evaluate(np.array([min(max(sv, 0.0), total)]))
        return np.array([out.x[0], out.y[0], out.heading[0]])

    def sample(self, ds: float, include_transitions: bool = True) -> PathSamples:
        """Sample the path by arc length.

        Parameters
        ----------
        ds
            Spacing [m] of the regular grid ``0, ds, 2 ds, ...``; the end point
            ``length`` is always included.
        include_transitions
            Also include the transition points ``P2, P3`` (so that curvature is
            constant between consecutive samples).

        Returns
        -------
        PathSamples
        """
        step = _as_positive(ds, "ds")
        total = self.length
        n = math.ceil(total / step) if total > 0.0 else 0
        if n + 3 > _MAX_SAMPLES:
            raise ValueError(f"ds={ds!r} gives more than {_MAX_SAMPLES} samples")
        regular = np.arange(n, dtype=float) * step
        regular = regular[regular < total]
        tol = 1e-12 * max(1.0, total)
        required = [0.0, total]
        if include_transitions:
            for b in self._breaks()[1:3]:
                if all(abs(b - r) > tol for r in required):
                    required.append(float(b))
        required_arr = np.unique(np.asarray(required))
        if regular.size:
            gap = np.min(np.abs(regular[:, None] - required_arr[None, :]), axis=1)
            regular = regular[gap > tol]
        s = np.unique(np.concatenate([regular, required_arr]))
        return self._evaluate(s)

    def sample_time(self, t: ArrayLike, speed: float) -> PathSamples:
        """Sample at times ``t`` [s] for travel at constant ``speed`` [m/s].

        ``s = speed * t``, clamped to ``[0, length]`` (the vehicle waits at the
        goal after ``length / speed`` seconds).

        Returns
        -------
        PathSamples
            With ``t`` set to the requested times.
        """
        v = _as_positive(speed, "speed")
        try:
            times = np.atleast_1d(np.asarray(t, dtype=float))
        except (TypeError, ValueError) as exc:
            raise ValueError("t must be an array of finite times") from exc
        if times.ndim != 1 or not np.all(np.isfinite(times)):
            raise ValueError("t must be a 1-D array of finite times")
        s = np.clip(v * times, 0.0, self.length)
        return self._evaluate(s, t=times)


# ------------------------------------------------------------------------ public API


def _prepare(
    start: ArrayLike, goal: ArrayLike, rho: float
) -> tuple[tuple[float, float, float], tuple[float, float, float], float]:
    return _as_pose(start, "start"), _as_pose(goal, "goal"), _as_positive(rho, "rho")


def _build(
    start: tuple[float, float, float],
    goal: tuple[float, float, float],
    rho: float,
    word: str,
    params: tuple[float, float, float],
) -> DubinsPath:
    lengths = (rho * params[0], rho * params[1], rho * params[2])
    return DubinsPath(start=start, goal=goal, rho=rho, word=word, segment_lengths=lengths)


def all_words(
    start: Sequence[float] | np.ndarray, goal: Sequence[float] | np.ndarray, rho: float
) -> dict[str, DubinsPath | None]:
    """Solve every Dubins word for the pose pair.

    Parameters
    ----------
    start, goal
        Poses ``(x, y, heading)``, heading in radians.
    rho
        Turning radius [m], positive.

    Returns
    -------
    dict
        ``word -> DubinsPath``, or ``None`` where the word is infeasible
        (LSR/RSL when the circles overlap, RLR/LRL when they are too far apart).
    """
    s0, g0, r = _prepare(start, goal, rho)
    d, a, b = _normalize(s0, g0, r)
    out: dict[str, DubinsPath | None] = {}
    for word in WORDS:
        params = _solve_word(word, d, a, b)
        out[word] = None if params is None else _build(s0, g0, r, word, params)
    return out


def dubins_path(
    start: Sequence[float] | np.ndarray,
    goal: Sequence[float] | np.ndarray,
    rho: float,
    word: str | None = None,
) -> DubinsPath:
    """Shortest Dubins path from ``start`` to ``goal`` (thesis 5.1.2, Dubins path following).

    Parameters
    ----------
    start, goal
        Poses ``(x, y, heading)``, heading in radians.
    rho
        Turning radius [m], positive.
    word
        Force one word (case-insensitive, one of :data:`WORDS`); by default the
        shortest of the six is returned (ties within rounding go to the earlier
        word in :data:`WORDS`).

    Returns
    -------
    DubinsPath

    Raises
    ------
    ValueError
        For invalid poses or radius, an unknown word, or a forced word that is
        infeasible for these poses.
    """
    s0, g0, r = _prepare(start, goal, rho)
    if word is not None:
        forced = _check_word(word)
        d, a, b = _normalize(s0, g0, r)
        params = _solve_word(forced, d, a, b)
        if params is None:
            raise ValueError(
                f"Dubins word {forced!r} is infeasible from {s0} to {g0} with rho={r} "
                f"(normalized distance d={d:.6g})"
            )
        return _build(s0, g0, r, forced, params)
    candidates = [p for p in all_words(s0, g0, r).values() if p is not None]
    # LSL and RSR are always feasible, so candidates is never empty. Lengths equal up
    # to rounding (e.g. a straight is LSL, RSR, LSR and RSL) go to the earlier word.
    shortest = min(p.length for p in candidates)
    tie = _TIE * (shortest + r)
    return next(p for p in candidates if p.length <= shortest + tie)

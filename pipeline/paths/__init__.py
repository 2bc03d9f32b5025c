"""Path primitives: Dubins shortest paths (thesis Fig. 3.3 and 5.1.2, Dubins path following)."""

from dde.paths.dubins import (
    WORDS,
    DubinsPath,
    PathSamples,
    all_words,
    dubins_path,
    wrap_angle,
)

__all__ = ["WORDS", "DubinsPath", "PathSamples", "all_words", "dubins_path", "wrap_angle"]

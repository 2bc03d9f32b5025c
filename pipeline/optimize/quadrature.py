"""Simpson's rule on irregular nodes, for the replay's integrals (optimize/replay.py).

scipy.integrate.simpson computes the same rule; importing scipy.integrate costs 0.38 s
(scipy.special and its array-API layer, numpy.f2py included), a quarter of a small
``dde optimize``, whose replay needs nothing else from scipy. This module is the rule
alone, with numpy; tests/optimize/test_quadrature.py holds it to scipy's to 1e-14.
"""

from __future__ import annotations

import numpy as np


def simpson(y, x) -> float:
    """∫ y dx over the nodes ``x`` (increasing, any spacing). Pairs of intervals take the
    parabola through their three nodes; with an even number of nodes the last interval
    takes the parabola through the last three (Cartwright's correction, as scipy ≥ 1.11
    does); two nodes are the trapezoid, fewer give 0."""
    y = np.asarray(y, float)
    x = np.asarray(x, float)
    n = len(y)
    if n < 2:
        return 0.0
    if n == 2:
        return float(0.5 * (x[1] - x[0]) * (y[0] + y[1]))
    m = n if n % 2 else n - 1  # an odd number of nodes: pairs of intervals
    h = np.diff(x[:m])
    h0, h1 = h[0::2], h[1::2]
    span = h0 + h1
    total = float(np.sum(span / 6.0 * ((2.0 - h1 / h0) * y[0:m - 1:2]
                                       + span * span / (h0 * h1) * y[1:m:2]
                                       + (2.0 - h0 / h1) * y[2:m:2])))
    if n % 2 == 0:
        h0, h1 = x[-2] - x[-3], x[-1] - x[-2]
        alpha = (2.0 * h1 * h1 + 3.0 * h0 * h1) / (6.0 * (h0 + h1))
        beta = (h1 * h1 + 3.0 * h0 * h1) / (6.0 * h0)
        eta = h1 ** 3 / (6.0 * h0 * (h0 + h1))
        total += float(alpha * y[-1] + beta * y[-2] - eta * y[-3])
    return total

"""Scalar piecewise-linear interpolation with exactly the arithmetic of ``numpy.interp`` (the same
segment search, operations and special cases), on tables kept as Python tuples: ``numpy.interp``'s
per-call cost is larger than the lookup, and the controller interpolates several times per period.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence


def segment_slopes(xs: Sequence[float], ys: Sequence[float]) -> tuple[float, ...]:
    """(ys[k+1] - ys[k]) / (xs[k+1] - xs[k]) for each segment k, as Python floats."""
    return tuple((ys[k + 1] - ys[k]) / (xs[k + 1] - xs[k]) for k in range(len(xs) - 1))


def interp_scalar(x: float, xs: Sequence[float], ys: Sequence[float], slopes: Sequence[float]) -> float:
    """``float(numpy.interp(x, xs, ys))`` for a scalar ``x``; ``xs`` increasing (at least 2
    samples), ``slopes = segment_slopes(xs, ys)``. Returns a Python float (also for a numpy ``x``)."""
    x = float(x)
    if x != x:  # NaN
        return x
    if x < xs[0]:
        return ys[0]
    n = len(xs)
    if x > xs[n - 1]:
        return ys[n - 1]
    j = bisect_right(xs, x) - 1  # xs[j] <= x < xs[j + 1], or j = n - 1 at the last sample
    if j == n - 1 or xs[j] == x:
        return ys[j]
    slope = slopes[j]
    y = slope * (x - xs[j]) + ys[j]
    if math.isnan(y):  # as numpy: try from the other end of the segment
        y = slope * (x - xs[j + 1]) + ys[j + 1]
        if math.isnan(y) and ys[j] == ys[j + 1]:
            y = ys[j]
    return y

"""interp_scalar gives numpy.interp's float bit for bit (the controller's speed-ups must not change
any command), and Cycle's lookups agree with numpy on every shipped trace."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid_sim.cycles import CYCLE_NAMES, SCENARIO_NAMES, load_cycle
from hybrid_sim.cycles.interp import interp_scalar, segment_slopes


def _same(a: float, b: float) -> bool:
    """Equal floats including the sign of zero, or both NaN."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


def _probe_points(xs: np.ndarray, rng: np.random.Generator) -> list[float]:
    span = xs[-1] - xs[0]
    pts = list(rng.uniform(xs[0] - 0.1 * span - 1.0, xs[-1] + 0.1 * span + 1.0, 4000))
    pts += list(xs) + list(np.nextafter(xs, -np.inf)) + list(np.nextafter(xs, np.inf))
    pts += [-0.0, 0.0, math.inf, -math.inf, math.nan]
    return [float(x) for x in pts]


@pytest.mark.parametrize("name", CYCLE_NAMES + SCENARIO_NAMES)
def test_cycle_lookups_equal_numpy(name):
    c = load_cycle(name)
    t, v = c.time_s, c.speed_mps
    slope = np.diff(v) / np.diff(t)
    rng = np.random.default_rng(7)
    for x in _probe_points(t, rng) + [k * 0.01 + 0.15 for k in range(0, int(c.duration_s * 100), 7)]:
        assert _same(c.speed_at(x), float(np.interp(x, t, v))), x
        if math.isnan(x):
            continue
        expected = 0.0 if (x < t[0] or x >= t[-1]) else float(slope[int(np.searchsorted(t, x, side="right")) - 1])
        assert c.accel_at(x) == expected, x


def test_interp_scalar_special_cases_as_numpy():
    # a sample of -0.0 hit exactly, a flat segment, steep and tiny segments, infinite slopes' neighbours
    xs = (0.0, 1.0, 1.0 + 1e-12, 2.0, 5.0, 5.5)
    ys = (-0.0, 3.0, -4.0, -4.0, 1e300, -1e300)
    sl = segment_slopes(xs, ys)
    rng = np.random.default_rng(3)
    for x in _probe_points(np.array(xs), rng):
        assert _same(interp_scalar(x, xs, ys, sl), float(np.interp(x, xs, ys))), x


def test_interp_scalar_returns_python_floats():
    xs, ys = (0.0, 2.0), (1.0, 3.0)
    y = interp_scalar(np.float64(1.0), xs, ys, segment_slopes(xs, ys))
    assert type(y) is float and y == 2.0

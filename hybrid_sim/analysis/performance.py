"""Top speed, 0–60 mph and 0–100 km/h times and seconds above each member's maximum speed, from time
series (SI units), for the bag analysis and the headless summary."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

MPH_MPS = 0.44704  # m/s per mile per hour (exact)
KMH_MPS = 1.0 / 3.6
REST_SPEED_MPS = 0.05  # at or below this the car counts as at rest (the timing starts when it leaves)
OVERSPEED_MEMBERS: tuple[str, ...] = ("engine", "mg1", "mg2")


def time_to_speed_s(t_s: np.ndarray, speed_mps: np.ndarray, threshold_mps: float) -> float | None:
    """Seconds from the last sample at rest before the first time the speed reaches
    ``threshold_mps`` to that time (linearly interpolated between samples); None if never reached
    from rest."""
    t = np.asarray(t_s, dtype=float)
    v = np.asarray(speed_mps, dtype=float)
    above = np.flatnonzero(v >= threshold_mps)
    if above.size == 0 or above[0] == 0:
        return None
    k = int(above[0])
    rest = np.flatnonzero(np.abs(v[:k]) <= REST_SPEED_MPS)
    if rest.size == 0:
        return None
    t0 = t[int(rest[-1])]
    v_a, v_b = v[k - 1], v[k]
    t_cross = t[k - 1] + (t[k] - t[k - 1]) * (threshold_mps - v_a) / (v_b - v_a) if v_b != v_a else t[k]
    return float(t_cross - t0)


def performance_figures(t_s: np.ndarray, speed_mps: np.ndarray) -> dict[str, float | None]:
    """``top_speed_kmh`` (largest forward speed), ``accel_0_60mph_s``, ``accel_0_100kmh_s``
    (None when the run does not reach that speed from rest)."""
    v = np.asarray(speed_mps, dtype=float)
    return {
        "top_speed_kmh": float(np.max(v)) * 3.6 if v.size else None,
        "accel_0_60mph_s": time_to_speed_s(t_s, v, 60.0 * MPH_MPS),
        "accel_0_100kmh_s": time_to_speed_s(t_s, v, 100.0 * KMH_MPS),
    }


def max_speeds_rad_s(p: Any) -> dict[str, float]:
    """The maximum speed of each member of ``OVERSPEED_MEMBERS`` in the parameter set ``p``, rad/s."""
    return {name: getattr(p, name).max_speed_rad_s for name in OVERSPEED_MEMBERS}


def overspeed_seconds(t_s: np.ndarray, speeds_rad_s: Mapping[str, np.ndarray],
                      limits_rad_s: Mapping[str, float]) -> dict[str, float]:
    """Seconds each member ("engine", "mg1", "mg2") spent above its maximum speed: the sample
    intervals (sample-and-hold) that start with |ω| > limit."""
    t = np.asarray(t_s, dtype=float)
    dt = np.diff(t)
    out: dict[str, float] = {}
    for name in OVERSPEED_MEMBERS:
        w = np.abs(np.asarray(speeds_rad_s[name], dtype=float))
        over = w[:-1] > limits_rad_s[name]
        out[name] = float(np.sum(dt[over])) if dt.size else 0.0
    return out

"""The :class:`Cycle` speed trace, the CSV loader with validation, and the synthetic scenarios."""

from __future__ import annotations

import csv
import io
import math
from bisect import bisect_right
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from hybrid_sim.cycles.interp import interp_scalar, segment_slopes
from hybrid_sim.safe_yaml import FileLimitError, bounded_repr, read_limited_file

KMH = 1.0 / 3.6  # m/s per km/h

# shipped name -> file in hybrid_sim/cycles/data
_SHIPPED: dict[str, str] = {
    "udds": "udds.csv",
    "hwfet": "hwfet.csv",
    "nedc": "nedc.csv",
    "wltc": "wltc_class3b.csv",
    "wltc_class3b": "wltc_class3b.csv",
}
CYCLE_NAMES: tuple[str, ...] = ("udds", "hwfet", "nedc", "wltc")

MAX_CYCLE_BYTES = 32 << 20
"""Largest cycle file read (32 MiB; the shipped cycles are 10-40 kB)."""
MAX_CYCLE_ROWS = 500_000
"""Most samples in a cycle file (a 10 Hz trace of almost 14 h)."""
MAX_CYCLE_SPEED_MPS = 100.0
"""Largest plausible target speed magnitude (360 km/h: above any road vehicle's drive cycle)."""
MAX_CYCLE_DURATION_S = 1.0e6
"""Longest cycle (11.6 days of simulated time)."""
SCENARIO_NAMES: tuple[str, ...] = ("accel_0_100", "cruise_120", "reverse", "wot")


class CycleError(ValueError):
    """A drive cycle could not be loaded or is invalid; the message names the problem."""


@dataclass(frozen=True, eq=False)
class Cycle:
    """A target speed trace, linearly interpolated between its samples.

    ``time_s`` strictly increasing from >= 0 (s); ``speed_mps`` target speed (m/s), negative only
    for a reverse manoeuvre. ``full_demand`` marks a scenario in which the driver asks for the
    maximum wheel torque while below the target (the full-throttle acceleration).
    """

    name: str
    time_s: np.ndarray
    speed_mps: np.ndarray
    full_demand: bool = False
    # the trace and its segment slopes as Python floats for the per-period lookups (numpy's
    # per-call overhead is larger than the lookup itself)
    _t: tuple[float, ...] = field(init=False, repr=False)
    _v: tuple[float, ...] = field(init=False, repr=False)
    _slopes: tuple[float, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = np.array(self.time_s, dtype=float)
        v = np.array(self.speed_mps, dtype=float)
        _validate(t, v, self.name)
        t.setflags(write=False)
        v.setflags(write=False)
        object.__setattr__(self, "time_s", t)
        object.__setattr__(self, "speed_mps", v)
        object.__setattr__(self, "_t", tuple(t.tolist()))
        object.__setattr__(self, "_v", tuple(v.tolist()))
        object.__setattr__(self, "_slopes", segment_slopes(self._t, self._v))

    @property
    def duration_s(self) -> float:
        """Time of the last sample, s."""
        return self._t[-1]

    @property
    def distance_m(self) -> float:
        """Trapezoid integral of the trace (signed: reverse counts negative), m."""
        t, v = self.time_s, self.speed_mps
        return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)))

    def speed_at(self, t_s: float) -> float:
        """Target speed at ``t_s`` (m/s); held at the end values outside the trace (the value of
        ``numpy.interp``, bit for bit)."""
        return interp_scalar(t_s, self._t, self._v, self._slopes)

    def accel_at(self, t_s: float) -> float:
        """Slope of the linearly interpolated trace at ``t_s`` (m/s²): the segment that starts at
        or before ``t_s``; 0 outside the trace."""
        t = self._t
        if t_s < t[0] or t_s >= t[-1]:
            return 0.0
        return self._slopes[bisect_right(t, t_s) - 1]

    def window(self, start_s: float, end_s: float) -> Cycle:
        """The part of the trace between ``start_s`` and ``end_s``, re-based to start at 0 s."""
        if not (0.0 <= start_s < end_s):
            raise CycleError(f"window {start_s}..{end_s} s is empty or negative")
        t = self.time_s
        end = min(end_s, self.duration_s)
        if end <= start_s:
            raise CycleError(f"window {start_s}..{end_s} s lies beyond the cycle's {self.duration_s} s")
        inner = (t > start_s) & (t < end)
        tt = np.concatenate(([start_s], t[inner], [end]))
        vv = np.array([self.speed_at(x) for x in tt])
        return Cycle(f"{self.name}[{start_s:g}:{end_s:g}]", tt - start_s, vv, self.full_demand)


def _validate(t: np.ndarray, v: np.ndarray, name: str) -> None:
    """Raise CycleError unless (t s, v m/s) is a trace a Cycle can hold (negative speeds allowed)."""
    if t.ndim != 1 or t.shape != v.shape:
        raise CycleError(f"{name}: time_s and speed_mps must be 1-D arrays of the same length")
    if t.size < 2:
        raise CycleError(f"{name}: needs at least 2 samples, got {t.size}")
    for label, arr in (("time_s", t), ("speed_mps", v)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise CycleError(f"{name}: {label} is not finite (NaN/inf) at sample {bad[0]}")
    if t[0] < 0.0:
        raise CycleError(f"{name}: negative time_s {t[0]:g} at sample 0")
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0.0)
    if bad.size:
        k = int(bad[0]) + 1
        raise CycleError(f"{name}: time_s not strictly increasing at sample {k} ({t[k - 1]:g} -> {t[k]:g})")
    bad = np.flatnonzero(np.abs(v) > MAX_CYCLE_SPEED_MPS)
    if bad.size:
        raise CycleError(
            f"{name}: speed_mps {v[bad[0]]:g} at sample {bad[0]} is beyond the plausible limit of "
            f"{MAX_CYCLE_SPEED_MPS:g} m/s (MAX_CYCLE_SPEED_MPS)"
        )
    if t[-1] > MAX_CYCLE_DURATION_S:
        raise CycleError(f"{name}: lasts {t[-1]:g} s, beyond the limit of {MAX_CYCLE_DURATION_S:g} s (MAX_CYCLE_DURATION_S)")


def _number(cell: str) -> float:
    """A CSV number as Python reads it, without Python's ``_`` digit separators (``1_0`` is not 10)."""
    if "_" in cell:
        raise ValueError(cell)
    return float(cell)


def _read_csv(text: str, name: str) -> Cycle:
    if text.startswith("\ufeff"):
        text = text[1:]  # a UTF-8 byte-order mark (spreadsheet exports)
    rows = (r for r in csv.reader(io.StringIO(text)) if r and any(c.strip() for c in r))
    first = next(rows, None)
    if first is None:
        raise CycleError(f"{name}: empty file")
    header = [c.strip() for c in first]
    missing = [c for c in ("time_s", "speed_mps") if c not in header]
    if missing:
        raise CycleError(f"{name}: missing column(s) {', '.join(missing)} (header is {bounded_repr(','.join(header))})")
    it, iv = header.index("time_s"), header.index("speed_mps")
    times: list[float] = []
    speeds: list[float] = []
    for k, row in enumerate(rows):
        line = k + 2
        if k >= MAX_CYCLE_ROWS:
            raise CycleError(f"{name}: more than {MAX_CYCLE_ROWS} samples (the limit MAX_CYCLE_ROWS)")
        try:
            tk = _number(row[it])
            vk = _number(row[iv])
        except (ValueError, IndexError):
            raise CycleError(f"{name}: line {line}: not a number pair: {bounded_repr(','.join(row))}") from None
        if math.isnan(tk) or math.isnan(vk):
            raise CycleError(f"{name}: line {line}: NaN value")
        if vk < 0.0:
            raise CycleError(f"{name}: line {line}: negative speed_mps {vk:g}")
        if tk < 0.0:
            raise CycleError(f"{name}: line {line}: negative time_s {tk:g}")
        if times and tk <= times[-1]:
            raise CycleError(f"{name}: line {line}: time_s not strictly increasing ({times[-1]:g} -> {tk:g})")
        times.append(tk)
        speeds.append(vk)
    return Cycle(name, np.array(times, dtype=float), np.array(speeds, dtype=float))  # validated by Cycle


def scenario(name: str) -> Cycle:
    """A synthetic scenario exercising regimes the cycles do not (the table: docs/control.md, "Cycles and
    scenarios"); speeds in m/s, times in s."""
    v100, v120, v_wot = 100.0 * KMH, 120.0 * KMH, 250.0 * KMH
    t1 = 2 + v120 / 1.2
    shapes: dict[str, tuple[list[tuple[float, float]], bool]] = {  # name: (time s, speed m/s) points, full demand
        "accel_0_100": ([(0, 0), (2, 0), (2.01, v100), (27, v100), (27 + v100 / 2.0, 0), (34 + v100 / 2.0, 0)], True),
        "cruise_120": ([(0, 0), (2, 0), (t1, v120), (t1 + 60, v120), (t1 + 60 + v120 / 2.0, 0), (t1 + 63 + v120 / 2.0, 0)],
                       False),
        "wot": ([(0, 0), (2, 0), (2.01, v_wot), (122, v_wot), (122 + v_wot / 2.0, 0), (125 + v_wot / 2.0, 0)], True),
        "reverse": ([(0, 0), (2, 0), (5, -2.5), (11, -2.5), (14, 0), (17, 0)], False),
    }
    if name not in shapes:
        raise CycleError(f"unknown scenario {name!r} (known: {', '.join(SCENARIO_NAMES)})")
    pts, full = shapes[name]
    t, v = zip(*pts)
    return Cycle(name, np.array(t, float), np.array(v, float), full_demand=full)


def load_cycle(name_or_path: str | Path) -> Cycle:
    """Load a shipped cycle or scenario by name, or a CSV file (``time_s,speed_mps`` header)."""
    key = str(name_or_path)
    if key in SCENARIO_NAMES:
        return scenario(key)
    if key in _SHIPPED:
        text = resources.files("hybrid_sim.cycles").joinpath("data", _SHIPPED[key]).read_text()
        return _read_csv(text, "wltc" if key == "wltc_class3b" else key)
    path = Path(name_or_path)
    if not path.exists():
        known = ", ".join(CYCLE_NAMES + SCENARIO_NAMES)
        raise CycleError(f"no such cycle or file: {bounded_repr(key)} (shipped: {known})")
    try:  # a regular file of at most MAX_CYCLE_BYTES, UTF-8
        text = read_limited_file(path, MAX_CYCLE_BYTES, "MAX_CYCLE_BYTES").decode("utf-8")
    except FileLimitError as exc:
        raise CycleError(f"cannot read cycle file {bounded_repr(key)}: {exc}") from None
    except UnicodeDecodeError:
        raise CycleError(f"cannot read cycle file {bounded_repr(key)}: not UTF-8 text") from None
    return _read_csv(text, path.stem)

"""Shipped cycles match their README figures; bad CSVs fail with one-line errors naming the problem."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid_sim.cycles import CYCLE_NAMES, SCENARIO_NAMES, Cycle, CycleError, load_cycle


def max_speed_mps(c: Cycle) -> float:
    """The largest target speed magnitude of a cycle, m/s."""
    return float(np.max(np.abs(c.speed_mps)))


# (name, points, duration s, distance m, max speed m/s) from hybrid_sim/cycles/data/README.md
README = [
    ("udds", 1370, 1369.0, 11990.2, 25.347168),
    ("hwfet", 766, 765.0, 16506.6, 26.777696),
    ("nedc", 1181, 1180.0, 11013.2, 33.3333),
    ("wltc", 1801, 1800.0, 23266.3, 36.4722),
]


@pytest.mark.parametrize(("name", "points", "duration", "distance", "vmax"), README)
def test_shipped_cycle_matches_readme(name, points, duration, distance, vmax):
    c = load_cycle(name)
    assert c.time_s.size == points
    assert c.duration_s == duration
    assert c.distance_m == pytest.approx(distance, abs=0.06)
    assert max_speed_mps(c) == pytest.approx(vmax, abs=1e-4)
    assert c.speed_mps[0] == 0.0 and c.speed_mps[-1] == 0.0


def test_udds_in_miles_and_wltc_alias():
    assert load_cycle("udds").distance_m / 1609.344 == pytest.approx(7.4504, abs=1e-4)
    assert load_cycle("hwfet").distance_m / 1609.344 == pytest.approx(10.2567, abs=1e-4)
    assert load_cycle("wltc_class3b").distance_m == load_cycle("wltc").distance_m


def test_interpolation_and_slope():
    c = Cycle("t", np.array([0.0, 10.0, 20.0]), np.array([0.0, 5.0, 5.0]))
    assert c.speed_at(2.5) == pytest.approx(1.25)
    assert c.speed_at(-1.0) == 0.0 and c.speed_at(99.0) == 5.0
    assert c.accel_at(0.0) == pytest.approx(0.5)
    assert c.accel_at(9.999) == pytest.approx(0.5)
    assert c.accel_at(10.0) == 0.0  # the segment starting at the knot
    assert c.accel_at(25.0) == 0.0
    assert c.distance_m == pytest.approx(25.0 + 50.0)


def test_arrays_are_read_only():
    c = load_cycle("udds")
    with pytest.raises(ValueError):
        c.speed_mps[3] = 1.0


def test_window_rebases_time_and_keeps_shape():
    c = load_cycle("udds")
    w = c.window(100.0, 200.0)
    assert w.time_s[0] == 0.0 and w.duration_s == 100.0
    assert w.speed_at(40.0) == pytest.approx(c.speed_at(140.0))
    tail = c.window(1300.0, 5000.0)  # clipped to the end of the cycle
    assert tail.duration_s == pytest.approx(69.0)
    with pytest.raises(CycleError, match="beyond"):
        c.window(2000.0, 3000.0)


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_scenarios(name):
    c = load_cycle(name)
    assert c.speed_mps[0] == 0.0 and c.speed_mps[-1] == 0.0
    if name == "accel_0_100":
        assert c.full_demand and max_speed_mps(c) == pytest.approx(100 / 3.6)
    elif name == "wot":
        # full demand from rest toward a target above every governed top speed, long enough to reach it
        assert c.full_demand and max_speed_mps(c) == pytest.approx(250 / 3.6)
        assert np.sum(np.diff(c.time_s)[c.speed_mps[:-1] == max_speed_mps(c)]) >= 100.0
    elif name == "cruise_120":
        assert max_speed_mps(c) == pytest.approx(120 / 3.6)
        assert np.sum(c.speed_mps == max_speed_mps(c)) >= 2
    else:
        assert c.speed_mps.min() < 0.0 and c.distance_m < 0.0


def test_names_are_listed():
    assert set(CYCLE_NAMES) == {"udds", "hwfet", "nedc", "wltc"}


def _csv(tmp_path, text):
    p = tmp_path / "user.csv"
    p.write_text(text)
    return p


def test_user_csv(tmp_path):
    c = load_cycle(_csv(tmp_path, "time_s,speed_mps\n0,0\n1,2.5\n3,0\n"))
    assert c.name == "user" and c.distance_m == pytest.approx(1.25 + 2.5)


def test_user_csv_columns_in_other_order(tmp_path):
    c = load_cycle(_csv(tmp_path, "speed_mps,time_s\n0,0\n4,2\n"))
    assert c.speed_at(1.0) == pytest.approx(2.0)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("t,speed_mps\n0,0\n1,1\n", "missing column(s) time_s"),
        ("time_s,v\n0,0\n1,1\n", "missing column(s) speed_mps"),
        ("time_s,speed_mps\n-1,0\n1,1\n", "line 2: negative time_s"),
        ("time_s,speed_mps\n0,0\n2,1\n1,1\n", "line 4: time_s not strictly increasing"),
        ("time_s,speed_mps\n0,0\n1,1\n1,2\n", "line 4: time_s not strictly increasing"),
        ("time_s,speed_mps\n0,0\n1,nan\n", "line 3: NaN"),
        ("time_s,speed_mps\n0,0\n1,-0.5\n", "line 3: negative speed_mps"),
        ("time_s,speed_mps\n0,0\n1,abc\n", "line 3: not a number"),
        ("time_s,speed_mps\n0,0\n", "at least 2 samples"),
        ("", "empty file"),
        ("time_s,speed_mps\n0,0\n1,inf\n", "not finite"),
    ],
)
def test_bad_csv_one_line_error(tmp_path, text, needle):
    with pytest.raises(CycleError) as err:
        load_cycle(_csv(tmp_path, text))
    msg = str(err.value)
    assert needle in msg and "\n" not in msg and "user" in msg


def test_unknown_name():
    with pytest.raises(CycleError, match="no such cycle or file: 'udds2'"):
        load_cycle("udds2")


def test_constructor_validates():
    with pytest.raises(CycleError, match="not strictly increasing"):
        Cycle("x", np.array([0.0, 0.0]), np.array([0.0, 1.0]))
    with pytest.raises(CycleError, match="not finite"):
        Cycle("x", np.array([0.0, 1.0]), np.array([0.0, math.nan]))

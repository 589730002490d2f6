"""The observation builder: float32 rounding exactly as numpy, any joint order, short efforts,
clear errors; the per-period records are immutable."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid_sim.control.observation import Observation, f32, observation_from_fields, observation_from_messages
from hybrid_sim.interface.topics import JOINT_NAMES


def test_f32_rounds_exactly_as_numpy_float32():
    rng = np.random.default_rng(11)
    values = list(rng.standard_normal(20000) * 400.0) + list(rng.integers(0, 2**63, 20000, dtype=np.uint64).view(np.float64))
    values += [0.0, -0.0, 1e-46, 1.4e-45, 3.4028235e38, 3.4028236e38, 1e39, -1e39, math.inf, -math.inf]
    with np.errstate(over="ignore"):
        for x in values:
            x = float(x)
            want = float(np.float32(x))
            got = f32(x)
            if math.isnan(want):
                assert math.isnan(got)
            else:
                assert got == want and math.copysign(1.0, got) == math.copysign(1.0, want), x


def _js(stamp_ns, names, velocity, effort):
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return {"header": {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": ""}, "name": list(names),
            "position": [0.0] * len(names), "velocity": list(velocity), "effort": list(effort)}


def _bat(stamp_ns, soc=0.6123456789, voltage=201.23456789, current=-12.3456789):
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return {"header": {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": ""}, "percentage": soc,
            "voltage": voltage, "current": current}


VEL = {"engine": 104.7, "planet": 12.5, "mg1": -250.25, "mg2": 300.125, "wheel": 40.0625}
EFF = {"engine": 80.5, "planet": 0.0, "mg1": -22.75, "mg2": 150.5, "wheel": -3.25}


def test_observation_is_the_same_for_any_joint_order():
    stamp = 12_340_000_000
    base = observation_from_messages(_js(stamp, JOINT_NAMES, [VEL[n] for n in JOINT_NAMES], [EFF[n] for n in JOINT_NAMES]), _bat(stamp), 0.3)
    order = ["wheel", "mg2", "planet", "engine", "mg1"]
    other = observation_from_messages(_js(stamp, order, [VEL[n] for n in order], [EFF[n] for n in order]), _bat(stamp), 0.3)
    assert other == base
    assert base.omega_mg1 == -250.25 and base.brake_nm == -3.25 and base.speed_mps == 40.0625 * 0.3
    assert base.t_s == pytest.approx(12.34) and base.stamp_ns == stamp
    assert base.soc == float(np.float32(0.6123456789)) and base.battery_current_a == -float(np.float32(-12.3456789))


def test_short_effort_reads_as_zero_and_missing_joints_are_named():
    obs = observation_from_fields(stamp_ns=5, names=JOINT_NAMES, velocity=[1.0, 2.0, 3.0, 4.0, 5.0], effort=[7.0, 0.0],
                                  percentage=0.5, voltage=200.0, current=0.0, wheel_radius_m=0.3)
    assert (obs.engine_nm, obs.mg1_nm, obs.mg2_nm, obs.brake_nm) == (7.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="lacks joint\\(s\\) planet, wheel"):
        observation_from_fields(stamp_ns=5, names=["engine", "mg1", "mg2"], velocity=[1.0, 2.0, 3.0], effort=[],
                                percentage=0.5, voltage=200.0, current=0.0, wheel_radius_m=0.3)


def test_stamps_must_match():
    js = _js(10_000_000, JOINT_NAMES, [0.0] * 5, [0.0] * 5)
    with pytest.raises(ValueError, match="joint_states stamp 10000000 ns differs from battery stamp 20000000 ns"):
        observation_from_messages(js, _bat(20_000_000), 0.3)


def test_observation_is_immutable():
    obs = Observation(0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.6, 201.6, 0.0)
    with pytest.raises(AttributeError):
        obs.soc = 0.1  # type: ignore[misc]

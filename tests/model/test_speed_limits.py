"""Speed limits are plant physics and always reported: adversarial command sequences.

No machine makes motoring torque above its maximum speed (the inverter cuts out), the engine is not
fuelled above its rev limit, and every step that ends with a member above its maximum speed sets
that member's overspeed flag (with its peak speed ratio) — the plant never prevents an overspeed
physics would produce (a coasting car spins MG1 as fast as the gear set says), it reports it.
"""

from __future__ import annotations

import numpy as np
import pytest

from hybrid_sim.analysis.performance import overspeed_seconds, performance_figures, time_to_speed_s
from hybrid_sim.model import Command, Powertrain

MEMBERS = ("engine", "mg1", "mg2")


def _limits(p) -> dict[str, float]:
    return {"engine": p.engine.max_speed_rad_s, "mg1": p.mg1.max_speed_rad_s, "mg2": p.mg2.max_speed_rad_s}


def _speed(state, member: str) -> float:
    return {"engine": state.omega_engine, "mg1": state.omega_mg1, "mg2": state.omega_mg2}[member]


def _drive(pt: Powertrain, before, commands, limits):
    """Step one physics step at a time from state ``before``; check every step; return the number of
    overspeed steps per member and the last state."""
    over_steps = dict.fromkeys(MEMBERS, 0)
    for cmd in commands:
        after = pt.step(cmd)
        for m in MEMBERS:
            ratio = abs(_speed(after, m)) / limits[m]
            flagged = getattr(after, f"{m}_overspeed")
            assert flagged == (ratio > 1.0), (m, after.t_s, ratio, flagged)  # reported every time, never falsely
            assert getattr(after, f"{m}_speed_ratio_peak") == pytest.approx(ratio, rel=1e-12)
            over_steps[m] += flagged
        # the torques of a step are decided at its start speed: no motoring above the maximum speed
        w3, w2 = before.omega_mg1, before.omega_mg2
        if w3 >= limits["mg1"]:
            assert after.mg1_nm <= 0.0
        if w3 <= -limits["mg1"]:
            assert after.mg1_nm >= 0.0
        if w2 >= limits["mg2"]:
            assert after.mg2_nm <= 0.0
        if w2 <= -limits["mg2"]:
            assert after.mg2_nm >= 0.0
        if before.omega_engine > limits["engine"]:
            assert not after.engine_fuelled  # fuel cut at the rev limit
        before = after
    return over_steps, before


@pytest.mark.parametrize("vehicle", ["gen2", "gen4"])
def test_full_mg2_torque_at_top_speed_makes_no_motoring_torque_and_is_reported(vehicle, request):
    p = request.getfixturevalue(vehicle)
    limits = _limits(p)
    pt = Powertrain(p)
    # the car moving so fast that MG2 turns 3 % above its maximum speed; the engine turns so that
    # MG1 stays inside its own limit
    w_ring = 1.03 * limits["mg2"] / p.gear.mg2_ratio
    speed = w_ring / p.gear.final_ratio * p.vehicle.wheel_radius_m
    s = pt.reset(speed_mps=speed, soc=0.6, omega_engine=p.gear.i * w_ring / (1.0 + p.gear.i))  # sun at rest
    over, s = _drive(pt, s, [Command(0.0, 0.0, p.mg2.max_torque_nm)] * 200, limits)
    assert over["mg2"] == 200  # above the limit all the time (coasting down slowly), reported each step
    assert "mg2_nm" in s.clamped and s.mg2_nm <= 0.0


def test_engine_stopped_coasting_at_170_kmh_overspeeds_mg1_and_says_so(gen2):
    limits = _limits(gen2)
    pt = Powertrain(gen2)
    s = pt.reset(speed_mps=170.0 / 3.6, soc=0.6)
    assert s.mg1_overspeed and s.mg1_speed_ratio_peak > 1.5  # the gear set: ω3 = −i·ω4 ≈ −1.6 ω_max
    over, s = _drive(pt, s, [Command(0.0, 0.0, 0.0)] * 500, limits)
    assert over["mg1"] == 500 and over["engine"] == 0
    # MG1 commanded to motor in its direction of rotation (negative) beyond its limit: no torque
    over, s = _drive(pt, s, [Command(0.0, -p_max, 0.0) for p_max in [gen2.mg1.max_torque_nm] * 100], limits)
    assert over["mg1"] == 100 and s.mg1_nm >= 0.0 and "mg1_nm" in s.clamped


@pytest.mark.parametrize("vehicle", ["gen2", "gen4"])
def test_mg1_spun_past_its_limit_by_the_engine_is_reported_and_the_engine_cuts_fuel(vehicle, request):
    """Car held by the brakes, MG1 free, engine fuelled at full torque: the engine races, MG1 at
    (1 + i)·ω1 overspeeds first, the engine then reaches its rev limit and its fuel is cut."""
    p = request.getfixturevalue(vehicle)
    limits = _limits(p)
    pt = Powertrain(p)
    s = pt.reset(speed_mps=0.0, soc=0.6, omega_engine=1.1 * p.engine.firing_speed_rad_s)
    over, s = _drive(pt, s, [Command(200.0, 0.0, 0.0, brake_nm=p.vehicle.max_brake_torque_nm)] * 3000, limits)
    assert over["mg1"] > 0
    assert max(abs(s.omega_engine) / limits["engine"], 0.0) < 1.05  # fuel cut holds it near the limit
    # MG1 commanded to motor it further: no torque past the limit
    over, s = _drive(pt, s, [Command(200.0, p.mg1.max_torque_nm, 0.0, brake_nm=p.vehicle.max_brake_torque_nm)] * 200, limits)
    assert over["mg1"] == 200


def test_overspeed_seconds_count_the_sample_intervals_above_the_limit():
    t = np.arange(0.0, 1.0, 0.01)
    w = np.where((t >= 0.2) & (t < 0.5), 110.0, 90.0)
    got = overspeed_seconds(t, {"engine": w, "mg1": -w, "mg2": np.zeros_like(t)}, {"engine": 100.0, "mg1": 100.0, "mg2": 1.0})
    assert got["engine"] == pytest.approx(0.30) and got["mg1"] == pytest.approx(0.30) and got["mg2"] == 0.0


def test_acceleration_times_are_measured_from_rest_with_the_crossing_interpolated():
    t = np.arange(0.0, 20.0, 0.01)
    v = np.where(t < 2.0, 0.0, 2.5 * (t - 2.0))  # 2.5 m/s² from t = 2 s
    figures = performance_figures(t, v)
    assert figures["accel_0_60mph_s"] == pytest.approx(60 * 0.44704 / 2.5, abs=1e-9 + 0.01)
    assert figures["accel_0_100kmh_s"] == pytest.approx(100 / 3.6 / 2.5, abs=0.011)
    assert figures["top_speed_kmh"] == pytest.approx(v.max() * 3.6)
    assert time_to_speed_s(t, v, 100.0) is None  # never reached

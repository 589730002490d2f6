"""A machine's maximum-power-vs-speed curve: |T| <= min(max torque, P(|ω|)/|ω|), P linear between the
curve's points and held beyond its ends, in the component API, the plant and the controller's limits
(the same kernel function); a machine without the curve keeps the constant max power, float for float."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from hybrid_sim.control import kernel as ck
from hybrid_sim.control.limits import LimitParams, Limits
from hybrid_sim.model import Command, ParameterError, Powertrain, params_from_mapping
from hybrid_sim.model.kernel import M_POWER_CURVE
from hybrid_sim.model.params import vehicle_path
from hybrid_sim.safe_yaml import load_yaml_file

# curve (rad/s, W): P(ω) = 30 kW up to 200 rad/s, linear to 15 kW at 600 rad/s, held beyond
CURVE_SPEEDS, CURVE_POWERS = (200.0, 600.0), (30000.0, 15000.0)
# speed rad/s -> torque limit N·m: the rated 163 N·m at 100 (30 kW / 100 rad/s = 300 above it),
# 22.5 kW / 400 rad/s, 15 kW / 640 rad/s (held beyond the last point)
EXPECTED = {100.0: 163.0, 400.0: 22500.0 / 400.0, 640.0: 15000.0 / 640.0, -400.0: 22500.0 / 400.0}


def _with_curve(p, speeds=CURVE_SPEEDS, powers=CURVE_POWERS):
    return replace(p, mg2=replace(p.mg2, max_power_curve_speed_rad_s=speeds, max_power_curve_w=powers))


def _without_curve(p):
    return replace(p, mg2=replace(p.mg2, max_power_curve_speed_rad_s=(), max_power_curve_w=()))


def _scalar_envelope(m, w):
    """The envelope of a machine without a curve, in closed form: the torque cap T below the corner
    speed P/T, P/|ω| above it; no torque that drives it further past ±max speed."""
    t = m.max_torque_nm if abs(w) * m.max_torque_nm <= m.max_power_w else m.max_power_w / abs(w)
    return (0.0 if w <= -m.max_speed_rad_s else -t), (0.0 if w >= m.max_speed_rad_s else t)


def test_torque_limit_is_the_curve_power_over_speed(gen4):
    p = _with_curve(gen4)
    assert p.mg2.max_torque_nm == 163.0 and p.mg2.max_speed_rad_s > 640.0
    lim = Limits(p, LimitParams())
    for w, t in EXPECTED.items():
        assert p.mg2.torque_limits_nm(w) == (-t, t), w
        assert ck.machine_limits_nm(lim.LK, ck.L_M2, w) == (-t, t), w  # the controller reads the same envelope
    lo, hi = p.mg2.torque_limits_nm(np.array(list(EXPECTED)))
    assert list(hi) == list(EXPECTED.values()) and list(lo) == [-t for t in EXPECTED.values()]


def test_plant_holds_mg2_to_the_curve_and_reports_the_clamp(gen4):
    p = _with_curve(gen4)
    w_ring = 400.0 / p.gear.mg2_ratio
    pt = Powertrain(p)
    start = pt.reset(speed_mps=w_ring / p.gear.final_ratio * p.vehicle.wheel_radius_m, soc=0.6,
                     omega_engine=p.gear.i * w_ring / (1.0 + p.gear.i)).omega_mg2  # sun at rest
    s = pt.step(Command(0.0, 0.0, p.mg2.max_torque_nm))  # torques decided at the step's start speed
    assert s.mg2_nm == pytest.approx(p.mg2.torque_limits_nm(start)[1], rel=1e-12)
    assert s.mg2_nm == pytest.approx(22500.0 / 400.0, rel=1e-3) and "mg2_nm" in s.clamped
    s = pt.step(Command(0.0, 0.0, 0.9 * p.mg2.torque_limits_nm(s.omega_mg2)[1]))
    assert "mg2_nm" not in s.clamped


def test_a_machine_without_the_curve_keeps_the_constant_power_limit_float_for_float(gen2, gen4):
    for p in (gen4, _without_curve(gen2)):
        lim = Limits(p, LimitParams())
        for m, block in ((p.mg1, ck.L_M1), (p.mg2, ck.L_M2)):
            assert m.max_power_curve_w == ()
            corner = m.max_power_w / m.max_torque_nm
            for w in (0.0, 1.0, corner, math.nextafter(corner, 0.0), 0.5 * m.max_speed_rad_s, -0.7 * m.max_speed_rad_s,
                      m.max_speed_rad_s, -m.max_speed_rad_s, 1.1 * m.max_speed_rad_s):
                expected = _scalar_envelope(m, w)
                assert m.torque_limits_nm(w) == expected, w
                assert ck.machine_limits_nm(lim.LK, block, w) == expected, w
    # no curve, no floats appended to the controller's layout
    with_curve = Limits(gen2, LimitParams()).LK
    plain = Limits(_without_curve(gen2), LimitParams()).LK
    slot = ck.L_M2 + M_POWER_CURVE
    assert plain[slot] == 0.0 and with_curve[slot] == len(plain)
    assert len(with_curve) == len(plain) + 1 + 2 * len(gen2.mg2.max_power_curve_w)
    assert [x for k, x in enumerate(with_curve[:len(plain)]) if k != slot] == [x for k, x in enumerate(plain) if k != slot]


def test_gen2_mg2_curve_holds_ornls_highest_measured_powers(gen2):
    m = gen2.mg2
    rpm = np.array(m.max_power_curve_speed_rad_s) * 30.0 / math.pi
    assert rpm[0] >= m.max_power_w / m.max_torque_nm * 30.0 / math.pi and rpm[-1] < 6100.0
    assert max(m.max_power_curve_w) <= m.max_power_w
    # ORNL/TM-2006/423 Table B-1: 47 915 W at 2704 rpm, 169.2 N·m; 36 650 W at 5005 rpm, 69.9 N·m
    for speed_rpm, power_w in ((2704, 47915.0), (5005, 36650.0)):
        assert m.max_power_at_w(speed_rpm * math.pi / 30.0) == pytest.approx(power_w, abs=1.0)
    assert m.max_power_at_w(m.max_speed_rad_s) == m.max_power_curve_w[-1]  # held to the maximum speed


def test_curve_above_the_rated_power_is_refused():
    raw = load_yaml_file(vehicle_path("prius_gen2"))
    raw["mg2"]["max_power_curve"]["value"]["power_w"][0] = 60000.0
    with pytest.raises(ParameterError, match=r"'mg2.max_power_curve.power_w' = .* must be > 0 and <= 'mg2.max_power_w'"):
        params_from_mapping(raw)

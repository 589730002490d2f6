"""The driver on a step and a ramp, against a point-mass car (m dv/dt = T/r - F_road)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from hybrid_sim.control import kernel as ck
from hybrid_sim.control.driver import DriverParams, driver_arrays

M, R, DT = 1500.0, 0.3, 0.01


def driver(params: DriverParams) -> SimpleNamespace:
    """The driver's arrays (``DK``, ``DX``) for the point-mass car."""
    dk, dx = driver_arrays(params, mass_eq_kg=M, wheel_radius_m=R, dt_s=DT)
    return SimpleNamespace(DK=dk, DX=dx)


def update(d: SimpleNamespace, speed, target, ref, ref_accel):
    """One period of the driver law (kernel.driver_governed, kernel.driver_law) with the road load
    at the governed reference: (wheel torque N·m, hold)."""
    target, ref, ref_accel = ck.driver_governed(d.DK, target, ref, ref_accel)
    wheel_nm, _, hold = ck.driver_law(d.DK, d.DX, speed, target, ref, ref_accel, road(ref))
    return wheel_nm, hold


def road(v):
    return (0.01 * M * 9.81 * np.sign(v) if v else 0.0) + 0.5 * 1.2 * 0.6 * v * abs(v)


def simulate(target, accel, t_end, torque_max=1e9, params=DriverParams(lookahead_s=0.0)):
    d = driver(params)
    v, vs, ts = 0.0, [], []
    for k in range(int(round(t_end / DT))):
        t = k * DT
        wheel_nm, _ = update(d, v, target(t), target(t), accel(t))
        tq = min(wheel_nm, torque_max)
        d.DX[ck.DX_SAT_HIGH] = 1.0 if tq < wheel_nm - 1.0 else 0.0  # reported as the control step does
        for _ in range(10):  # 1 ms plant steps, command held
            v += (tq / R - road(v)) / M * (DT / 10)
        vs.append(v)
        ts.append(t + DT)
    return np.array(ts), np.array(vs), d


def test_step_settles_without_steady_state_error():
    t, v, _ = simulate(lambda t: 10.0, lambda t: 0.0, 60.0)
    assert v.max() < 10.0 * 1.02            # overshoot under 2 %
    assert abs(v[t > 50.0] - 10.0).max() < 0.01   # integral action removes the steady error
    k90 = np.argmax(v > 9.0)
    assert 0.5 < t[k90] < 5.0                # reaches 90 % in a few seconds


def test_ramp_is_followed_with_feedforward():
    ramp = lambda t: min(1.0 * t, 20.0)  # noqa: E731
    acc = lambda t: 1.0 if t < 20.0 else 0.0  # noqa: E731
    t, v, _ = simulate(ramp, acc, 30.0)
    err = np.array([ramp(x) for x in t]) - v
    assert abs(err).max() < 0.05             # feedforward road load + m a: tiny error on the ramp
    assert abs(err[t > 25]).max() < 0.01


def test_ramp_without_feedforward_lags_more():
    """The same ramp with the acceleration feedforward withheld: the error is much larger, which
    shows the feedforward is doing the work in the test above."""
    ramp = lambda t: min(1.0 * t, 20.0)  # noqa: E731
    t, v, _ = simulate(ramp, lambda t: 0.0, 20.0)
    err = np.array([ramp(x) for x in t]) - v
    assert abs(err).max() > 0.3


def test_anti_windup_limits_overshoot_after_saturation():
    # torque limited to 600 N·m: the car cannot follow a step to 20 m/s for a long time
    t, v, d = simulate(lambda t: 20.0, lambda t: 0.0, 60.0, torque_max=600.0)
    assert v.max() < 20.0 * 1.03
    assert abs(d.DX[ck.DX_INTEGRAL]) <= DriverParams().integral_limit_m


def test_hold_at_rest_with_zero_target():
    d = driver(DriverParams())
    wheel_nm, hold = update(d, 0.0, 0.0, 0.0, 0.0)
    assert hold and wheel_nm == 0.0 and d.DX[ck.DX_INTEGRAL] == 0.0


def test_braking_demand():
    d = driver(DriverParams())
    wheel_nm, hold = update(d, 10.0, 8.0, 8.0, -2.0)
    assert wheel_nm < 0.0 and not hold


def test_params_validated():
    with pytest.raises(ValueError, match="kp_per_s"):
        driver(DriverParams(kp_per_s=-1.0))

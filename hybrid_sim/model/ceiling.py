"""The quasi-static launch ceiling of a parameter set: the shortest time from rest to a speed that the
plant's limits allow, whatever the controller (SI units; the method in docs/model.md, "Measured:
performance"). Engine at full load inside MG1's window (M3 = −T_e/(1 + i), eq. 28 at a steady
engine speed), MG2 at what its envelope and the battery leave, the ring-referenced inertia C (eq. 30);
left out, so that it bounds every run from below: the engine start, the spin-up of the engine and
MG1, every controller margin.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .params import Params

ENGINE_SPEEDS = 60  # engine speeds tried across MG1's window at each step
MG2_TORQUES = 401  # MG2 torques tried from 0 to its maximum


class LaunchCeiling(NamedTuple):
    """What :func:`launch_ceiling` found."""

    time_s: float  # from rest to the speed, s
    mean_wheel_power_w: float  # tractive power at the wheels averaged over that time, W


def wheel_force_ceiling_n(p: Params, speed_mps: float) -> float:
    """The most tractive force at the wheels, N, the plant's limits allow at this forward speed
    (before the road load): engine at full load at its best speed in MG1's window, MG2 at what its
    envelope and the battery leave, the transaxle's losses taken off."""
    g, e, m1, m2, b = p.gear, p.engine, p.mg1, p.mg2, p.battery
    i, k, it, r = g.i, g.mg2_ratio, g.final_ratio, p.vehicle.wheel_radius_m
    w_ring = speed_mps * it / r
    w_lo = max(e.min_running_speed_rad_s, e.firing_speed_rad_s)
    w_hi = min(e.max_speed_rad_s, (m1.max_speed_rad_s + i * w_ring) / (1.0 + i))
    w_engine = np.linspace(w_lo, max(w_lo, w_hi), ENGINE_SPEEDS)
    w_sun = (1.0 + i) * w_engine - i * w_ring
    mg1_lo, _ = m1.torque_limits_nm(w_sun)
    t_engine = np.minimum([e.max_torque_nm(float(w)) for w in w_engine], -(1.0 + i) * mg1_lo)
    m3 = -t_engine / (1.0 + i)
    spare_w = b.max_discharge_power_w - b.aux_load_w - np.asarray(m1.electric_power_w(w_sun, m3))
    w_mg2 = k * w_ring
    t2 = np.linspace(0.0, min(m2.max_torque_nm, m2.torque_limits_nm(w_mg2)[1]), MG2_TORQUES)
    p2 = np.asarray(m2.electric_power_w(np.full_like(t2, w_mg2), t2))  # increasing in T2
    n_usable = np.searchsorted(p2, spare_w, side="right")
    t_mg2 = np.where(n_usable > 0, t2[np.maximum(n_usable - 1, 0)], 0.0)
    ring_nm = (k * t_mg2 - i * m3) * g.transaxle_mesh_efficiency - g.transaxle_spin_loss_nm_per_rad_s * w_ring
    return float(np.max(ring_nm)) * it / r


def launch_ceiling(p: Params, speed_mps: float, dt_s: float = 0.01, max_time_s: float = 300.0) -> LaunchCeiling:
    """Seconds from rest to ``speed_mps`` (forward) on a level road for parameter set ``p`` as given
    (pass ``acceleration_test_params(p)`` for the acceleration test mass), integrated with step
    ``dt_s`` (explicit Euler; the last step ends at the speed), and the mean tractive power at the
    wheels, W. Raises ValueError when the plant does not reach the speed within ``max_time_s``
    (near its top speed the acceleration only tends to zero)."""
    if not (speed_mps > 0.0 and dt_s > 0.0 and max_time_s > 0.0):
        raise ValueError(f"launch_ceiling: speed_mps, dt_s and max_time_s must be > 0, got {speed_mps!r}, {dt_s!r}, "
                         f"{max_time_s!r}")
    it, r = p.gear.final_ratio, p.vehicle.wheel_radius_m
    m_eq = p.mass.c * it * it / (r * r)
    v, t, work = 0.0, 0.0, 0.0
    while True:
        force = wheel_force_ceiling_n(p, v)
        accel = (force - p.vehicle.road_load_n(v)) / m_eq
        if accel <= 0.0 or t > max_time_s:
            raise ValueError(f"launch_ceiling: the plant does not exceed {v:.2f} m/s in {t:.0f} s (asked {speed_mps} m/s)")
        step = min(dt_s, (speed_mps - v) / accel)
        work += force * (v + 0.5 * accel * step) * step
        v += accel * step
        t += step
        if v >= speed_mps * (1.0 - 1e-12):
            return LaunchCeiling(t, work / t)

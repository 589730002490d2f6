"""The driver model: feedforward + PI on the speed trace, giving the signed wheel torque demand
(N·m at the axle), with conditional integration and a speed governor at the vehicle's published top
speed (docs/control.md, "Driver").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hybrid_sim.control import kernel as ck


@dataclass(frozen=True)
class DriverParams:
    """Driver gains and limits (declared parameters; defaults assumed/calibrated)."""

    kp_per_s: float = 1.2            # proportional gain on speed error, (m/s²)/(m/s)
    ki_per_s2: float = 0.15          # integral gain, (m/s²)/(m)
    integral_limit_m: float = 3.0    # clamp on the integrated speed error, m
    integral_zone_mps: float = 1.0   # integrate only while |error| is below this (no windup on steps)
    lookahead_s: float = 0.15        # the target is read this far ahead (compensates the lag)
    stop_speed_mps: float = 0.05     # below this with a zero target the car is held at rest
    hold_brake_nm: float = 1500.0    # brake torque holding the car at rest, N·m at the wheels (assumed)

    def validate(self) -> None:
        for name in ("kp_per_s", "ki_per_s2", "integral_limit_m", "integral_zone_mps", "lookahead_s", "stop_speed_mps", "hold_brake_nm"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"driver parameter {name} must be finite and >= 0, got {v!r}")


def driver_arrays(params: DriverParams, *, mass_eq_kg: float, wheel_radius_m: float, dt_s: float,
                  speed_limit_mps: float = math.inf):
    """(DK, DX) of the speed-trace follower for one control period ``dt_s``: the parameters and the
    car's facts in :mod:`hybrid_sim.control.kernel`'s layout, the state (integral, saturation flags)
    zeroed; the law is ``kernel.driver_governed`` and ``kernel.driver_law``. ``speed_limit_mps``: the
    forward speed governor, m/s (``vehicle.max_speed_mps``)."""
    params.validate()
    return (ck.fields_array(params, ck.DRIVER_FIELDS, mass_eq_kg, wheel_radius_m, dt_s, speed_limit_mps),
            ck.as_array([0.0] * ck.N_DX))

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


class Driver:
    """Speed-trace follower for one control period ``dt_s``. The arithmetic is
    :mod:`hybrid_sim.control.kernel`'s (``driver_governed``, ``driver_law``); ``DK`` holds the
    parameters, ``DX`` the state (integral, saturation flags)."""

    def __init__(self, params: DriverParams, *, mass_eq_kg: float, wheel_radius_m: float, dt_s: float,
                 speed_limit_mps: float = math.inf) -> None:
        """``speed_limit_mps``: the forward speed governor, m/s (``vehicle.max_speed_mps``)."""
        params.validate()
        self.DK = ck.fields_array(params, ck.DRIVER_FIELDS, mass_eq_kg, wheel_radius_m, dt_s, speed_limit_mps)
        self.DX = ck.as_array([0.0] * ck.N_DX)

    @property
    def saturated_high(self) -> bool:
        """The powertrain could not deliver the last demand (reported by the allocation)."""
        return self.DX[ck.DX_SAT_HIGH] != 0.0

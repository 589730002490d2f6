"""The supervisor's parameters: the regime thresholds, each an enter/exit pair (hysteresis), and the
minimum dwell of discretionary switches; the supervisor itself is ``kernel.next_regime``, a pure
function (docs/control.md, "Supervisor").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from hybrid_sim.control import kernel as ck

KMH = 1.0 / 3.6


@dataclass(frozen=True)
class SupervisorParams:
    """Regime thresholds. Speeds m/s, powers W, SOC fraction, times s.

    Defaults: the engine start speed is the paper's 50-60 km/h (enter 55 km/h, leave below
    45 km/h), applied only with ``engine_speed_rule`` (off by default: the engine starts and stops
    on the power request and the SOC); the rest are assumed and calibrated on the shipped cycles
    (docs/control.md).
    """

    engine_start_speed_mps: float = 55.0 * KMH     # paper: 50-60 km/h
    engine_stop_speed_mps: float = 45.0 * KMH
    engine_start_power_w: float = 9000.0            # engine starts when asked for this much
    engine_stop_power_w: float = 4000.0
    soc_start: float = 0.50                         # engine starts below this SOC ...
    soc_stop: float = 0.56                          # ... and may stop again only above this one
    strategy_soc_floor: float = 0.45                # with a strategy's own on/off decision (ecms, dp):
                                                    # the engine runs below this SOC whatever it says
    engine_start_timeout_s: float = 3.0             # give up cranking and retry after this
    mg1_lock_speed_mps: float = 105.0 * KMH        # constant high speed: lock MG1 above ...
    mg1_unlock_speed_mps: float = 98.0 * KMH       # ... and release below
    mg1_lock_max_accel_mps2: float = 0.15           # "constant": |trace acceleration| below this
    mg1_lock_max_torque_fraction: float = 0.85      # the locked engine torque must stay below this
                                                    # fraction of its full load
    max_power_enter_w: float = 45000.0              # maximum power above this engine request ...
    max_power_exit_w: float = 32000.0               # ... and back to power split below this
    regen_enter_torque_nm: float = -60.0            # braking demand below this wheel torque ...
    regen_exit_torque_nm: float = 60.0              # ... and propulsion again above this one
    regen_min_dwell_s: float = 1.0                  # regen lasts at least this (MG2 serves small
                                                    # propulsion demands meanwhile)
    start_abort_torque_nm: float = -300.0           # an engine start is abandoned only for braking
                                                    # harder than this
    reverse_speed_mps: float = -0.05                # a target below this is a reverse manoeuvre
    min_dwell_s: float = 2.0
    engine_speed_rule: bool = False                 # the paper's speed rule: the engine also starts above
                                                    # engine_start_speed_mps and runs on down to
                                                    # engine_stop_speed_mps (off: on power and SOC only;
                                                    # docs/control.md, "Ratio to the floor")

    def validate(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not math.isfinite(v):
                raise ValueError(f"supervisor parameter {f.name} must be finite, got {v!r}")
        pairs = [
            ("engine_stop_speed_mps", "engine_start_speed_mps"),
            ("engine_stop_power_w", "engine_start_power_w"),
            ("soc_start", "soc_stop"),
            ("mg1_unlock_speed_mps", "mg1_lock_speed_mps"),
            ("max_power_exit_w", "max_power_enter_w"),
            ("regen_enter_torque_nm", "regen_exit_torque_nm"),
        ]
        for lo, hi in pairs:
            if not getattr(self, lo) < getattr(self, hi):
                raise ValueError(f"supervisor parameter {lo} must be below {hi} (hysteresis)")
        if self.start_abort_torque_nm > self.regen_enter_torque_nm:
            raise ValueError("supervisor parameter start_abort_torque_nm must be at or below regen_enter_torque_nm")
        if self.min_dwell_s < 0 or self.regen_min_dwell_s < 0 or self.engine_start_timeout_s <= 0:
            raise ValueError("supervisor parameters min_dwell_s >= 0 and engine_start_timeout_s > 0 required")


def supervisor_array(sp: SupervisorParams, p):
    """The supervisor's parameters and the plant facts it reads of parameter set ``p`` (the firing
    speed, rad/s; the carrier/ring speed ratio with the sun locked, i/(1+i); MG2's ratio) in
    :mod:`hybrid_sim.control.kernel`'s ``VK`` layout."""
    g = p.gear
    return ck.fields_array(sp, ck.SUPERVISOR_FIELDS, p.engine.firing_speed_rad_s, g.i / (1.0 + g.i), g.mg2_ratio)

"""The supervisor: chooses the regime from vehicle speed, driver demand, SOC and engine state.

``next_regime(current, observation, demand, params, dwell_s)`` is a pure function: same inputs, same
regime. Hysteresis: every threshold comes as an enter/exit pair. Minimum dwell: discretionary switches
(engine on/off, MG1 lock, maximum power) wait until the current regime has lasted ``min_dwell_s``;
safety and event switches (braking, reverse, the end of an engine start) do not wait.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import NamedTuple

from hybrid_sim.control.observation import Observation
from hybrid_sim.control.regimes import ENGINE_ON, Regime

KMH = 1.0 / 3.6


class Demand(NamedTuple):  # immutable; built every control period (cheaper than a frozen dataclass)
    """What the driver and the energy manager ask for at one control instant (SI units)."""

    target_speed_mps: float
    ref_accel_mps2: float
    wheel_torque_nm: float          # signed, at the wheels; negative = braking forward motion
    wheel_power_w: float            # wheel_torque × wheel speed (negative when braking)
    engine_power_request_w: float   # wheel power (if positive) + charge power + losses estimate
    full_demand: bool = False       # the driver's pedal is floored (0-100 scenario)
    engine_wanted: bool | None = None  # the strategy's on/off decision (None: the speed/power/SOC rules)


@dataclass(frozen=True)
class SupervisorParams:
    """Regime thresholds. Speeds m/s, powers W, SOC fraction, times s.

    Defaults: the engine start speed is the paper's 50-60 km/h (enter 55 km/h, leave below
    45 km/h); the rest are assumed and calibrated on the shipped cycles (docs/control.md).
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


@dataclass(frozen=True)
class PlantFacts:
    """The few plant figures the supervisor needs (from the parameter set)."""

    firing_speed_rad_s: float
    lock_ratio: float            # carrier speed / ring speed with the sun locked: i / (1 + i)
    mg2_ratio: float             # MG2 shaft / ring
    engine_max_torque: object    # callable omega -> N·m


def engine_needed(obs: Observation, demand: Demand, sp: SupervisorParams, *, engine_on: bool) -> bool:
    """Start (engine off) / keep running (engine on) conditions, with hysteresis."""
    v = obs.speed_mps
    if demand.engine_wanted is not None:  # the strategy decides; a low SOC still starts the engine
        return demand.engine_wanted or obs.soc < sp.strategy_soc_floor
    if engine_on:
        return v >= sp.engine_stop_speed_mps or demand.engine_power_request_w >= sp.engine_stop_power_w or obs.soc < sp.soc_stop
    return v > sp.engine_start_speed_mps or demand.engine_power_request_w > sp.engine_start_power_w or obs.soc < sp.soc_start


def _lock_ok(obs: Observation, demand: Demand, sp: SupervisorParams, pf: PlantFacts, *, locked: bool) -> bool:
    v = obs.speed_mps
    if v < (sp.mg1_unlock_speed_mps if locked else sp.mg1_lock_speed_mps):
        return False
    if abs(demand.ref_accel_mps2) > sp.mg1_lock_max_accel_mps2 * (2.0 if locked else 1.0):
        return False
    omega_e = obs.omega_mg2 / pf.mg2_ratio * pf.lock_ratio
    if omega_e <= 0.0:
        return False
    t_req = max(0.0, demand.engine_power_request_w) / omega_e
    return t_req <= sp.mg1_lock_max_torque_fraction * pf.engine_max_torque(omega_e)


def next_regime(
    current: Regime,
    obs: Observation,
    demand: Demand,
    params: tuple[SupervisorParams, PlantFacts],
    dwell_s: float,
) -> Regime:
    """The regime for the next control period. ``dwell_s``: time spent in ``current`` so far."""
    sp, pf = params
    dwell_ok = dwell_s >= sp.min_dwell_s
    v = obs.speed_mps
    braking = demand.wheel_torque_nm < sp.regen_enter_torque_nm and v > 0.0
    propelling = demand.wheel_torque_nm > sp.regen_exit_torque_nm
    engine_spinning = obs.omega_engine >= pf.firing_speed_rad_s

    # reverse manoeuvre: target backwards, or rolling backwards
    if demand.target_speed_mps < sp.reverse_speed_mps or (current is Regime.REVERSE and (v < -0.05 or demand.target_speed_mps < 0.0)):
        return Regime.REVERSE
    if current is Regime.REVERSE:
        return Regime.EV_LAUNCH

    if current is Regime.ENGINE_START:
        if demand.wheel_torque_nm < sp.start_abort_torque_nm and v > 0.0:
            return Regime.REGEN_BRAKING
        if engine_spinning:
            return Regime.MAX_POWER if demand.full_demand or demand.engine_power_request_w > sp.max_power_enter_w else Regime.POWER_SPLIT
        if dwell_s >= sp.engine_start_timeout_s:
            return Regime.EV_LAUNCH
        return Regime.ENGINE_START

    if current in ENGINE_ON:
        if braking:
            return Regime.REGEN_BRAKING
        if not engine_needed(obs, demand, sp, engine_on=True) and dwell_ok:
            return Regime.EV_LAUNCH
        if current is Regime.MAX_POWER:
            if demand.full_demand or demand.engine_power_request_w >= sp.max_power_exit_w or not dwell_ok:
                return Regime.MAX_POWER
            return Regime.POWER_SPLIT
        if demand.full_demand or demand.engine_power_request_w > sp.max_power_enter_w:
            return Regime.MAX_POWER  # no dwell: the driver wants power now
        if current is Regime.MG1_LOCKED:
            if _lock_ok(obs, demand, sp, pf, locked=True) or not dwell_ok:
                return Regime.MG1_LOCKED
            return Regime.POWER_SPLIT
        if dwell_ok and _lock_ok(obs, demand, sp, pf, locked=False):
            return Regime.MG1_LOCKED
        return Regime.POWER_SPLIT

    if current is Regime.REGEN_BRAKING:
        if not propelling or (dwell_s < sp.regen_min_dwell_s and v > 0.5):
            return Regime.REGEN_BRAKING if v > 0.0 or demand.target_speed_mps > 0.0 else Regime.EV_LAUNCH
        if engine_needed(obs, demand, sp, engine_on=engine_spinning):
            return Regime.POWER_SPLIT if engine_spinning else Regime.ENGINE_START
        return Regime.EV_LAUNCH

    # EV_LAUNCH
    if braking and v > 0.5:
        return Regime.REGEN_BRAKING
    if (dwell_ok or demand.full_demand) and engine_needed(obs, demand, sp, engine_on=False) and not braking:
        return Regime.ENGINE_START
    return Regime.EV_LAUNCH

"""What the controller sees, built by pure functions from the fields the topics carry, the same in
the lockstep graph and headless runs (docs/control.md, "Observation: identical ROS and headless runs").
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from hybrid_sim.interface.decoder import stamp_ns_of
from hybrid_sim.interface.topics import JOINT_NAMES


_FLOAT32 = struct.Struct("f")


def f32(x: float) -> float:
    """``x`` rounded to the nearest float32, as a Python float (what a float32 message field holds)."""
    try:
        return _FLOAT32.unpack(_FLOAT32.pack(x))[0]  # the same rounding as numpy, 3x cheaper
    except OverflowError:  # finite beyond float32's range: numpy's answer (inf)
        with np.errstate(over="ignore"):
            return float(np.float32(x))


_JOINT_INDEX = tuple(range(len(JOINT_NAMES)))


class Observation(NamedTuple):  # immutable; built every control period (cheaper than a frozen dataclass)
    """State of the powertrain at one control instant (SI units).

    Speeds in rad/s, torques (applied efforts) in N·m, ``speed_mps`` = ``omega_wheel`` × wheel
    rolling radius, ``soc`` 0..1, battery current positive when discharging (the sign of the model;
    the BatteryState message carries the opposite sign).
    """

    stamp_ns: int
    omega_engine: float
    omega_planet: float
    omega_mg1: float
    omega_mg2: float
    omega_wheel: float
    engine_nm: float
    mg1_nm: float
    mg2_nm: float
    brake_nm: float
    speed_mps: float
    soc: float
    battery_voltage_v: float
    battery_current_a: float

    @property
    def t_s(self) -> float:
        return self.stamp_ns * 1e-9


def observation_from_fields(
    *,
    stamp_ns: int,
    names: Sequence[str],
    velocity: Sequence[float],
    effort: Sequence[float],
    percentage: float,
    voltage: float,
    current: float,
    wheel_radius_m: float,
) -> Observation:
    """Build the observation from a JointState (names, velocity, effort) and a BatteryState
    (``percentage`` = SOC 0..1, ``voltage`` V, ``current`` A negative when discharging, as the
    message defines it). Battery fields are rounded to float32 here whatever their source."""
    if tuple(names) == JOINT_NAMES:  # the powertrain's order
        i_engine, i_planet, i_mg1, i_mg2, i_wheel = _JOINT_INDEX
    else:
        idx = {n: k for k, n in enumerate(names)}
        missing = [n for n in JOINT_NAMES if n not in idx]
        if missing:
            raise ValueError(f"joint_states lacks joint(s) {', '.join(missing)}")
        i_engine, i_planet, i_mg1, i_mg2, i_wheel = (idx[n] for n in JOINT_NAMES)
    n_effort = len(effort)  # a JointState may leave effort empty (or short): 0 N·m
    omega_wheel = float(velocity[i_wheel])
    return Observation(
        stamp_ns=int(stamp_ns),
        omega_engine=float(velocity[i_engine]),
        omega_planet=float(velocity[i_planet]),
        omega_mg1=float(velocity[i_mg1]),
        omega_mg2=float(velocity[i_mg2]),
        omega_wheel=omega_wheel,
        engine_nm=float(effort[i_engine]) if i_engine < n_effort else 0.0,
        mg1_nm=float(effort[i_mg1]) if i_mg1 < n_effort else 0.0,
        mg2_nm=float(effort[i_mg2]) if i_mg2 < n_effort else 0.0,
        brake_nm=float(effort[i_wheel]) if i_wheel < n_effort else 0.0,
        speed_mps=omega_wheel * wheel_radius_m,
        soc=f32(percentage),
        battery_voltage_v=f32(voltage),
        battery_current_a=-f32(current),
    )


def _get(msg, name: str):
    return msg[name] if isinstance(msg, dict) else getattr(msg, name)


def observation_from_messages(joint_states, battery, wheel_radius_m: float) -> Observation:
    """Build the observation from a JointState and a BatteryState with the same stamp, given as
    rclpy messages or as the plain dicts of ``hybrid_sim.interface.messages.joint_state_message`` and
    ``battery_message`` (the headless runner). Raises ValueError if the stamps differ."""
    stamp_ns = stamp_ns_of(_get(_get(joint_states, "header"), "stamp"))
    battery_ns = stamp_ns_of(_get(_get(battery, "header"), "stamp"))
    if battery_ns != stamp_ns:
        raise ValueError(f"joint_states stamp {stamp_ns} ns differs from battery stamp {battery_ns} ns")
    return observation_from_fields(
        stamp_ns=stamp_ns,
        names=_get(joint_states, "name"),
        velocity=_get(joint_states, "velocity"),
        effort=_get(joint_states, "effort"),
        percentage=float(_get(battery, "percentage")),
        voltage=float(_get(battery, "voltage")),
        current=float(_get(battery, "current")),
        wheel_radius_m=wheel_radius_m,
    )

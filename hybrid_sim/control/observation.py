"""What the controller sees: built by a pure function from the fields the topics carry.

The lockstep ROS run and the headless run must give identical command sequences, so both build the
observation the same way: shaft speeds and efforts as float64 (JointState), battery fields rounded
to float32 exactly as ``sensor_msgs/BatteryState`` carries them, and the time from the integer
nanosecond stamp.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hybrid_sim.topics import JOINT_NAMES


def f32(x: float) -> float:
    """``x`` rounded to the nearest float32, as a Python float (what a float32 message field holds)."""
    return float(np.float32(x))


def stamp_ns_from_seconds(t_s: float) -> int:
    """Integer nanoseconds of a sim time in seconds (rounded, as the powertrain stamps its messages)."""
    return int(round(t_s * 1e9))


@dataclass(frozen=True)
class Observation:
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
    idx = {n: k for k, n in enumerate(names)}
    missing = [n for n in JOINT_NAMES if n not in idx]
    if missing:
        raise ValueError(f"joint_states lacks joint(s) {', '.join(missing)}")
    vel = {n: float(velocity[idx[n]]) for n in JOINT_NAMES}
    eff = {n: float(effort[idx[n]]) if len(effort) > idx[n] else 0.0 for n in JOINT_NAMES}
    return Observation(
        stamp_ns=int(stamp_ns),
        omega_engine=vel["engine"],
        omega_planet=vel["planet"],
        omega_mg1=vel["mg1"],
        omega_mg2=vel["mg2"],
        omega_wheel=vel["wheel"],
        engine_nm=eff["engine"],
        mg1_nm=eff["mg1"],
        mg2_nm=eff["mg2"],
        brake_nm=eff["wheel"],
        speed_mps=vel["wheel"] * wheel_radius_m,
        soc=f32(percentage),
        battery_voltage_v=f32(voltage),
        battery_current_a=-f32(current),
    )


def _get(msg, name: str):
    return msg[name] if isinstance(msg, dict) else getattr(msg, name)


def _stamp_ns(msg) -> int:
    st = _get(_get(msg, "header"), "stamp")
    return int(_get(st, "sec")) * 1_000_000_000 + int(_get(st, "nanosec"))


def observation_from_messages(joint_states, battery, wheel_radius_m: float) -> Observation:
    """Build the observation from a JointState and a BatteryState with the same stamp, given as
    rclpy messages or as the plain dicts of ``hybrid_sim.messages.state_messages`` (the headless
    runner). Raises ValueError if the stamps differ."""
    stamp_ns = _stamp_ns(joint_states)
    if _stamp_ns(battery) != stamp_ns:
        raise ValueError(f"joint_states stamp {stamp_ns} ns differs from battery stamp {_stamp_ns(battery)} ns")
    return observation_from_fields(
        stamp_ns=stamp_ns,
        names=list(_get(joint_states, "name")),
        velocity=list(_get(joint_states, "velocity")),
        effort=list(_get(joint_states, "effort")),
        percentage=float(_get(battery, "percentage")),
        voltage=float(_get(battery, "voltage")),
        current=float(_get(battery, "current")),
        wheel_radius_m=wheel_radius_m,
    )

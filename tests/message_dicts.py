"""Test helper: the topic contract's messages as rosidl-shaped dicts, from the values of
:mod:`hybrid_sim.interface.messages` (the reference the encoder's bytes are compared with, through
rosbags and rclpy), beside the two the package itself builds (joint_state_message, battery_message).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from hybrid_sim.interface import topics
from hybrid_sim.interface.messages import (
    HARDWARE_ID,
    ODOM_CHILD_FRAME,
    ODOM_FRAME,
    POWERTRAIN_FRAME,
    battery_message,
    command_efforts,
    diagnostic_statuses,
    fuel_vector,
    joint_state_message,
    ledger_arrays,
    stamp,
)

_ZERO_COV = [0.0] * 36


def _header(stamp_ns: int, frame_id: str = POWERTRAIN_FRAME) -> dict[str, Any]:
    return {"stamp": stamp(stamp_ns), "frame_id": frame_id}


def _vec(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> dict[str, float]:
    return {"x": float(x), "y": float(y), "z": float(z)}


def odometry_message(state, stamp_ns: int) -> dict[str, Any]:
    return {
        "header": _header(stamp_ns, ODOM_FRAME),
        "child_frame_id": ODOM_CHILD_FRAME,
        "pose": {
            "pose": {"position": _vec(state.distance_m), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
            "covariance": list(_ZERO_COV),
        },
        "twist": {"twist": {"linear": _vec(state.speed_mps), "angular": _vec()}, "covariance": list(_ZERO_COV)},
    }


def fuel_message(state, params, stamp_ns: int) -> dict[str, Any]:
    x, y, z = fuel_vector(state, params)
    return {"header": _header(stamp_ns), "vector": {"x": x, "y": y, "z": z}}


def ledger_message(state, stamp_ns: int) -> dict[str, Any]:
    names, values = ledger_arrays(state)
    return {"header": _header(stamp_ns), "name": names, "position": values, "velocity": [], "effort": []}


def diagnostics_message(state, stamp_ns: int, diagnostics: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """DiagnosticArray of ``diagnostic_statuses`` (``diagnostics``: the producer's loop statistics)."""
    return {
        "header": _header(stamp_ns),
        "status": [
            {"level": int(level), "name": name, "message": message, "hardware_id": HARDWARE_ID,
             "values": [{"key": k, "value": v} for k, v in values]}
            for level, name, message, values in diagnostic_statuses(state, diagnostics)
        ],
    }


def state_messages(state, params, stamp_ns: int, diagnostics: Mapping[str, Any] | None = None) -> dict[str, dict[str, Any]]:
    """The powertrain state topics of one state as dicts, in the publication order (docs/topics.md)."""
    return {
        topics.BATTERY: battery_message(state, params, stamp_ns),
        topics.ODOMETRY: odometry_message(state, stamp_ns),
        topics.FUEL: fuel_message(state, params, stamp_ns),
        topics.LEDGER: ledger_message(state, stamp_ns),
        topics.DIAGNOSTICS: diagnostics_message(state, stamp_ns, diagnostics),
        topics.JOINT_STATES: joint_state_message(state, stamp_ns),
    }


def clock_message(stamp_ns: int) -> dict[str, Any]:
    """``rosgraph_msgs/Clock`` as a dict."""
    return {"clock": stamp(stamp_ns)}


def command_message(cmd, stamp_ns: int) -> dict[str, Any]:
    """sensor_msgs/JointState on /powertrain/torque_cmd."""
    return {"header": _header(stamp_ns), "name": list(topics.COMMAND_NAMES), "position": [], "velocity": [],
            "effort": command_efforts(cmd)}


def regime_message(out) -> dict[str, Any]:
    """std_msgs/String on /controller/regime."""
    return {"data": out.regime.value}


def target_speed_message(out, stamp_ns: int) -> dict[str, Any]:
    """geometry_msgs/TwistStamped on /controller/target_speed: twist.linear.x = target speed, m/s."""
    return {"header": _header(stamp_ns), "twist": {"linear": _vec(out.target_speed_mps), "angular": _vec()}}


def demand_message(out, stamp_ns: int) -> dict[str, Any]:
    """geometry_msgs/WrenchStamped on /controller/demand: wrench.torque.y = wheel torque demand
    (N·m at the axle, signed), wrench.force.x = friction brake demand (N·m at the wheels, >= 0)."""
    return {"header": _header(stamp_ns),
            "wrench": {"force": _vec(out.friction_brake_demand_nm), "torque": _vec(0.0, out.wheel_torque_demand_nm)}}

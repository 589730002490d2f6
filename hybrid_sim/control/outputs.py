"""The controller's messages as plain dicts (shape of the rosidl messages), shared by the ROS node
and the headless runner so that live and headless bags carry the same payloads. Pure (no rclpy)."""

from __future__ import annotations

from typing import Any

from hybrid_sim.control.controller import ControllerOutput


def _header(stamp_ns: int) -> dict[str, Any]:
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return {"stamp": {"sec": sec, "nanosec": nanosec}, "frame_id": ""}


def _vec(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> dict[str, float]:
    return {"x": float(x), "y": float(y), "z": float(z)}


COMMAND_ORDER: tuple[str, ...] = ("engine", "mg1", "mg2", "brake", "mg1_lock")


def command_efforts(cmd) -> list[float]:
    """Efforts of ``/powertrain/torque_cmd`` in the order of COMMAND_ORDER (N·m; mg1_lock 1.0/0.0)."""
    return [float(cmd.engine_nm), float(cmd.mg1_nm), float(cmd.mg2_nm), float(cmd.brake_nm), 1.0 if cmd.mg1_lock else 0.0]


def command_message(cmd, stamp_ns: int) -> dict[str, Any]:
    """sensor_msgs/JointState on /powertrain/torque_cmd, stamped with the state it answers."""
    return {"header": _header(stamp_ns), "name": list(COMMAND_ORDER), "position": [], "velocity": [],
            "effort": command_efforts(cmd)}


def regime_message(out: ControllerOutput) -> dict[str, Any]:
    """std_msgs/String on /controller/regime."""
    return {"data": out.regime.value}


def target_speed_message(out: ControllerOutput, stamp_ns: int) -> dict[str, Any]:
    """geometry_msgs/TwistStamped on /controller/target_speed: twist.linear.x = target speed, m/s."""
    return {"header": _header(stamp_ns), "twist": {"linear": _vec(out.target_speed_mps), "angular": _vec()}}


def demand_message(out: ControllerOutput, stamp_ns: int) -> dict[str, Any]:
    """geometry_msgs/WrenchStamped on /controller/demand: wrench.torque.y = wheel torque demand
    (N·m at the axle, signed), wrench.force.x = friction brake demand (N·m at the wheels, >= 0)."""
    return {"header": _header(stamp_ns),
            "wrench": {"force": _vec(out.friction_brake_demand_nm), "torque": _vec(0.0, out.wheel_torque_demand_nm)}}

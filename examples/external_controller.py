#!/usr/bin/env python3
"""A minimal external controller for the hybrid_sim powertrain node (run ours with it off).

It answers every ``/powertrain/joint_states`` with a ``/powertrain/torque_cmd`` stamped with that
state's stamp (the lockstep contract), driving the car electrically with MG2 towards a target speed
(P control on the wheel speed); engine and MG1 stay at zero torque. Run it isolated, with the
powertrain in lockstep mode::

    powertrain --ros-args -p mode:=lockstep &
    python examples/external_controller.py --target 5.0 --duration 20 --wheel-radius 0.297 --ratio 4.113
"""

import argparse
import sys

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import BatteryState, JointState

QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class External(Node):
    def __init__(self, a):
        super().__init__("external_controller")
        self.a, self.done, self.speed, self.soc = a, False, 0.0, float("nan")
        self.pub = self.create_publisher(JointState, "/powertrain/torque_cmd", QOS)
        self.create_subscription(JointState, "/powertrain/joint_states", self.on_state, QOS)
        self.create_subscription(BatteryState, "/powertrain/battery", self.on_battery, QOS)

    def on_battery(self, msg):
        self.soc = msg.percentage  # SOC 0..1 (the powertrain publishes it before joint_states)

    def on_state(self, msg):
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.speed = msg.velocity[msg.name.index("wheel")] * self.a.wheel_radius
        force = 1500.0 * 1.0 * (self.a.target - self.speed) + 150.0  # N: P control + road load
        mg2 = max(-150.0, min(150.0, force * self.a.wheel_radius / self.a.ratio))  # N·m at MG2
        cmd = JointState(name=["engine", "mg1", "mg2", "brake"], effort=[0.0, 0.0, mg2, 0.0])
        cmd.header.stamp = msg.header.stamp  # answer this state
        self.pub.publish(cmd)
        self.done = t >= self.a.duration


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--target", type=float, default=5.0, help="target speed, m/s")
    p.add_argument("--duration", type=float, default=20.0, help="sim seconds to run")
    p.add_argument("--wheel-radius", type=float, default=0.297, help="rolling radius, m")
    p.add_argument("--ratio", type=float, default=4.113, help="MG2 shaft to wheel ratio")
    args = p.parse_args(rclpy.utilities.remove_ros_args(sys.argv)[1:])
    rclpy.init()
    node = External(args)
    try:
        while rclpy.ok() and not node.done:
            rclpy.spin_once(node, timeout_sec=0.5)
        print(f"external_controller: done, speed {node.speed:.3f} m/s, SOC {node.soc:.4f}", flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()

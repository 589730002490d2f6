"""RecorderNode.drain: what is still queued in the subscriptions when the spin stops (the recorder's
main() calls it after SIGINT/SIGTERM, before finishing the bag) is recorded, in order, with its
stamps. In-process: the recorder node is never spun, so every message waits in its reader queue."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from hybrid_sim.interface import topics as T
from hybrid_sim.bag.reader import iter_messages

pytestmark = pytest.mark.ros

N = 300


def test_drain_records_every_queued_message_in_order(ros_isolated, tmp_path: Path) -> None:
    import rclpy
    from rclpy.context import Context
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from hybrid_sim.nodes import qos
    from hybrid_sim.nodes.recorder_node import RecorderNode

    ctx = Context()
    rclpy.init(context=ctx, args=["--ros-args", "-p", f"bag_dir:={tmp_path}", "-p", "name:=drain",
                                  "-p", f"topics:=['{T.JOINT_STATES}']"])
    rec = pub_node = None
    try:
        rec = RecorderNode(context=ctx)
        pub_node = rclpy.create_node("drain_publisher", context=ctx)
        pub = pub_node.create_publisher(JointState, T.JOINT_STATES, qos.STATE)
        deadline = time.monotonic() + 15.0
        while pub.get_subscription_count() < 1:
            assert time.monotonic() < deadline, "the recorder's subscription did not match"
            time.sleep(0.05)
        sent = []
        for k in range(N):
            m = JointState()
            m.header.stamp.sec, m.header.stamp.nanosec = 7, k
            m.name = ["engine"]
            m.position = [float(k)]
            sent.append(serialize_message(m))
            pub.publish(sent[-1])
        time.sleep(0.5)  # delivered into the recorder's reader queue; nothing spins the recorder
        assert rec.received == 0
        assert rec.drain() == N
        assert rec.received == N and rec.dropped == 0
        assert rec.drain() == 0  # nothing left
        rec.close()
        read = list(iter_messages(tmp_path / "drain", decode=False))
        assert len(read) == N
        for m, data in zip(read, sent):
            assert m.data[:len(data)] == data and not any(m.data[len(data):])  # (DDS may pad to 4 bytes)
        assert [m.publish_time_ns for m in read] == [7_000_000_000 + k for k in range(N)]
    finally:
        if pub_node is not None:
            pub_node.destroy_node()
        if rec is not None:
            rec.close()
            rec.destroy_node()
        rclpy.try_shutdown(context=ctx)

"""The recorder's source-time read from raw CDR (``_StampReader``): the leading
``builtin_interfaces/Time`` (:func:`hybrid_sim.interface.decoder.source_stamp_ns`, tested in
tests/interface/test_decoder.py) equals rclpy's deserialization; other representations go through
rclpy; a malformed message or a type without a stamp gives None (the recorder then uses the receive
time). No ROS context needed (no rclpy.init)."""

from __future__ import annotations

import random
import struct

import pytest

pytest.importorskip("rclpy")

from builtin_interfaces.msg import Time  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from hybrid_sim.nodes.recorder_node import _StampReader  # noqa: E402

JOINT_STATE, CLOCK = "sensor_msgs/msg/JointState", "rosgraph_msgs/msg/Clock"


def test_little_endian_stamp_equals_rclpy_for_stamped_and_clock_types() -> None:
    rng = random.Random(7)
    js, clock = _StampReader(JOINT_STATE), _StampReader(CLOCK)
    for _ in range(500):
        sec, nsec = rng.randrange(0, 2**31), rng.randrange(0, 10**9)
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
        m.header.frame_id = "x" * rng.randrange(0, 9)
        m.name = ["engine"]
        m.position = [rng.random()]
        data = serialize_message(m)
        assert data[:2] == b"\x00\x01"  # what rclpy/Fast DDS write: CDR little-endian
        assert js(data) == sec * 1_000_000_000 + nsec
        c = Clock()
        c.clock.sec, c.clock.nanosec = sec, nsec
        assert clock(serialize_message(c)) == sec * 1_000_000_000 + nsec


def test_cdr2_negative_and_unknown_representations_and_unstamped_types() -> None:
    reader = _StampReader(JOINT_STATE)
    assert reader(b"\x00\x07\x00\x00" + struct.pack("<iI", 1234, 5) + bytes(16)) == 1234 * 1_000_000_000 + 5  # CDR2_LE
    assert reader(b"\x00\x01\x00\x00" + struct.pack("<iI", -5, 0)) is None  # before the epoch
    assert reader(b"\xff\xff\xff\xff" + bytes(4)) is None  # no CDR representation: rclpy rejects it
    assert _StampReader("std_msgs/msg/String")(serialize_message(String(data="abc"))) is None  # no stamp field
    t = Time(sec=3, nanosec=4)
    assert _StampReader(CLOCK)(serialize_message(Clock(clock=t))) == 3_000_000_004

"""The recorder's source-time read from raw CDR (``_StampReader``): the leading
``builtin_interfaces/Time`` read with ``struct`` equals rclpy's deserialization for both CDR
endiannesses; unknown representations go through rclpy; short, malformed or negative stamps give
None (the recorder then uses the receive time). No ROS context needed (no rclpy.init)."""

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


def test_little_endian_stamp_equals_rclpy_for_stamped_and_clock_types() -> None:
    rng = random.Random(7)
    js, clock = _StampReader(JointState), _StampReader(Clock)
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


def test_big_endian_cdr_and_cdr2_are_read_with_their_byte_order() -> None:
    reader = _StampReader(JointState)
    body = struct.pack(">iI", 1234, 567_000_001) + bytes(16)
    assert reader(b"\x00\x00\x00\x00" + body) == 1234 * 1_000_000_000 + 567_000_001  # CDR_BE
    assert reader(b"\x00\x06\x00\x00" + body) == 1234 * 1_000_000_000 + 567_000_001  # CDR2_BE
    le = struct.pack("<iI", 1234, 567_000_001) + bytes(16)
    assert reader(b"\x00\x07\x00\x00" + le) == 1234 * 1_000_000_000 + 567_000_001  # CDR2_LE


def test_malformed_short_negative_or_unstamped_give_none() -> None:
    reader = _StampReader(JointState)
    assert reader(b"") is None
    assert reader(b"\x00\x01\x00\x00\x01\x02") is None  # header + 2 bytes: no complete Time
    assert reader(b"\x00\x01\x00\x00" + struct.pack("<iI", -5, 0)) is None  # before the epoch
    assert reader(b"\xff\xff\xff\xff" + bytes(4)) is None  # no CDR representation: rclpy rejects it
    assert _StampReader(String)(serialize_message(String(data="abc"))) is None  # no stamp field
    t = Time(sec=3, nanosec=4)
    assert _StampReader(Clock)(serialize_message(Clock(clock=t))) == 3_000_000_004

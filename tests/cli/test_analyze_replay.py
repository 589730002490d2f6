"""``hybrid-sim replay``: a small bag replayed by a separate (isolated) process arrives complete, in
order, with the recorded payloads, at the recorded timing scaled by --rate, and with /clock."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hybrid_sim.interface import topics as T

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "analysis"))
from synthetic_bag import write_synthetic_bag  # noqa: E402

pytestmark = pytest.mark.ros

TOPICS = (T.JOINT_STATES, T.BATTERY, T.REGIME)
NS = 1_000_000_000


def test_replay_republishes_the_bag(tmp_path, start_process, rclpy_context):
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import BatteryState, JointState
    from std_msgs.msg import String

    bag = tmp_path / "small"
    exp = write_synthetic_bag(bag, duration_s=2.0, topics=TOPICS)
    n_js = exp.counts[T.JOINT_STATES]

    node = rclpy.create_node("replay_test_sink", context=rclpy_context)
    executor = EventsExecutor(context=rclpy_context)
    executor.add_node(node)
    got: dict[str, list] = {T.JOINT_STATES: [], T.BATTERY: [], T.REGIME: [], T.CLOCK: []}
    rel = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    latched = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(JointState, T.JOINT_STATES, lambda m: got[T.JOINT_STATES].append((time.monotonic(), m)), rel)
    node.create_subscription(BatteryState, T.BATTERY, lambda m: got[T.BATTERY].append(m), rel)
    node.create_subscription(String, T.REGIME, lambda m: got[T.REGIME].append(m.data), latched)
    node.create_subscription(Clock, T.CLOCK, lambda m: got[T.CLOCK].append(m.clock.sec * NS + m.clock.nanosec), rel)
    try:
        rate = 2.0
        cli = [sys.executable, "-c", "import sys; from hybrid_sim.cli import main; sys.exit(main())"]
        proc = start_process([*cli, "replay", str(bag), "--rate", str(rate), "--clock",
                              "--wait-subscribers", "20"], name="replay")
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and (len(got[T.JOINT_STATES]) < n_js or proc.returncode is None):
            executor.spin_once(timeout_sec=0.05)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
        assert proc.wait(10.0) == 0, proc.output()
        assert f"replayed {sum(exp.counts.values())} messages" in proc.output()
        js = got[T.JOINT_STATES]
        assert len(js) == n_js
        assert len(got[T.BATTERY]) == exp.counts[T.BATTERY]
        assert got[T.REGIME] == ["ev", "hybrid", "cruise", "regen"]
        # payloads: the stamps and the mg2 speeds as recorded, in order
        stamps = np.array([m.header.stamp.sec * NS + m.header.stamp.nanosec for _, m in js])
        np.testing.assert_array_equal(stamps, 1000 * NS + np.arange(n_js) * 10_000_000)
        w = np.array([m.velocity[3] for _, m in js])
        v = np.array([m.velocity[4] for _, m in js])
        np.testing.assert_allclose(w, 4.113 * v, rtol=1e-12)
        assert list(js[0][1].name) == list(T.JOINT_NAMES)
        # timing: the recorded span is 1.99 s; at rate 2 the messages arrive over about 1 s
        span = js[-1][0] - js[0][0]
        assert 0.7 < span < 3.0, span
        # /clock follows the log times, monotonically, to the last message
        clk = np.array(got[T.CLOCK])
        assert clk.size > 0 and np.all(np.diff(clk) >= 0) and clk[-1] == stamps[-1]
    finally:
        executor.shutdown()
        node.destroy_node()

"""Named QoS profiles of the hybrid_sim graph (one place; each says why)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Powertrain state (joint_states, battery, odometry, fuel, diagnostics): RELIABLE so that a
# lockstep controller and the recorder see every control period (a lost message would stall
# lockstep or leave a hole in the bag); depth 10 absorbs a short subscriber hiccup at 100 Hz
# without unbounded memory. VOLATILE: late joiners get the next period, not stale history.
STATE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
)

# Torque command: RELIABLE (in lockstep the answering command must arrive or the graph waits for
# lockstep_timeout_s); depth 10 keeps a burst from an external controller, the node applies the
# newest valid one. Compatible with the default QoS of a `ros2 topic pub` publisher.
COMMAND = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
)

# /clock: like rclpy's own clock subscription (depth 1, best-effort would be lossy in lockstep where
# every tick matters to time-sensitive subscribers): RELIABLE, KEEP_LAST 1, VOLATILE — a subscriber
# only ever needs the latest time. rclpy's sim-time subscription (QoSProfile(depth=1), reliable) matches.
CLOCK = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
)

# Latched status (e.g. /controller/regime): TRANSIENT_LOCAL depth 1 so a late joiner (the recorder,
# `ros2 topic echo`) gets the current value at once.
LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

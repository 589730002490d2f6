"""Named QoS profiles of the hybrid_sim graph (one place; each says why)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Powertrain state (joint_states, battery, odometry, fuel, diagnostics): RELIABLE so that a
# lockstep controller and the recorder see every control period (a lost message would stall
# lockstep or leave a hole in the bag); depth 1000: a reliable KEEP_LAST writer drops its oldest
# unacknowledged sample when the history is full, so the depth is the slack a slow subscriber (the
# recorder, while the graph runs at several times real time in lockstep) has before it loses data;
# 1000 periods = 10 s of sim time, a few MB at most. VOLATILE: late joiners get the next period.
STATE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000,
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

"""Named QoS profiles of the hybrid_sim graph (one place; each says why)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def _reliable(depth: int, durability: DurabilityPolicy = DurabilityPolicy.VOLATILE) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=durability)


# Each profile's reason, and the losses the depths were chosen against: docs/ros.md, "QoS". A depth of
# 20 000 (200 s of sim time, the recorder's reader queue) is a slow subscriber's slack.
STATE = _reliable(20000)  # joint_states, battery, odometry, fuel, ledger, diagnostics: every period
COMMAND = _reliable(20000)  # torque_cmd: the answering command must arrive; as `ros2 topic pub` offers
CLOCK = _reliable(20000)  # /clock: also serves rclpy's sim-time subscription (best-effort, depth 1)
# latched status (/controller/regime): a late joiner gets the current value; 100 so a lagging recorder
# does not lose changes
LATCHED = _reliable(100, DurabilityPolicy.TRANSIENT_LOCAL)

# The start handshakes wait this long, s, after the reader counts are met: a writer matches a reader
# before the reader has matched the writer, and a VOLATILE reader drops what came before that.
HANDSHAKE_SETTLE_S = 0.5

# DDS participant lease of the packaged profile (hybrid_sim/dds/shm_only.xml, leaseDuration), s: a
# SIGKILLed or SIGSTOPped process leaves the graph this long after its last announcement (docs/ros.md,
# lockstep protocol, 5).
PARTICIPANT_LEASE_S = 3.0

"""Named QoS profiles of the hybrid_sim graph (one place; each says why)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def keep_last(depth: int, reliable: bool = True, transient_local: bool = False) -> QoSProfile:
    """A KEEP_LAST ``depth`` profile: reliable or best-effort, transient-local or volatile."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient_local else DurabilityPolicy.VOLATILE)


# Each profile's reason, and the losses the depths were chosen against: docs/ros.md, "QoS". A depth of
# 20 000 (200 s of sim time, the recorder's reader queue) is a slow subscriber's slack.
STATE = keep_last(20000)  # joint_states, battery, odometry, fuel, ledger, diagnostics: every period
COMMAND = keep_last(20000)  # torque_cmd: the answering command must arrive; as `ros2 topic pub` offers
CLOCK = keep_last(20000)  # /clock: also serves rclpy's sim-time subscription (best-effort, depth 1)
# latched status (/controller/regime): a late joiner gets the current value; 100 so a lagging recorder
# does not lose changes
LATCHED = keep_last(100, transient_local=True)
# the run's record (/powertrain/vehicle, /controller/config): published once, the last value is all a
# late joiner needs
RECORD = keep_last(1, transient_local=True)

# The start handshakes wait this long, s, after the reader counts are met: a writer matches a reader
# before the reader has matched the writer, and a VOLATILE reader drops what came before that.
HANDSHAKE_SETTLE_S = 0.5

# DDS participant lease of the packaged profile (hybrid_sim/dds/shm_only.xml, leaseDuration), s: a
# SIGKILLed or SIGSTOPped process leaves the graph this long after its last announcement (docs/ros.md,
# lockstep protocol, 5).
PARTICIPANT_LEASE_S = 3.0

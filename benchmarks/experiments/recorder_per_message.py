#!/usr/bin/env python3
"""Micro-experiment: CPU per message of the recorder node's own work, without DDS and executor —
``RecorderNode._on_message(topic, cdr_bytes)`` called in a loop (receive-time clock read, stamp
from the leading Header, ``BagWriter.write`` with chunking and zstd) — with a cProfile of it.
Comparing it with bench_recorder's sustained rate tells how much of the per-message budget is the
node's Python and how much is rclpy take + executor dispatch + DDS.

    python benchmarks/experiments/recorder_per_message.py [--n 50000]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import ensure_isolated, machine  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=50000)
    args = ap.parse_args()
    ensure_isolated()
    import rclpy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from hybrid_sim import topics
    from hybrid_sim.nodes.recorder_node import RecorderNode

    tmp = tempfile.mkdtemp(prefix="rec_permsg_")
    rclpy.init(args=["--ros-args", "-p", f"bag_dir:={tmp}", "-p", "name:=b", "-p", f"topics:=['{topics.JOINT_STATES}']"])
    node = RecorderNode()
    msg = JointState()
    msg.name = list(topics.JOINT_NAMES)
    msg.position = [0.1, 0.2, 0.3, 0.4, 0.5]
    msg.velocity = [1.0, 2.0, 3.0, 4.0, 5.0]
    msg.effort = [1.0, 0.0, 3.0, 4.0, 5.0]
    data = serialize_message(msg)
    try:
        for _ in range(1000):
            node._on_message(topics.JOINT_STATES, data)
        t0 = time.perf_counter()
        for _ in range(args.n):
            node._on_message(topics.JOINT_STATES, data)
        dt = time.perf_counter() - t0
        prof = cProfile.Profile()
        prof.enable()
        for _ in range(min(args.n, 20000)):
            node._on_message(topics.JOINT_STATES, data)
        prof.disable()
    finally:
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()
    print(f"# recorder_per_message: machine: {machine()}")
    print(f"RecorderNode._on_message: {dt / args.n * 1e6:.1f} us per JointState ({args.n / dt:.0f} msg/s if nothing else ran)")
    out = io.StringIO()
    pstats.Stats(prof, stream=out).strip_dirs().sort_stats("tottime").print_stats(14)
    print(out.getvalue())
    return 0


if __name__ == "__main__":
    sys.exit(main())

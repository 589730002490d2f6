#!/usr/bin/env python3
"""Micro-experiment: CPU per message of the recorder node's own work, without DDS and executor —
the callback of the node's raw subscription (``RecorderNode._on_message``: receive-time clock read,
stamp from the leading Header, ``BagWriter`` with chunking and zstd or ``--compression``) called in a
loop, median of ``--repeat`` blocks — with a cProfile of it.
Comparing it with bench_recorder's sustained rate tells how much of the per-message budget is the
node's Python and how much is rclpy take + executor dispatch + DDS.

    python benchmarks/experiments/recorder_per_message.py [--n 50000] [--repeat 5] [--compression none]

It calls ``RecorderNode._on_message`` with each message's publication sequence number, as the
node's reader-queue poll does (the loss ledger included).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import sys
import itertools
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import ensure_isolated, machine  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=50000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--compression", default="zstd")
    ap.add_argument("--no-profile", action="store_true")
    ap.add_argument("--latency", action="store_true",
                    help="also time every call (perf_counter_ns) and print the distribution: the longest calls "
                         "(chunk ends, garbage collections) are what a queue of the DDS side must absorb")
    args = ap.parse_args()
    ensure_isolated()
    import rclpy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from hybrid_sim.interface import topics
    from hybrid_sim.nodes.recorder_node import RecorderNode

    tmp = tempfile.mkdtemp(prefix="rec_permsg_")
    rclpy.init(args=["--ros-args", "-p", f"bag_dir:={tmp}", "-p", "name:=b", "-p", f"topics:=['{topics.JOINT_STATES}']",
                     "-p", f"compression:={args.compression}"])
    node = RecorderNode()
    msg = JointState()
    msg.name = list(topics.JOINT_NAMES)
    msg.position = [0.1, 0.2, 0.3, 0.4, 0.5]
    msg.velocity = [1.0, 2.0, 3.0, 4.0, 5.0]
    msg.effort = [1.0, 0.0, 3.0, 4.0, 5.0]
    data = serialize_message(msg)
    # what the node does per message taken from its reader queue (with the loss ledger's sequence)
    sequence = itertools.count(1)
    stamp = node._stamp[topics.JOINT_STATES]

    def callback(raw: bytes) -> None:
        node._on_message(topics.JOINT_STATES, stamp, raw, next(sequence))

    blocks = []
    try:
        for _ in range(1000):
            callback(data)
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            for _ in range(args.n):
                callback(data)
            blocks.append((time.perf_counter() - t0) / args.n)
        lat = []
        if args.latency:
            import gc

            clock = time.perf_counter_ns
            gc_pauses = []
            gc_t0 = [0]

            def on_gc(phase, info):
                if phase == "start":
                    gc_t0[0] = clock()
                else:
                    gc_pauses.append((info["generation"], clock() - gc_t0[0]))

            gc.callbacks.append(on_gc)
            for _ in range(args.n * args.repeat):
                t0 = clock()
                callback(data)
                lat.append(clock() - t0)
            gc.callbacks.remove(on_gc)
        prof = cProfile.Profile()
        if not args.no_profile:
            prof.enable()
            for _ in range(min(args.n, 20000)):
                callback(data)
            prof.disable()
    finally:
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()
    print(f"# recorder_per_message: machine: {machine()}")
    blocks.sort()
    med = blocks[len(blocks) // 2]
    print(f"RecorderNode._on_message ({args.compression}): median {med * 1e6:.2f} us per JointState "
          f"(min {blocks[0] * 1e6:.2f}, max {blocks[-1] * 1e6:.2f}; {args.repeat} x {args.n}; "
          f"{1 / med:.0f} msg/s if nothing else ran)")
    if lat:
        from _common import percentile

        print(f"per call (us): p50 {percentile(lat, 50) / 1e3:.2f}, p99 {percentile(lat, 99) / 1e3:.2f}, "
              f"p99.9 {percentile(lat, 99.9) / 1e3:.1f}, max {max(lat) / 1e3:.1f}; calls > 1 ms: "
              f"{sum(1 for x in lat if x > 1_000_000)}, > 5 ms: {sum(1 for x in lat if x > 5_000_000)} of {len(lat)}")
        by_gen = {}
        for gen, ns in gc_pauses:
            by_gen.setdefault(gen, []).append(ns)
        for gen, v in sorted(by_gen.items()):
            print(f"gc generation {gen}: {len(v)} collections, max {max(v) / 1e3:.1f} us, total {sum(v) / 1e6:.1f} ms")
    if args.no_profile:
        return 0
    out = io.StringIO()
    pstats.Stats(prof, stream=out).strip_dirs().sort_stats("tottime").print_stats(14)
    print(out.getvalue())
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Micro-experiment: CPU a publishing process spends per rclpy ``publish()`` of a JointState, with
no reader, and with 1 or 2 readers in other processes (SHM-only Fast DDS, the graph's STATE QoS),
for a message object and for pre-serialized bytes. This is the per-message floor of every node's
CPU per lockstep period (docs/performance.md §3).

The publisher sends at ~2 kHz (``time.sleep`` between messages so the readers can keep up); the
calling thread's CPU time (``time.thread_time_ns``) is summed over the ``publish()`` calls only,
minus the cost of reading that clock. Readers spin
``spin_until_future_complete`` on an EventsExecutor (the cheapest rclpy dispatch).

    python benchmarks/experiments/dds_publish_cost.py [--n 3000]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import ensure_isolated, machine, median  # noqa: E402

TOPIC = "/bench/dds_publish_cost"


def reader_main() -> int:
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.task import Future
    from sensor_msgs.msg import JointState

    from hybrid_sim.nodes import qos

    rclpy.init()
    node = rclpy.create_node("dds_cost_reader")
    node.create_subscription(JointState, TOPIC, lambda _m: None, qos.STATE, raw=True)
    executor = EventsExecutor()
    executor.add_node(node)
    never = Future()
    try:
        while rclpy.ok():
            executor.spin_until_future_complete(never, timeout_sec=1.0)
    except Exception:  # noqa: BLE001 - SIGINT/SIGTERM while spinning
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _publish_cpu_us(n: int, send) -> float:
    """Thread CPU time inside ``send()``, µs per call (sleeps between calls are not counted)."""
    total = 0
    clock = time.thread_time_ns
    for _ in range(n):
        t0 = clock()
        send()
        total += clock() - t0
        time.sleep(0.0005)
    return total / n / 1e3


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=3000, help="messages per measurement")
    ap.add_argument("--reader", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    ensure_isolated()
    if args.reader:
        return reader_main()
    import rclpy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from hybrid_sim.nodes import qos

    print(f"# dds_publish_cost: rclpy publish() CPU per JointState, readers in other processes, SHM-only Fast DDS")
    print(f"# machine: {machine()}")
    rclpy.init()
    node = rclpy.create_node("dds_cost_writer")
    pub = node.create_publisher(JointState, TOPIC, qos.STATE)
    msg = JointState()
    msg.name = ["engine", "planet", "mg1", "mg2", "wheel"]
    msg.position = msg.velocity = msg.effort = [1.0, 2.0, 3.0, 4.0, 5.0]
    raw = serialize_message(msg)
    readers: list[subprocess.Popen] = []
    try:
        for n_readers in (0, 1, 2):
            while len(readers) < n_readers:
                readers.append(subprocess.Popen([sys.executable, __file__, "--reader"], start_new_session=True))
            deadline = time.monotonic() + 30.0
            while pub.get_subscription_count() < n_readers and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(0.5)  # both sides matched
            for label, payload in (("message", msg), ("bytes", raw)):
                costs = [_publish_cpu_us(args.n, lambda: pub.publish(payload)) - _publish_cpu_us(200, lambda: None)
                         for _ in range(3)]
                print(f"readers {pub.get_subscription_count()}  publish({label:<7})  {median(costs):6.1f} us CPU per "
                      f"message (median of 3 x {args.n}; runs {', '.join(f'{c:.1f}' for c in costs)})", flush=True)
    finally:
        for r in readers:
            r.terminate()
            r.wait(timeout=10)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Raw rclpy round trips between two processes: ping (sensor_msgs/JointState, 5 joints, the shape
of /powertrain/joint_states) -> echo process -> pong (JointState, the shape of a torque command),
SHM-only transport, the graph's STATE QoS (``hybrid_sim.nodes.qos.STATE``: reliable, keep-last). Default executor
(SingleThreadedExecutor) vs ``rclpy.experimental.EventsExecutor``, same executor on both sides.

This is the ceiling of a lockstep graph that exchanges one state and one command per control period.

    python benchmarks/bench_roundtrip.py            # 3000 round trips per executor
    python benchmarks/bench_roundtrip.py --quick    # 500

Runs itself under ``python -m hybrid_sim.isolation`` (private network namespace, SHM-only Fast DDS
profile, random ROS_DOMAIN_ID); never call rclpy outside it. ``measure()`` is reused by
bench_lockstep.py for the ceiling in the same run.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import child_env, ensure_isolated, machine, median, percentile, stop_process  # noqa: E402

PING = "/bench/ping"
PONG = "/bench/pong"
EXECUTORS = ("default", "events")


def _make_executor(kind: str):
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


def _qos():
    from hybrid_sim.nodes import qos

    return qos.STATE


def echo_main(kind: str) -> int:
    """Child process: answer every ping with a pong carrying the same stamp."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("bench_echo")
    pub = node.create_publisher(JointState, PONG, _qos())
    out = JointState()
    out.name = ["engine", "mg1", "mg2", "brake", "mg1_lock"]

    def on_ping(msg: JointState) -> None:
        out.header.stamp = msg.header.stamp
        out.effort = [1.0, 2.0, 3.0, 4.0, 0.0]
        pub.publish(out)

    node.create_subscription(JointState, PING, on_ping, _qos())
    ex = _make_executor(kind)
    ex.add_node(node)
    try:
        while rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def measure(kind: str, n: int, warmup: int = 100) -> dict:
    """Start an echo process with executor ``kind``, do ``warmup`` + ``n`` round trips; rclpy must
    not be initialised in this process yet (it is initialised and shut down here)."""
    import rclpy
    from sensor_msgs.msg import JointState

    child = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--echo", kind],
                             env=child_env(), start_new_session=True)
    rclpy.init()
    node = rclpy.create_node("bench_ping")
    pub = node.create_publisher(JointState, PING, _qos())
    got = {"stamp": None}

    def on_pong(msg: JointState) -> None:
        got["stamp"] = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec

    node.create_subscription(JointState, PONG, on_pong, _qos())
    ex = _make_executor(kind)
    ex.add_node(node)
    msg = JointState()
    msg.name = ["engine", "planet", "mg1", "mg2", "wheel"]
    lat: list[float] = []
    lost = 0
    try:
        deadline = time.monotonic() + 30.0
        while not (pub.get_subscription_count() >= 1 and node.count_publishers(PONG) >= 1):
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline or child.poll() is not None:
                raise RuntimeError("echo process not discovered within 30 s")
        time.sleep(0.3)  # let the reader/writer matching settle both ways
        t_start = None
        for i in range(warmup + n):
            if i == warmup:
                t_start = time.perf_counter()
                cpu_start, echo_cpu_start = time.process_time(), _cpu_s(child.pid)
            stamp = i + 1
            msg.header.stamp.sec = 0
            msg.header.stamp.nanosec = stamp
            msg.position = [0.1 * i, 0.2, 0.3, 0.4, 0.5]
            msg.velocity = [1.0, 2.0, 3.0, 4.0, 5.0]
            msg.effort = [1.0, 0.0, 3.0, 4.0, 5.0]
            t0 = time.perf_counter()
            pub.publish(msg)
            limit = t0 + 1.0
            while got["stamp"] != stamp:
                ex.spin_once(timeout_sec=0.5)
                if time.perf_counter() > limit:
                    lost += 1
                    break
            if i >= warmup:
                lat.append(time.perf_counter() - t0)
        total = time.perf_counter() - t_start
        cpu_ping, cpu_echo = time.process_time() - cpu_start, _cpu_s(child.pid) - echo_cpu_start
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        stop_process(child)
    return {"executor": kind, "n": n, "rate_hz": n / total, "p50_us": median(lat) * 1e6,
            "p90_us": percentile(lat, 90) * 1e6, "p99_us": percentile(lat, 99) * 1e6,
            "max_us": max(lat) * 1e6, "lost": lost,
            "cpu_ping_us": cpu_ping / n * 1e6, "cpu_echo_us": cpu_echo / n * 1e6}


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of process pid so far (/proc, clock ticks)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def format_result(r: dict) -> str:
    return (f"{r['executor']:<8} {r['rate_hz']:8.0f} round trips/s  p50 {r['p50_us']:6.0f} us  "
            f"p90 {r['p90_us']:6.0f}  p99 {r['p99_us']:6.0f}  max {r['max_us']:7.0f}  (n={r['n']}, lost {r['lost']}); "
            f"CPU per round trip: ping {r['cpu_ping_us']:.0f} us (publish + spin_once + take), "
            f"echo {r['cpu_echo_us']:.0f} us (take + publish)")


def _measure_in_child(kind: str, n: int) -> dict:
    """Each configuration in a fresh process (rclpy init/shutdown once per process is safest)."""
    import json

    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--one", kind, "--n", str(n)],
                         env=child_env(), capture_output=True, text=True, timeout=600)
    for line in out.stdout.splitlines():
        if line.startswith("{"):
            return json.loads(line)
    raise RuntimeError(f"round-trip measurement {kind} failed: {out.stderr[-2000:]}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--n", type=int, default=None, help="round trips per executor")
    ap.add_argument("--executors", default="default,events")
    ap.add_argument("--echo", metavar="KIND", help=argparse.SUPPRESS)
    ap.add_argument("--one", metavar="KIND", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    ensure_isolated()
    if args.echo:
        return echo_main(args.echo)
    n = args.n or (500 if args.quick else 3000)
    if args.one:
        import json

        print(json.dumps(measure(args.one, n)), flush=True)
        return 0
    from hybrid_sim.nodes import qos

    print(f"# bench_roundtrip: two processes, JointState ping/pong, SHM-only Fast DDS, the graph's STATE QoS "
          f"(reliable, keep-last {qos.STATE.depth})")
    print(f"# machine: {machine()}")
    for kind in args.executors.split(","):
        print(format_result(_measure_in_child(kind, n)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

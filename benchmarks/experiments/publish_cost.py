#!/usr/bin/env python3
"""Micro-experiment: what one lockstep period of the powertrain node costs besides the model —
building the state dicts (``hybrid_sim.messages.state_messages``), filling the rclpy messages
(``hybrid_sim.nodes.messages.fill_message``) and ``publish()`` of each topic — and what the
alternatives would cost: publishing pre-encoded CDR bytes (``hybrid_sim.bag.cdr.encode`` of the same
dicts), and decimating diagnostics/odometry/fuel.

One subscriber process (taking every message, EventsExecutor) is attached to every topic so that the
publish cost includes the SHM delivery, as in the graph. Runs under ``python -m hybrid_sim.isolation``.

    python benchmarks/experiments/publish_cost.py [--n 2000]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import child_env, ensure_isolated, machine, stop_process  # noqa: E402

warnings.filterwarnings("ignore", message=".*profile-shifted.*")

STATE_TOPICS = ("/powertrain/battery", "/powertrain/odometry", "/powertrain/fuel", "/powertrain/diagnostics",
                "/powertrain/joint_states")


def sink_main() -> int:
    import rclpy
    from rclpy.experimental import EventsExecutor

    from hybrid_sim import topics
    from hybrid_sim.nodes import qos
    from hybrid_sim.nodes.messages import message_class

    rclpy.init()
    node = rclpy.create_node("bench_sink")
    for t in STATE_TOPICS + (topics.CLOCK,):
        node.create_subscription(message_class(topics.TOPIC_TYPES[t]), t, lambda m: None,
                                 qos.CLOCK if t == topics.CLOCK else qos.STATE, raw=True)
    ex = EventsExecutor()
    ex.add_node(node)
    try:
        while rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, Exception):  # noqa: BLE001 - SIGINT / shutdown
        pass
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--sink", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    ensure_isolated()
    if args.sink:
        return sink_main()
    import rclpy

    from hybrid_sim import topics
    from hybrid_sim.bag import cdr
    from hybrid_sim.messages import clock_message, state_messages
    from hybrid_sim.model import Command, Powertrain, load_params
    from hybrid_sim.nodes import qos
    from hybrid_sim.nodes.messages import fill_message, message_class
    from hybrid_sim.nodes.powertrain_loop import LoopConfig, PowertrainLoop

    sink = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--sink"], env=child_env(),
                            start_new_session=True)
    rclpy.init()
    node = rclpy.create_node("bench_pub")
    all_topics = (topics.CLOCK,) + STATE_TOPICS
    pubs = {t: node.create_publisher(message_class(topics.TOPIC_TYPES[t]), t,
                                     qos.CLOCK if t == topics.CLOCK else qos.STATE) for t in all_topics}
    msgs = {t: message_class(topics.TOPIC_TYPES[t])() for t in all_topics}
    deadline = time.monotonic() + 30
    while any(p.get_subscription_count() < 1 for p in pubs.values()) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    p = load_params("prius_gen2")
    loop = PowertrainLoop(Powertrain(p, dt_s=1e-3), LoopConfig(mode="lockstep"))
    loop.model.reset(speed_mps=10.0)
    cmd = Command(0.0, 0.0, 50.0)
    n = args.n
    acc = {"model advance (10 steps)": 0.0, "state_messages (dicts)": 0.0}
    per_topic_fill = {t: 0.0 for t in all_topics}
    per_topic_pub = {t: 0.0 for t in all_topics}
    per_topic_enc = {t: 0.0 for t in all_topics}
    per_topic_raw = {t: 0.0 for t in all_topics}
    pc = time.perf_counter
    try:
        for k in range(n):
            t0 = pc()
            state = loop.model.advance(cmd, 10)
            t1 = pc()
            data = {topics.CLOCK: clock_message(k * 10_000_000)}
            data.update(state_messages(state, p, k * 10_000_000, loop.diagnostics()))
            t2 = pc()
            acc["model advance (10 steps)"] += t1 - t0
            acc["state_messages (dicts)"] += t2 - t1
            for t in all_topics:
                a = pc()
                m = fill_message(msgs[t], data[t])
                b = pc()
                pubs[t].publish(m)
                c = pc()
                raw = cdr.encode(topics.TOPIC_TYPES[t], data[t])
                d = pc()
                pubs[t].publish(raw)
                e = pc()
                per_topic_fill[t] += b - a
                per_topic_pub[t] += c - b
                per_topic_enc[t] += d - c
                per_topic_raw[t] += e - d
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        stop_process(sink)
    us = 1e6 / n
    print(f"# publish_cost: {n} periods, 1 subscriber per topic (SHM), machine: {machine()}")
    for k, v in acc.items():
        print(f"{k:<28} {v * us:8.1f} us per period")
    print(f"{'topic':<26} {'fill_message':>12} {'publish(msg)':>13} {'cdr.encode':>11} {'publish(bytes)':>15}  (us per period)")
    for t in all_topics:
        print(f"{t:<26} {per_topic_fill[t] * us:12.1f} {per_topic_pub[t] * us:13.1f} {per_topic_enc[t] * us:11.1f} "
              f"{per_topic_raw[t] * us:15.1f}")
    tot_now = sum(per_topic_fill.values()) + sum(per_topic_pub.values())
    tot_raw = sum(per_topic_enc.values()) + sum(per_topic_raw.values())
    print(f"{'total of the 6 topics':<26} now (fill + publish) {tot_now * us:.1f} us; with pre-encoded CDR "
          f"(encode + publish bytes) {tot_raw * us:.1f} us per period")
    return 0


if __name__ == "__main__":
    sys.exit(main())

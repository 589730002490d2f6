#!/usr/bin/env python3
"""Micro-experiment: what one lockstep period of the powertrain node costs besides the model, for
three ways of producing the 6 messages of a period, A/B/C in the same run (the order of the three
rotates every period, so none is systematically first):

* ``dicts``: the node's path before commit 13d037f — the state dicts
  (``tests/message_dicts.py``, ``state_messages``), ``fill_message`` (now ``tests/rclpy_messages.py``) into
  preallocated rclpy messages, ``publish(msg)`` (rclpy converts the Python message to C and
  serializes it);
* ``cdr.encode``: the same dicts encoded by rosbags' serde (``tests/bag/bag_samples.encode``; the
  bag's generic encoder ``hybrid_sim.bag.cdr.encode`` until it was removed, which also checked each
  field), ``publish(bytes)``;
* ``StateEncoder`` (the node's path now): the interface encoder (``hybrid_sim.interface.encoder.Encoder``,
  the one nodes, headless runs and bags use) writes the CDR straight from the State into a
  per-topic template, ``publish(bytes)``.

Each path's bytes are checked to decode to the same message as the ``dicts`` path (every
``--check-every`` periods). One subscriber process (taking every message, EventsExecutor) is attached
to every topic so that the publish cost includes the SHM delivery, as in the graph. Runs under
``python -m hybrid_sim.isolation``.

    python benchmarks/experiments/publish_cost.py [--n 2000] [--check-every 100]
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

    from hybrid_sim.interface import topics
    from hybrid_sim.nodes import qos
    from hybrid_sim.bag.msgdefs import message_class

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
    ap.add_argument("--check-every", type=int, default=100, help="compare the decoded messages every N periods")
    ap.add_argument("--sink", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    ensure_isolated()
    if args.sink:
        return sink_main()
    import statistics

    import rclpy
    from rclpy.serialization import deserialize_message, serialize_message

    from hybrid_sim.interface import topics
    from hybrid_sim.model import Command, Powertrain, load_params
    from hybrid_sim.nodes import qos
    from hybrid_sim.interface.encoder import Encoder as StateEncoder
    from hybrid_sim.bag.msgdefs import message_class

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests"))
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests" / "bag"))
    from bag_samples import encode
    from message_dicts import clock_message, state_messages
    from rclpy_messages import fill_message, to_dict
    from hybrid_sim.sim.loop import LoopConfig, PowertrainLoop

    sink = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--sink"], env=child_env(),
                            start_new_session=True)
    rclpy.init()
    node = rclpy.create_node("bench_pub")
    all_topics = (topics.CLOCK,) + STATE_TOPICS
    classes = {t: message_class(topics.TOPIC_TYPES[t]) for t in all_topics}
    pubs = {t: node.create_publisher(classes[t], t, qos.CLOCK if t == topics.CLOCK else qos.STATE)
            for t in all_topics}
    msgs = {t: classes[t]() for t in all_topics}
    deadline = time.monotonic() + 30
    while any(p.get_subscription_count() < 1 for p in pubs.values()) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    p = load_params("prius_gen2")
    loop = PowertrainLoop(Powertrain(p, dt_s=1e-3), LoopConfig(mode="lockstep"))
    loop.model.reset(speed_mps=10.0)
    enc = StateEncoder(p)
    cmd = Command(0.0, 0.0, 50.0)
    n = args.n
    pc = time.perf_counter
    paths = ("dicts", "cdr.encode", "StateEncoder")
    # per path: build time (dicts / encode) and publish time per topic, and the period totals
    build = {a: {t: 0.0 for t in all_topics} for a in paths}
    publish = {a: {t: 0.0 for t in all_topics} for a in paths}
    totals: dict[str, list[float]] = {a: [] for a in paths}
    model_s = 0.0
    checked = 0

    def run_dicts(state, stamp_ns, diag, out):
        t0 = pc()
        data = {topics.CLOCK: clock_message(stamp_ns)}
        data.update(state_messages(state, p, stamp_ns, diag))
        t1 = pc()
        share = (t1 - t0) / len(all_topics)  # the dicts are built together: spread evenly
        for t in all_topics:
            a = pc()
            m = fill_message(msgs[t], data[t])
            b = pc()
            pubs[t].publish(m)
            c = pc()
            build["dicts"][t] += share + b - a
            publish["dicts"][t] += c - b
        elapsed = pc() - t0
        if out is not None:  # the messages still hold this period's values (outside the timing)
            out.update((t, serialize_message(msgs[t])) for t in all_topics)
        return elapsed

    def run_cdr(state, stamp_ns, diag, out):
        t0 = pc()
        data = {topics.CLOCK: clock_message(stamp_ns)}
        data.update(state_messages(state, p, stamp_ns, diag))
        t1 = pc()
        share = (t1 - t0) / len(all_topics)
        for t in all_topics:
            a = pc()
            raw = encode(topics.TOPIC_TYPES[t], data[t])
            b = pc()
            pubs[t].publish(raw)
            c = pc()
            build["cdr.encode"][t] += share + b - a
            publish["cdr.encode"][t] += c - b
            if out is not None:
                out[t] = raw
        return pc() - t0

    encoders = {
        topics.CLOCK: lambda state, stamp_ns, diag: enc.clock(stamp_ns),
        topics.BATTERY: lambda state, stamp_ns, diag: enc.battery(state, stamp_ns),
        topics.ODOMETRY: lambda state, stamp_ns, diag: enc.odometry(state, stamp_ns),
        topics.FUEL: lambda state, stamp_ns, diag: enc.fuel(state, stamp_ns),
        topics.DIAGNOSTICS: lambda state, stamp_ns, diag: enc.diagnostics(state, stamp_ns, diag),
        topics.JOINT_STATES: lambda state, stamp_ns, diag: enc.joint_states(state, stamp_ns),
    }

    def run_encoder(state, stamp_ns, diag, out):
        t0 = pc()
        for t in all_topics:
            a = pc()
            raw = encoders[t](state, stamp_ns, diag)
            b = pc()
            pubs[t].publish(raw)
            c = pc()
            build["StateEncoder"][t] += b - a
            publish["StateEncoder"][t] += c - b
            if out is not None:
                out[t] = raw
        return pc() - t0

    runners = {"dicts": run_dicts, "cdr.encode": run_cdr, "StateEncoder": run_encoder}
    try:
        for k in range(n):
            t0 = pc()
            state = loop.model.advance(cmd, 10)
            loop.period_index += 1
            loop.steps += 10
            model_s += pc() - t0
            stamp_ns = k * 10_000_000
            diag = loop.diagnostics()
            check = args.check_every > 0 and k % args.check_every == 0
            outs = {}
            for i in range(len(paths)):
                a = paths[(k + i) % len(paths)]
                outs[a] = {} if check else None
                totals[a].append(runners[a](state, stamp_ns, diag, outs[a]))
            if check:
                for t in all_topics:
                    ref = to_dict(deserialize_message(outs["dicts"][t], classes[t]))
                    for a in paths[1:]:
                        got = to_dict(deserialize_message(outs[a][t], classes[t]))
                        if repr(got) != repr(ref):  # repr: NaN (battery temperature) compares equal
                            raise SystemExit(f"{a} differs from the dicts path on {t} at period {k}")
                checked += 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        stop_process(sink)
    us = 1e6 / n
    print(f"# publish_cost: {n} periods, 1 subscriber per topic (SHM), machine: {machine()}")
    print(f"model advance (10 steps): {model_s * us:.1f} us per period; decoded messages of the 3 paths "
          f"identical in {checked} checked periods")
    print(f"{'topic':<26}" + "".join(f" {a + ' build':>19} {'publish':>8}" for a in paths) + "  (us per period, mean)")
    for t in all_topics:
        print(f"{t:<26}" + "".join(f" {build[a][t] * us:19.1f} {publish[a][t] * us:8.1f}" for a in paths))
    print(f"{'sum of the 6 topics':<26}" + "".join(
        f" {sum(build[a].values()) * us:19.1f} {sum(publish[a].values()) * us:8.1f}" for a in paths))
    med = {a: statistics.median(totals[a]) * 1e6 for a in paths}
    mean = {a: statistics.fmean(totals[a]) * 1e6 for a in paths}
    print("per period, build + publish of the 6 topics: " + "; ".join(
        f"{a} median {med[a]:.1f} us (mean {mean[a]:.1f})" for a in paths))
    print(f"ratio StateEncoder / dicts: median {med['StateEncoder'] / med['dicts']:.3f}, "
          f"mean {mean['StateEncoder'] / mean['dicts']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

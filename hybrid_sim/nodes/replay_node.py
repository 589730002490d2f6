"""Replay a bag onto its topics with the recorded timing (``hybrid-sim replay``), for machines
without rosbag2: the recorded serialized payloads as they are, message k at ``start + (log_k − log_0)
/ rate`` on the monotonic clock; with ``clock=True`` ``/clock`` = each message's log time before it
(the bag's own ``/clock`` is then not replayed).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rosgraph_msgs.msg import Clock

from hybrid_sim.bag.msgdefs import message_class
from hybrid_sim.bag.errors import MessageEncodeError
from hybrid_sim.interface import topics as T
from hybrid_sim.interface.encoder import clock_payload
from hybrid_sim.nodes import qos
from hybrid_sim.nodes.lifecycle import wait_for_readers
from hybrid_sim.analysis.replay import Schedule, build_schedule


def _publisher(node, topic: str, type_name: str, q, log: Callable[[str], None]):
    """The publisher of ``topic`` with its recorded QoS; None (logged) for a type not installed."""
    try:
        cls = message_class(type_name)
    except (MessageEncodeError, ValueError):  # not installed, or not a pkg/msg/Type name
        log(f"replay: {topic}: type {type_name} is not installed, not replayed")
        return None
    return node.create_publisher(cls, topic, qos.keep_last(max(q.depth, 1), q.reliable, q.transient_local))


def _wait_for_subscribers(publishers: list, timeout_s: float) -> bool:
    """Wait until every publisher has a subscriber (or the timeout), then ``qos.HANDSHAKE_SETTLE_S``
    for the readers' side of the matching (a reader that has not matched the writer yet drops
    the first messages): for tests and pipelines."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if all(p is None or p.get_subscription_count() > 0 for p in publishers):
            time.sleep(qos.HANDSHAKE_SETTLE_S)
            return True
        time.sleep(0.02)
    return False


def _publish_all(s: Schedule, publishers: list, clock_pub, rate: float) -> int:
    """Publish every message at its recorded time (scaled by ``1/rate``), ``/clock`` before each new
    log time on ``clock_pub`` (if any); returns the count sent."""
    if len(s) == 0:
        return 0
    t0_log = int(s.log_ns[0])
    start = time.monotonic()
    sent = 0
    last_clock = None
    for k in range(len(s)):
        pub = publishers[int(s.topic_index[k])]
        if pub is None:
            continue
        due = start + (int(s.log_ns[k]) - t0_log) / 1e9 / rate
        delay = due - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        if clock_pub is not None and s.log_ns[k] != last_clock:
            last_clock = int(s.log_ns[k])
            clock_pub.publish(clock_payload(last_clock))
        pub.publish(s.payload(k))
        sent += 1
    return sent


def replay(bag: str | Path, rate: float = 1.0, clock: bool = False, topics: list[str] | None = None,
           wait_subscribers_s: float = 0.0, delivery_timeout_s: float = 5.0, log: Callable[[str], None] = print) -> int:
    """Replay ``bag`` (see the module docstring); returns the number of messages published."""
    if not rate > 0:
        raise ValueError(f"rate must be > 0, got {rate}")
    schedule = build_schedule(bag, topics=topics, skip=(T.CLOCK,) if clock else ())
    rclpy.init()
    node = None
    sent = 0
    try:
        node = rclpy.create_node("hybrid_sim_replay")
        publishers = [_publisher(node, topic, type_name, q, log)
                      for topic, type_name, q in zip(schedule.topics, schedule.types, schedule.qos)]
        clock_pub = node.create_publisher(Clock, T.CLOCK, qos.keep_last(1)) if clock else None
        if wait_subscribers_s > 0:
            _wait_for_subscribers(publishers, wait_subscribers_s)
        sent = _publish_all(schedule, publishers, clock_pub, rate)
        wait_for_readers([node], delivery_timeout_s)  # reliable writers deliver the last messages before shutdown
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return sent

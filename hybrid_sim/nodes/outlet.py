"""Where a node's serialized messages go: its DDS publisher and, in a process that records itself,
an in-process recorder's sink (docs/ros.md, "The composed deployment").
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from typing import Any

from rclpy.qos import DurabilityPolicy


READER_CHECK_S = 0.01  # wall time between two looks at a teed topic's reader count, s


def tee(publisher: Any, sink: Callable[[bytes], None] | None) -> Callable[[bytes], None]:
    """The send function of one topic: ``publisher.publish`` alone without a sink; else the sink
    first (the bag keeps the message even if the context is shut down under the publish), then
    DDS when the topic has a reader or is transient-local."""
    publish = publisher.publish
    if sink is None:
        return publish
    readers = publisher.get_subscription_count
    monotonic = time.monotonic
    latched = publisher.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    read = latched or readers() > 0
    next_check = math.inf if latched else monotonic() + READER_CHECK_S  # latched: always sent, never checked

    def send(data: bytes) -> None:
        nonlocal read, next_check
        sink(data)
        now = monotonic()
        if now >= next_check:
            read = readers() > 0
            next_check = now + READER_CHECK_S
        if read:
            publish(data)

    return send


def senders(publishers: Mapping[str, Any], recorder: Any = None) -> dict[str, Callable[[bytes], None]]:
    """topic -> the send function of each of a node's publishers: its ``publish``, or with a
    recorder in this process (:meth:`~hybrid_sim.nodes.recorder_node.RecorderNode.local_sink`)
    the :func:`tee` of it and the recorder's sink for the topic."""
    return {name: tee(pub, None if recorder is None else recorder.local_sink(name)) for name, pub in publishers.items()}

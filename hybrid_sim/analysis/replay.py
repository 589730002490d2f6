"""The pure part of ``hybrid-sim replay``: a bag's messages merged into one time-ordered schedule,
and the QoS each topic was offered with (from the channel's ``offered_qos_profiles``). The rclpy
part is :mod:`hybrid_sim.nodes.replay_node`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybrid_sim.bag.errors import BagReadError
from hybrid_sim.bag.metadata import parse_qos_profiles

from .bagfile import BagContents, read_bag
from .errors import reraise_corrupt


@dataclass(frozen=True)
class QosSpec:
    """A QoS profile in plain values: reliable / transient_local flags and a KEEP_LAST depth."""

    reliable: bool = True
    transient_local: bool = False
    depth: int = 10


@dataclass
class Schedule:
    """Messages in log-time order: ``topic_index[k]`` into ``topics``, payload ``payload(k)``."""

    bag: BagContents
    topics: list[str]
    types: list[str]
    qos: list[QosSpec]
    log_ns: np.ndarray
    topic_index: np.ndarray
    message_index: np.ndarray

    def __len__(self) -> int:
        return int(self.log_ns.size)

    def payload(self, k: int) -> bytes:
        raw = self.bag.topics[self.topics[int(self.topic_index[k])]]
        return raw.message_bytes(int(self.message_index[k]))


def offered_qos(metadata_text: str | None, topic: str = "") -> QosSpec:
    """The first of a channel's ``offered_qos_profiles`` (:func:`hybrid_sim.bag.metadata.parse_qos_profiles`);
    when absent or unreadable the defaults, transient-local for the latched regime (late joiners get it)."""
    latched = topic == "/controller/regime"
    default = QosSpec(transient_local=latched, depth=1 if latched else 10)
    try:
        profiles = parse_qos_profiles(metadata_text or "")
    except BagReadError:
        return default
    if not profiles:
        return default
    p = profiles[0]
    return QosSpec(reliable=p.reliability != "best_effort", transient_local=p.durability == "transient_local",
                   depth=max(1, p.depth or default.depth))


@reraise_corrupt
def build_schedule(path: str | Path, topics: list[str] | None = None, skip: tuple[str, ...] = ()) -> Schedule:
    """Read the bag and merge its topics (all, or ``topics``; minus ``skip``) into log-time order."""
    bag = read_bag(path, topics=topics)
    names = [t for t in sorted(bag.topics) if t not in skip and len(bag.topics[t])]
    logs, tix, mix = [], [], []
    for k, t in enumerate(names):
        raw = bag.topics[t]
        logs.append(raw.log_time_ns)
        tix.append(np.full(len(raw), k, dtype=np.int32))
        mix.append(np.arange(len(raw), dtype=np.int64))
    if logs:
        log = np.concatenate(logs)
        order = np.argsort(log, kind="stable")
        log, ti, mi = log[order], np.concatenate(tix)[order], np.concatenate(mix)[order]
    else:
        log, ti, mi = np.zeros(0, np.int64), np.zeros(0, np.int32), np.zeros(0, np.int64)
    qos = [offered_qos(bag.topics[t].channel.metadata.get("offered_qos_profiles"), t) for t in names]
    types = [bag.topics[t].type_name for t in names]
    return Schedule(bag=bag, topics=names, types=types, qos=qos, log_ns=log, topic_index=ti, message_index=mi)

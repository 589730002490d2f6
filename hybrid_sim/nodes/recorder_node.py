"""``recorder``: record the simulator's topics into a rosbag2 MCAP bag (``ros2 run hybrid_sim recorder``).

Raw subscriptions, one per topic, each message written unchanged; parameters :data:`PARAMETERS`;
QoS, publish times, loss accounting, in-process recording (:meth:`RecorderNode.local_sink`), the
drain at SIGINT/SIGTERM and a full disk: docs/bags.md, "The recorder node" and "Crash safety".
"""

from __future__ import annotations

import itertools
import re
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription

from hybrid_sim.interface import topics as contract
from hybrid_sim.interface.decoder import UnsupportedEncoding, source_stamp_ns, stamp_ns_of
from hybrid_sim.bag import msgdefs
from hybrid_sim.bag.errors import BagError, DiskFullError
from hybrid_sim.bag.loss import LossLedger, format_missing
from hybrid_sim.bag.metadata import INFINITE_NS, QosProfile
from hybrid_sim.bag.record import RECORD_KEYS, record_updates
from hybrid_sim.bag.writer import MAX_CHUNK_DURATION_S, BagWriter, default_offered_qos
from hybrid_sim.nodes import qos
from hybrid_sim.nodes.lifecycle import run_node_process, spin_until
from hybrid_sim.nodes.parameters import Param, declare_parameters


_DEPTH = 20000  # reader queue per topic (KEEP_LAST depth): ~1 s of a 20 kmsg/s stream (docs/ros.md, "QoS")
DRAIN_SETTLE_S = 0.2  # drain: how long no message may come before the queues count as drained, s
DRAIN_LAG_S = 1.0  # ... and while a topic is still behind the period in hand, s
_POLL_S = 0.005  # period of the timer that takes what the reader node's subscriptions queued, s (docs/bags.md)

PARAMETERS: tuple[Param, ...] = (
    Param("bag_dir", "bags", "folder that receives the bag folder", read_only=True),
    Param("name", "", "bag folder name (default rosbag2_<date>-<time>)", read_only=True),
    Param("topics", [""], "topics to record (default: all of the simulator's)", read_only=True),
    Param("topics_regex", "", "also record graph topics fully matching this regex", read_only=True),
    Param("compression", "zstd", "MCAP chunk compression: zstd, zstd_fast, lz4 or none", read_only=True),
    Param("chunk_duration_s", 0.5, f"max data per chunk, s (<= {MAX_CHUNK_DURATION_S})", read_only=True),
    Param("discovery_period_s", 0.5, "graph discovery / flush period, s", read_only=True),
    Param("queue_depth", _DEPTH, "reader queue per topic (KEEP_LAST depth), messages", read_only=True),
)


def _duration_ns(value: Duration) -> int:
    ns = value.nanoseconds
    return INFINITE_NS if ns >= INFINITE_NS or ns < 0 else ns


def qos_from_rclpy(profile: QoSProfile) -> QosProfile:
    """An offered profile from the graph as rosbag2 v9 writes it (rclpy keeps its policies as enums,
    its durations as Durations)."""
    return QosProfile(
        history=profile.history.name.lower(),
        depth=int(profile.depth),
        reliability=profile.reliability.name.lower(),
        durability=profile.durability.name.lower(),
        deadline_ns=_duration_ns(profile.deadline),
        lifespan_ns=_duration_ns(profile.lifespan),
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration_ns=_duration_ns(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def subscription_qos(topic: str, offered: list[QoSProfile], depth: int = _DEPTH) -> QoSProfile:
    """A request compatible with every offer (rosbag2's rule); the contract's QoS if none yet;
    KEEP_LAST ``depth`` (the reader queue)."""
    if offered:
        reliable = all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
        latched = all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    else:
        reliable, latched = True, topic in contract.LATCHED_TOPICS
    return qos.keep_last(depth, reliable, latched)


class _StampReader:
    """Source time, ns, of a raw message of ``type_name``, or None (docs/bags.md, "The recorder node")."""

    def __init__(self, type_name: str) -> None:
        self.stamped = msgdefs.begins_with_stamp(type_name)

    def __call__(self, data: bytes) -> int | None:
        if not self.stamped:
            return None
        try:
            return source_stamp_ns(data)
        except UnsupportedEncoding:
            return self._slow(data)

    @staticmethod
    def _slow(data: bytes) -> int | None:
        from builtin_interfaces.msg import Time

        try:
            ns = stamp_ns_of(deserialize_message(data, Time))
        except Exception:  # noqa: BLE001 - a malformed message: fall back to the receive time
            return None
        return ns if ns >= 0 else None


class RecorderNode(Node):
    def __init__(self, *, context=None) -> None:  # noqa: ANN001 - rclpy.context.Context
        super().__init__("recorder", context=context)
        values = declare_parameters(self, PARAMETERS)
        name = values["name"] or time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        if "/" in name or name in (".", ".."):
            raise ValueError(f"parameter name must be a plain folder name, got {name!r}")
        wanted = [t for t in values["topics"] if t]
        regex_text = values["topics_regex"]
        try:
            self._regex = re.compile(regex_text) if regex_text else None
        except re.error as exc:
            raise ValueError(f"parameter topics_regex {regex_text!r} is not a valid regex: {exc}") from None
        if not wanted and self._regex is None:
            wanted = [*contract.TOPIC_TYPES, *contract.LEGACY_TOPIC_TYPES]  # the latter: replays of older bags
        for topic in wanted:
            if not topic.startswith("/"):
                raise ValueError(f"parameter topics: {topic!r} is not an absolute topic name")
        period = float(values["discovery_period_s"])
        if not period > 0:
            raise ValueError(f"parameter discovery_period_s must be > 0, got {period}")
        self._depth = values["queue_depth"]
        if not isinstance(self._depth, int) or isinstance(self._depth, bool) or self._depth < 1:
            raise ValueError(f"parameter queue_depth must be an integer >= 1, got {self._depth!r}")

        self.bag_path = Path(values["bag_dir"]) / name
        self.writer = BagWriter(
            self.bag_path,
            compression=str(values["compression"]),
            chunk_duration_s=float(values["chunk_duration_s"]),
        )
        msgdefs.shipped_type_hashes()  # the type hashes loaded now, not in a first message callback
        msgdefs.typestore()
        self._pending = list(wanted)  # topics not subscribed yet (type unknown until seen)
        self._subs: dict[str, Subscription] = {}
        self._local: set[str] = set()  # topics recorded in-process (local_sink)
        self._types: dict[str, str] = {}
        self._stamp: dict[str, _StampReader] = {}
        self._in_bag: set[str] = set()
        self.received = 0
        self.dropped = 0
        self.loss = LossLedger()  # publishers' sequence numbers recorded, per topic
        self.newest_stamp_ns = -1  # newest source stamp recorded (the drain completes its period)
        self.last_stamp_ns: dict[str, int] = {}  # per topic, the source stamp of the last message recorded
        self.record: dict[str, bytes] = {}  # the last message recorded of each record topic (RECORD_KEYS)
        self._disk_full_logged = False
        self._clock_handle = self.get_clock().handle  # receive time: the node's ROS clock, without a Time per call
        # never added to an executor: its subscriptions are read by _take_queued
        self._reader = Node("recorder_reader", context=self.context, use_global_arguments=False,
                            start_parameter_services=False, enable_rosout=False)
        self._discover()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = self.create_timer(period, self._on_timer, clock=steady)
        self._poll = self.create_timer(_POLL_S, self._take_queued, clock=steady)
        self.get_logger().info(f"recording to {self.bag_path} ({', '.join(wanted) or '-'}; regex {regex_text or '-'})")

    # --- subscriptions -------------------------------------------------------------------------
    def _discover(self) -> None:
        graph = {name: types[0] for name, types in self.get_topic_names_and_types() if types}
        candidates = list(self._pending)
        if self._regex is not None:
            candidates += [n for n in graph if self._regex.fullmatch(n)]
        for topic in dict.fromkeys(candidates):
            if topic in self._subs or topic in self._local:
                continue
            type_name = contract.TOPIC_TYPES.get(topic) or contract.LEGACY_TOPIC_TYPES.get(topic) or graph.get(topic)
            if type_name is None:
                continue  # not on the graph yet: try again at the next discovery
            try:
                msg_cls = msgdefs.message_class(type_name)
            except BagError as exc:
                self.get_logger().error(f"cannot record {topic}: {exc}")
                self._pending = [t for t in self._pending if t != topic]
                continue
            offered = [i.qos_profile for i in self.get_publishers_info_by_topic(topic)]
            self._types[topic] = type_name
            self._stamp[topic] = _StampReader(type_name)
            self._subs[topic] = self._reader.create_subscription(
                msg_cls, topic, _never_called, subscription_qos(topic, offered, self._depth), raw=True
            )
            self._pending = [t for t in self._pending if t != topic]
            self.get_logger().debug(f"subscribed to {topic} [{type_name}]")

    def _ensure_bag_topic(self, topic: str) -> None:
        if topic in self._in_bag:
            return
        type_name = self._types[topic]
        infos = self.get_publishers_info_by_topic(topic)
        offered = [qos_from_rclpy(i.qos_profile) for i in infos] or default_offered_qos(topic)
        hashes = {str(i.topic_type_hash) for i in infos} - {"INVALID", ""}
        hash_string = sorted(hashes)[0] if len(hashes) == 1 else msgdefs.type_hash(type_name)
        definition = None
        shipped_hash = msgdefs.shipped_type_hash(type_name)
        if shipped_hash is not None and hash_string != shipped_hash:
            # the publishers use another version of the type than msg_defs/ describes: store the
            # installed definition (what rosbag2 would), so schema and CDR agree
            try:
                definition = msgdefs.installed_full_text(type_name)
            except BagError:
                definition = None
            self.get_logger().warning(
                f"{topic}: publishers' type hash {hash_string} differs from the shipped {shipped_hash}; "
                f"storing the {'installed' if definition else 'shipped'} definition of {type_name}"
            )
        self.writer.add_topic(topic, type_name, offered_qos=offered, type_description_hash=hash_string,
                              definition=definition)
        self._in_bag.add(topic)

    # --- in-process recording ----------------------------------------------------------------
    def local_sink(self, topic: str) -> Callable[[bytes], None] | None:
        """A function that records one serialized message of ``topic`` published in this process
        (log time = now on the node's clock, except under ``use_sim_time``: the message's stamp, since
        this process's time source is only updated between control periods); None when the topic is
        not recorded. The topic's DDS subscription (if any) is withdrawn: the sink is its one path
        into the bag, so nothing is recorded twice."""
        wanted = topic in self._pending or topic in self._subs or (
            self._regex is not None and self._regex.fullmatch(topic) is not None)
        type_name = contract.TOPIC_TYPES.get(topic)
        if not wanted or type_name is None:
            return None
        sub = self._subs.pop(topic, None)
        if sub is not None:
            self._reader.destroy_subscription(sub)
        self._pending = [t for t in self._pending if t != topic]
        self._local.add(topic)
        self._types[topic] = type_name
        stamp = self._stamp[topic] = _StampReader(type_name)
        sequence = itertools.count(1).__next__
        sim_time = bool(self.get_parameter("use_sim_time").value)
        now = self._clock_handle.get_now
        write = self.writer.write_serialized
        recorded = self.loss.recorded
        added = False

        def sink(data: bytes) -> None:
            # _on_message's work, without what only a DDS take needs
            nonlocal added
            number = sequence()
            self.received += 1
            publish_ns = stamp(data)
            log_ns = publish_ns if sim_time and publish_ns is not None else now().nanoseconds
            try:
                if not added:
                    self._ensure_bag_topic(topic)
                    added = True
                write(topic, data, log_ns, publish_ns)
            except BagError as exc:
                self._not_written(topic, exc)
                return
            recorded(topic, number)
            if topic in RECORD_KEYS:
                self.record[topic] = data
            if publish_ns is not None and publish_ns > self.newest_stamp_ns:
                self.newest_stamp_ns = publish_ns

        return sink

    # --- callbacks -----------------------------------------------------------------------------
    def _take_queued(self, deadline: float | None = None, past: Callable[[str, bytes, dict], bool] | None = None,
                     ended: dict[str, tuple[bytes, dict[str, Any]]] | None = None) -> int:
        """Record every message queued in the subscriptions (until ``deadline``, monotonic); with
        ``past``, the first message of a topic for which ``past(topic, data, info)`` holds is not
        recorded but goes into ``ended``, and a topic in ``ended`` is not taken from. Returns how many."""
        taken = 0
        for topic, sub in list(self._subs.items()):
            if ended is not None and topic in ended:
                continue
            stamp = self._stamp[topic]
            with sub.handle:
                while deadline is None or time.monotonic() < deadline:
                    got = sub.handle.take_message(sub.msg_type, True)
                    if got is None:
                        break
                    data, info = got
                    if past is not None and ended is not None and past(topic, data, info):
                        ended[topic] = got
                        break
                    self._on_message(topic, stamp, data, info.get("publication_sequence_number"))
                    taken += 1
        return taken

    def _on_message(self, topic: str, stamp: _StampReader, data: bytes, sequence: int | None = None) -> None:
        log_time_ns = self._clock_handle.get_now().nanoseconds
        self.received += 1
        writer = self.writer
        if writer.failed is not None:
            self.dropped += 1
            return
        try:
            if topic not in self._in_bag:
                self._ensure_bag_topic(topic)
            publish_ns = stamp(data)
            if publish_ns is not None:
                self.last_stamp_ns[topic] = publish_ns
                if publish_ns > self.newest_stamp_ns:
                    self.newest_stamp_ns = publish_ns
            writer.write_serialized(topic, data, log_time_ns, publish_ns)
            self.loss.recorded(topic, sequence)
            if topic in RECORD_KEYS:
                self.record[topic] = data
        except BagError as exc:
            self._not_written(topic, exc)

    def _not_written(self, topic: str, exc: BagError) -> None:
        """A message the bag refused: counted as dropped and logged."""
        self.dropped += 1
        if isinstance(exc, DiskFullError):
            self._disk_full(exc)
        else:
            self.get_logger().error(f"message on {topic} not recorded: {exc}", throttle_duration_sec=5.0)

    def _disk_full(self, exc: DiskFullError) -> None:
        """Logged once, with what to do."""
        if not self._disk_full_logged:
            self._disk_full_logged = True
            self.get_logger().error(
                f"{exc}. Recording stopped, the node keeps running; messages until now are kept in "
                f"{self.writer.mcap_path} — free space, stop the recorder and run `hybrid-sim bag repair {self.bag_path}`"
            )

    def _on_timer(self) -> None:
        if not self.context.ok():
            return
        try:
            self.writer.flush_if_due()
        except DiskFullError as exc:
            self._disk_full(exc)
        except BagError as exc:
            self.get_logger().error(f"flush failed: {exc}", throttle_duration_sec=5.0)
        if self._pending or self._regex is not None:
            self._discover()
        # like rosbag2, a topic with publishers enters the bag even before its first message
        for topic in self._subs:
            publishers = self.get_publishers_info_by_topic(topic)
            if len(publishers) > 1:
                self.loss.shared(topic)  # interleaved sequence numbers: loss not verifiable
            if topic not in self._in_bag and self.writer.failed is None and publishers:
                try:
                    self._ensure_bag_topic(topic)
                except BagError as exc:
                    self.get_logger().error(f"cannot add {topic} to the bag: {exc}", throttle_duration_sec=5.0)

    def finish(self) -> None:
        """At shutdown (the executor stopped, the context still valid): record what is still
        queued (:meth:`drain`), then finish the bag."""
        drained = self.drain()
        if drained:
            self.get_logger().info(f"recorded {drained} messages still queued at the stop")
        self.close()

    def drain(self, max_s: float = 5.0, settle_s: float = DRAIN_SETTLE_S) -> int:
        """Record the messages still queued in the subscriptions when the spin stopped (SIGINT /
        SIGTERM), so that the bag ends with whole control periods:

        1. every message whose DDS reception time is before this call (it reached the recorder
           before the stop; waited for until no message came for ``settle_s``);
        2. then the rest of the period in hand: later messages of each topic whose stamp is not
           after the newest stamp recorded in 1. (a publisher that got the same signal finishes its
           period). The first message of a topic stamped after that (published after the stop,
           when the publishers keep running) ends the topic's drain and is not recorded; a topic
           still behind that period is waited for up to ``DRAIN_LAG_S`` without a message.

        At most ``max_s`` in all. Returns how many were recorded."""
        deadline = time.monotonic() + max_s
        cutoff_ns = time.time_ns()  # DDS reception times are system time
        late: dict[str, tuple[bytes, dict[str, Any]]] = {}  # topic -> its first message received after the stop
        limit_ns = -1

        def after_stop(topic: str, data: bytes, info: dict) -> bool:
            return info.get("received_timestamp", 0) > cutoff_ns

        def after_period(topic: str, data: bytes, info: dict) -> bool:
            source_ns = self._stamp[topic](data)
            return source_ns is None or source_ns > limit_ns

        taken = self._drain_phase(deadline, settle_s, after_stop, late, lambda: False)
        limit_ns = self.newest_stamp_ns
        done: dict[str, tuple[bytes, dict[str, Any]]] = {}
        for topic, got in late.items():
            if after_period(topic, *got):
                done[topic] = got
            else:
                self._on_message(topic, self._stamp[topic], got[0], got[1].get("publication_sequence_number"))
                taken += 1

        def behind() -> bool:
            return any(self.last_stamp_ns.get(t, limit_ns) < limit_ns for t in self._subs if t not in done)

        return taken + self._drain_phase(deadline, settle_s, after_period, done, behind)

    def _drain_phase(self, deadline: float, settle_s: float, past: Callable[[str, bytes, dict], bool],
                     ended: dict[str, tuple[bytes, dict[str, Any]]], behind: Callable[[], bool]) -> int:
        """:meth:`_take_queued` until every topic has ended, ``deadline``, or no message came for
        ``settle_s`` (``DRAIN_LAG_S`` while ``behind()``). Returns how many were recorded."""
        taken = 0
        quiet_since = time.monotonic()
        while time.monotonic() < deadline and len(ended) < len(self._subs):
            try:
                got = self._take_queued(deadline, past, ended)
            except Exception as exc:  # noqa: BLE001 - the middleware refuses after shutdown: keep what we have
                rclpy.logging.get_logger("recorder").info(f"queues not drained ({exc})")
                return taken
            taken += got
            now = time.monotonic()
            if got:
                quiet_since = now
            elif now - quiet_since >= (DRAIN_LAG_S if behind() else settle_s):
                break
            else:
                time.sleep(0.01)  # samples received before the stop may still be on their way into the queues
        return taken

    def destroy_node(self) -> None:
        self._reader.destroy_node()
        super().destroy_node()

    def close(self) -> None:
        """Finish the bag (idempotent)."""
        if self.writer.closed:
            return
        logger = self.get_logger()  # the context is still valid (hybrid_sim.nodes.lifecycle)
        missing = self.loss.missing()
        custom = self.writer.metadata.custom_data
        custom.update(self.loss.custom_data())
        custom.update(record_updates(self.record, custom))  # the run's record, from its latched topics
        try:
            meta = self.writer.close()
            logger.info(f"bag closed: {meta.message_count} messages in {self.bag_path}")
        except BagError as exc:
            logger.error(f"bag could not be finished: {exc}; run `hybrid-sim bag repair {self.bag_path}`")
        if missing:
            logger.warning(
                f"bag INCOMPLETE: {sum(missing.values())} messages published but not recorded "
                f"({format_missing(missing)}); recorded in metadata.yaml custom_data"
            )
        if self.loss.unverified():
            logger.info(f"loss not verifiable (several publishers): {', '.join(self.loss.unverified())}")
        if self.dropped:
            logger.warning(f"{self.dropped} received messages were not recorded")


def _never_called(_msg: object) -> None:
    """Callback of the reader node's subscriptions (no executor spins that node)."""


def main(argv: list[str] | None = None) -> int:
    """Console script ``recorder``. Exit 0 on SIGINT/SIGTERM, any number of them (the bag is
    finished: :meth:`RecorderNode.finish`), 2 on bad parameters."""
    argv = list(sys.argv if argv is None else argv)
    return run_node_process("recorder", argv, lambda: [RecorderNode()], lambda executor, nodes: spin_until(executor),
                            start_errors=(ValueError, BagError))  # spins in C++ until SIGINT/SIGTERM (or shutdown)


if __name__ == "__main__":
    sys.exit(main())

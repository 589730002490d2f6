"""A rosbag2 MCAP bag's topics as raw messages (:class:`RawTopic`, log-time order), read through
:func:`hybrid_sim.bag.reader.iter_chunks` (docs/analysis.md, "How a bag is read")."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hybrid_sim.bag.errors import BagReadError
from hybrid_sim.bag.reader import (Channel, Header, Message, RawChunk, SalvageReport, Schema, Statistics, bag_files,
                                   iter_chunks)

from .errors import AnalysisError, reraise_corrupt
from .columns import ChannelInfo, ColumnAccumulator, RawTopic


@dataclass
class BagContents:
    """What :func:`read_bag` found: the channels and the raw topics."""

    path: Path
    metadata: dict | None  # parsed metadata.yaml (rosbag2_bagfile_information) if present
    topics: dict[str, RawTopic]
    all_topics: dict[str, ChannelInfo]  # every topic in the bag, read or not
    message_counts: dict[str, int]  # every topic in the bag -> message count (from the summary if known)
    truncated_files: list[Path] = field(default_factory=list)  # read without a summary (allow_truncated)


class _Accumulator:
    """Collects the messages of one topic, chunk by chunk, payloads copied back to back."""

    def __init__(self, sample_period_ns: int | None = None) -> None:
        self.log: list[np.ndarray] = []
        self.pub: list[np.ndarray] = []
        self.lengths: list[np.ndarray] = []
        self.blobs: list[bytes] = []
        self.period = sample_period_ns
        self.last_bucket: int | None = None
        self.seen = 0  # messages seen (kept or not)
        self.tail: tuple[int, int, bytes] | None = None  # the latest message seen (sampled topics)
        self.tail_kept = False

    def _sample(self, log: np.ndarray) -> np.ndarray:
        """Indices (into time-sorted ``log``) to keep: the first message of each sample period."""
        bucket = log // self.period
        keep = np.diff(bucket, prepend=-1 if self.last_bucket is None else self.last_bucket) != 0
        self.last_bucket = int(bucket[-1])
        return np.flatnonzero(keep)

    def _note_tail(self, log: int, pub: int, data: bytes, kept: bool) -> None:
        if self.tail is None or log >= self.tail[0]:
            self.tail, self.tail_kept = (log, pub, data), kept

    def add_records(self, data: bytes, log: np.ndarray, pub: np.ndarray, lengths: np.ndarray,
                    starts: np.ndarray) -> None:
        """Add a block of one topic's messages (never empty: _read_file passes those it found)."""
        self.seen += log.size
        mv = memoryview(data)
        if self.period:
            order = np.argsort(log, kind="stable")
            sel = self._sample(log[order])
            keep = order[sel]
            j = int(order[-1])
            self._note_tail(int(log[j]), int(pub[j]), bytes(mv[int(starts[j]) : int(starts[j]) + int(lengths[j])]),
                            bool(sel.size and sel[-1] == order.size - 1))
            log, pub, lengths, starts = log[keep], pub[keep], lengths[keep], starts[keep]
        self.blobs.append(b"".join([mv[s : s + n] for s, n in zip(starts.tolist(), lengths.tolist())]))
        self.log.append(log)
        self.pub.append(pub)
        self.lengths.append(lengths)

    def finish(self, channel: ChannelInfo) -> RawTopic:
        if self.tail is not None and not self.tail_kept:  # sampled topics always keep their last message
            lg, pb, data = self.tail
            self.log.append(np.array([lg], dtype=np.int64))
            self.pub.append(np.array([pb], dtype=np.int64))
            self.lengths.append(np.array([len(data)], dtype=np.int64))
            self.blobs.append(data)
        log = np.concatenate(self.log) if self.log else np.zeros(0, np.int64)
        pub = np.concatenate(self.pub) if self.pub else np.zeros(0, np.int64)
        lengths = np.concatenate(self.lengths) if self.lengths else np.zeros(0, np.int64)
        starts = np.zeros(lengths.size, dtype=np.int64)
        if lengths.size:
            np.cumsum(lengths[:-1], out=starts[1:])
        blob = self.blobs[0] if len(self.blobs) == 1 else b"".join(self.blobs)
        self.blobs = []
        buffer = np.frombuffer(blob, dtype=np.uint8)
        order = np.argsort(log, kind="stable")
        if np.any(order != np.arange(order.size)):
            log, pub, starts, lengths = log[order], pub[order], starts[order], lengths[order]
        return RawTopic(channel=channel, log_time_ns=log.astype(np.int64), publish_time_ns=pub.astype(np.int64),
                        buffer=buffer, starts=starts, lengths=lengths, total_count=self.seen)


def _channel_info(channel, schema) -> ChannelInfo:
    return ChannelInfo(
        topic=channel.topic,
        type_name=schema.name if schema is not None else "",
        schema_encoding=schema.encoding if schema is not None else "",
        schema_data=bytes(schema.data) if schema is not None else b"",
        message_encoding=channel.message_encoding,
        metadata=dict(channel.metadata),
    )


def _read_file(path: Path, want: set[str] | None, accs: dict, infos: dict[str, ChannelInfo],
               counts: dict[str, int], sample: dict[str, int], columnar: dict,
               allow_truncated: bool = False) -> bool:
    """Add one MCAP file's messages to ``accs`` and its counts to ``counts``; True if it was read
    without a summary (truncated)."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    wanted: dict[int, str] = {}  # channel id -> topic, of the channels read
    loose: dict[str, list[tuple[int, int, bytes]]] = {}
    counted = False  # message counts come from the summary's statistics

    def register(channel: Channel) -> None:
        info = _channel_info(channel, schemas.get(channel.schema_id))
        old = infos.get(info.topic)
        if old is not None and old.type_name != info.type_name:
            raise AnalysisError(f"{path}: topic {info.topic} has two types ({old.type_name}, {info.type_name})")
        infos.setdefault(info.topic, info)
        channels[channel.id] = channel
        if info.message_encoding != "cdr" or info.schema_encoding != "ros2msg":
            return
        if want is not None and info.topic not in want:
            return
        if info.topic not in accs:
            if info.topic in columnar:
                accs[info.topic] = ColumnAccumulator(info, columnar[info.topic])
            else:
                accs[info.topic] = _Accumulator(sample.get(info.topic))
        wanted[channel.id] = info.topic

    state = SalvageReport()
    for record in iter_chunks(path, state, want, allow_truncated=allow_truncated):
        if isinstance(record, RawChunk):
            by_topic: dict[str, list[np.ndarray]] = {}
            for cid, offsets in record.message_offsets(wanted if counted else channels).items():
                if not counted:
                    counts[channels[cid].topic] = counts.get(channels[cid].topic, 0) + int(offsets.size)
                if offsets.size and cid in wanted:
                    by_topic.setdefault(wanted[cid], []).append(offsets)
            for topic, parts in by_topic.items():
                log, pub, starts, lengths = record.message_fields(np.sort(np.concatenate(parts)) if len(parts) > 1 else parts[0])
                accs[topic].add_records(record.data, log, pub, lengths, starts)
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is not None:
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if record.channel_id in wanted:
                    loose.setdefault(wanted[record.channel_id], []).append(
                        (record.log_time, record.publish_time, bytes(record.data)))
        elif isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            if record.id not in channels:
                register(record)
        elif isinstance(record, Statistics):
            counted = True
            for cid, n in record.channel_message_counts.items():
                if cid in channels:
                    counts[channels[cid].topic] = counts.get(channels[cid].topic, 0) + n
        elif isinstance(record, Header) and record.profile != "ros2":
            raise AnalysisError(f"{path}: MCAP profile '{record.profile}' is not 'ros2' (not a rosbag2 MCAP file)")
    for topic, msgs in loose.items():  # messages outside chunks: one block per topic
        lengths = np.array([len(m[2]) for m in msgs], dtype=np.int64)
        starts = np.concatenate(([0], np.cumsum(lengths[:-1]))).astype(np.int64)
        accs[topic].add_records(b"".join(m[2] for m in msgs), np.array([m[0] for m in msgs], dtype=np.int64),
                                np.array([m[1] for m in msgs], dtype=np.int64), lengths, starts)
    return not state.complete


@reraise_corrupt
def read_bag(path: Path | str, topics: Iterable[str] | None = None,
             sample_period_s: dict[str, float] | None = None,
             columnar: dict[str, tuple[str, ...] | None] | None = None,
             allow_truncated: bool = False) -> BagContents:
    """Read the messages of ``topics`` (default: all CDR topics) of the bag at ``path``.

    ``sample_period_s``: topics of which only the first message of every period of log time (and the
    last) is kept. ``columnar``: ``{topic: field prefixes or None}`` decoded into columns while reading
    (:class:`~hybrid_sim.analysis.columns.ColumnTopic`, no payload copies). ``allow_truncated``: read a
    file without a valid summary up to its last complete chunk. Raises :class:`AnalysisError` (one line
    naming the file) for a missing, empty, non-MCAP, non-``ros2``, truncated or corrupt file.
    """
    path = Path(path)
    try:
        files, meta = bag_files(path)
    except BagReadError as exc:
        raise AnalysisError(str(exc)) from None
    want = set(topics) if topics is not None else None
    accs: dict = {}
    infos: dict[str, ChannelInfo] = {}
    counts: dict[str, int] = {}
    sample = {t: max(1, int(p * 1e9)) for t, p in (sample_period_s or {}).items()}
    truncated_files = []
    for f in files:
        try:
            if _read_file(f, want, accs, infos, counts, sample, dict(columnar or {}), allow_truncated):
                truncated_files.append(f)
        except BagReadError as exc:
            raise AnalysisError(str(exc) if str(f) in str(exc) else f"{f}: {exc}") from None
    raw = {topic: acc.finish(infos[topic]) for topic, acc in accs.items()}
    for topic, rt in raw.items():
        counts[topic] = rt.total_count
    return BagContents(path=path, metadata=meta.to_node() if meta else None, topics=raw, all_topics=infos,
                       message_counts=counts, truncated_files=truncated_files)

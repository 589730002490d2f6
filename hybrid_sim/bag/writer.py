"""Write rosbag2 (Jazzy, metadata version 9) bags with the MCAP storage, without ROS: the layout,
the MCAP conventions and the crash safety (wall-clock flush, disk full) are in docs/bags.md.
"""

from __future__ import annotations

import errno
import functools
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from hybrid_sim.interface import topics as topic_contract
from hybrid_sim.bag import msgdefs
from hybrid_sim.bag.errors import BagWriteError, DiskFullError, MessageEncodeError, UnknownTopicError
from hybrid_sim.bag.mcap_file import COMPRESSIONS, McapFile
from hybrid_sim.bag.metadata import (
    BagMetadata,
    QosProfile,
    TopicInfo,
    serialize_qos_profiles,
    write_metadata_yaml,
)

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
METADATA_RECORD = "rosbag2"
MAX_CHUNK_DURATION_S = 1.0
DEFAULT_CHUNK_SIZE = 768 * 1024  # libmcap's default chunk size, which rosbag2 uses


@functools.lru_cache(maxsize=None)
def _dist_version(name: str) -> str:
    """The installed version of distribution ``name`` (kept per process: the code imported is that version's)."""
    try:
        return version(name)
    except PackageNotFoundError:
        return "unknown"


def default_offered_qos(topic: str) -> list[QosProfile]:
    """The QoS the simulator's publishers offer on ``topic``, as ``ros2 bag record`` records it
    from the graph (history unknown, depth 0): reliable everywhere, transient-local for the
    latched topics (``LATCHED_TOPICS``; see ``hybrid_sim/nodes/qos.py``)."""
    durability = "transient_local" if topic in topic_contract.LATCHED_TOPICS else "volatile"
    return [QosProfile(reliability="reliable", durability=durability)]


class _Sink:
    """Unbuffered output (a SIGKILL cannot lose a chunk already handed over); ENOSPC/EDQUOT/EFBIG
    become :class:`DiskFullError`; remembers the offset of the last complete write."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except OSError as exc:
            raise BagWriteError(f"cannot create {path}: {exc.strerror or exc}") from None
        self.offset = 0
        self.good_offset = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        written = 0
        while written < len(view):
            try:
                n = os.write(self._fd, view[written:])
            except OSError as exc:
                if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
                    what = "file size limit reached" if exc.errno == errno.EFBIG else "disk full"
                    raise DiskFullError(
                        f"{what} writing {self.path} at offset {self.offset + written}: "
                        f"{exc.strerror} (a write of {len(view)} bytes); data up to offset {self.good_offset} is intact"
                    ) from None
                raise BagWriteError(f"cannot write {self.path} at offset {self.offset + written}: {exc.strerror or exc}") from None
            written += n
        self.offset += written
        self.good_offset = self.offset
        return written

    def tell(self) -> int:
        return self.offset

    def flush(self) -> None:
        """Nothing is buffered in user space."""

    def truncate_to_good(self) -> None:
        try:
            os.ftruncate(self._fd, self.good_offset)
        except OSError:
            pass
        self.offset = self.good_offset

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


@dataclass(frozen=True)
class MessageArrays:
    """Messages in order, as arrays: message ``m`` is on ``topics[topic_index[m]]``, its CDR bytes
    ``pools[pool_index[m]][starts[m]:starts[m] + lengths[m]]`` (uint8 arrays: a topic's messages stay
    in the array they were encoded in), received at ``log_time_ns[m]`` and stamped
    ``publish_time_ns[m]`` (int64 ns). ``next_log_time_ns``: no message written after these has an
    earlier log time (None: not known), so :meth:`BagWriter.write_messages` closes a last chunk that
    is full by then at once, as the next message would (a later earlier message only ends that
    chunk early). Built by :meth:`interleave`; iterating gives ``(topic, bytes, log_time_ns,
    publish_time_ns)`` per message, as :meth:`BagWriter.write_batch` takes them."""

    topics: tuple[str, ...]
    topic_index: np.ndarray
    pools: tuple[np.ndarray, ...]
    pool_index: np.ndarray
    starts: np.ndarray
    lengths: np.ndarray
    log_time_ns: np.ndarray
    publish_time_ns: np.ndarray
    next_log_time_ns: int | None = None

    @classmethod
    def interleave(cls, stamps_ns: np.ndarray, blocks: Sequence[tuple[str, np.ndarray, Any]],
                   next_log_time_ns: int | None = None) -> MessageArrays:
        """The messages of periods ``0..len(stamps_ns) - 1`` in period order, within a period in
        the order of ``blocks``; log and publish time = the period's stamp. A block is ``(topic,
        periods, data)``: the periods (increasing) that have a message of it, and their data as a
        ``(len(periods), size)`` uint8 array (one row per message, kept as the block's pool) or a
        list of bytes (joined into one)."""
        stamps = np.asarray(stamps_ns, dtype=np.int64)
        topics = tuple(dict.fromkeys(topic for topic, _, _ in blocks))
        present = np.zeros((len(stamps), len(blocks)), dtype=bool)
        for b, (topic, periods, data) in enumerate(blocks):
            periods = np.asarray(periods, dtype=np.int64)
            if len(periods) != len(data) or np.any(np.diff(periods) <= 0):
                raise ValueError(f"{topic}: {len(data)} messages for {len(periods)} periods, or periods not increasing")
            present[periods, b] = True
        position = (np.cumsum(present.ravel()) - 1).reshape(present.shape)
        n = int(present.sum())
        topic_index = np.empty(n, dtype=np.int64)
        pool_index = np.empty(n, dtype=np.int64)
        starts = np.empty(n, dtype=np.int64)
        lengths = np.empty(n, dtype=np.int64)
        period_of = np.empty(n, dtype=np.int64)
        pools: list[np.ndarray] = []
        for b, (topic, periods, data) in enumerate(blocks):
            at = position[periods, b]
            topic_index[at] = topics.index(topic)
            pool_index[at] = b
            period_of[at] = periods
            if isinstance(data, np.ndarray):
                k, size = data.shape
                pools.append(np.ascontiguousarray(data, dtype=np.uint8).reshape(-1))
                starts[at] = np.arange(k, dtype=np.int64) * size
                lengths[at] = size
            else:
                sizes = np.fromiter(map(len, data), dtype=np.int64, count=len(data))
                pools.append(np.frombuffer(bytearray(b"".join(data)), dtype=np.uint8))  # writable: one array type
                starts[at] = np.cumsum(sizes) - sizes
                lengths[at] = sizes
        times = stamps[period_of]
        return cls(topics, topic_index, tuple(pools), pool_index, starts, lengths, times, times, next_log_time_ns)

    def __len__(self) -> int:
        return len(self.topic_index)

    def __iter__(self):
        pools, topics = self.pools, self.topics
        for index, pool, start, length, log_ns, publish_ns in zip(
                self.topic_index.tolist(), self.pool_index.tolist(), self.starts.tolist(), self.lengths.tolist(),
                self.log_time_ns.tolist(), self.publish_time_ns.tolist()):
            yield topics[index], pools[pool][start:start + length].tobytes(), log_ns, publish_ns


@dataclass
class _Topic:
    info: TopicInfo
    channel_id: int


class BagWriter:
    """Write one rosbag2 bag folder: :meth:`add_topic` for each topic, a ``write*`` method per message
    or batch, then :meth:`close` (or use it as a context manager)."""

    def __init__(
        self,
        bag_dir: str | os.PathLike[str],
        *,
        compression: str = "zstd",
        chunk_duration_s: float = 0.5,
        chunk_size_bytes: int = DEFAULT_CHUNK_SIZE,
        custom_data: Mapping[str, str] | None = None,
        wall_clock_chunks: bool = True,
    ) -> None:
        if compression not in COMPRESSIONS:
            raise BagWriteError(f"compression must be one of {sorted(COMPRESSIONS)}, got {compression!r}")
        if not (0.0 < float(chunk_duration_s) <= MAX_CHUNK_DURATION_S):
            raise BagWriteError(f"chunk_duration_s must be in (0, {MAX_CHUNK_DURATION_S}] s, got {chunk_duration_s!r}")
        if chunk_size_bytes <= 0:
            raise BagWriteError(f"chunk_size_bytes must be > 0, got {chunk_size_bytes!r}")
        self.bag_dir = Path(bag_dir)
        if self.bag_dir.exists():
            raise BagWriteError(f"bag directory already exists ({self.bag_dir}), can't overwrite an existing bag")
        try:
            self.bag_dir.mkdir(parents=True)
        except OSError as exc:
            raise BagWriteError(f"cannot create bag directory {self.bag_dir}: {exc.strerror or exc}") from None
        self.mcap_path = self.bag_dir / f"{self.bag_dir.name}_0.mcap"  # rosbag2's name of the first storage file
        self.chunk_duration_ns = int(round(float(chunk_duration_s) * 1e9))
        # a chunk open this long on the wall clock is closed (a live recording's crash-safety);
        # without the rule (a headless run's bag) the chunks, and so the bytes, depend on log time alone
        self._chunk_duration_s = float(chunk_duration_s) if wall_clock_chunks else math.inf
        self.metadata = BagMetadata(relative_file_paths=[self.mcap_path.name], custom_data=dict(custom_data or {}))
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._chunk_messages = 0
        self._chunk_first_log_ns = 0
        self._chunk_opened_s = 0.0
        self._failed: BagWriteError | None = None
        self._closed = False
        self.dropped_messages = 0
        self._chunk_size = int(chunk_size_bytes)
        self._sink = _Sink(self.mcap_path)
        self._mcap = McapFile(self._sink, chunk_size=self._chunk_size, compression=compression)

        def start() -> None:
            library = f"hybrid_sim {_dist_version('hybrid_sim')}; mcap-python {_dist_version('mcap')}"
            self._mcap.start(profile=PROFILE, library=library)
            self._write_metadata_record()

        self._guard(start)

    # --- state ---------------------------------------------------------------------------------
    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def failed(self) -> BagWriteError | None:
        """The write error that turned this writer off (e.g. :class:`DiskFullError`), or None."""
        return self._failed

    def _guard(self, action):
        if self._failed is not None:
            raise self._failed
        try:
            return action()
        except BagWriteError as exc:
            self._fail(exc)
            raise

    def _fail(self, exc: BagWriteError) -> None:
        """Turn the writer off after a write error; the file is cut back to its last complete write."""
        self._failed = exc
        self._sink.truncate_to_good()

    def _write_metadata_record(self) -> None:
        self._mcap.add_metadata(METADATA_RECORD, {"serialized_metadata": self.metadata.serialized()})

    # --- topics --------------------------------------------------------------------------------
    def add_topic(
        self,
        topic: str,
        type_name: str | None = None,
        *,
        offered_qos: Sequence[QosProfile] | None = None,
        type_description_hash: str | None = None,
        definition: str | None = None,
    ) -> None:
        """Create a topic (schema + channel). ``type_name`` defaults to the topic contract's type;
        the QoS to :func:`default_offered_qos`, the hash to :func:`~hybrid_sim.bag.msgdefs.type_hash`, the definition to the
        shipped ``msg_defs`` one. Adding an existing topic with the same type does nothing."""
        self._check_open()
        if not topic.startswith("/"):
            raise BagWriteError(f"topic name must be absolute, got {topic!r}")
        if type_name is None:
            if topic not in topic_contract.TOPIC_TYPES:
                raise UnknownTopicError(f"topic {topic!r} is not in hybrid_sim.interface.topics.TOPIC_TYPES; pass its type")
            type_name = topic_contract.TOPIC_TYPES[topic]
        msgdefs.split_type_name(type_name)
        if topic in self._topics:
            existing = self._topics[topic].info.type
            if existing != type_name:
                raise BagWriteError(f"topic {topic!r} already added with type {existing!r}, not {type_name!r}")
            return
        qos = list(default_offered_qos(topic) if offered_qos is None else offered_qos)
        hash_string = msgdefs.type_hash(type_name) if type_description_hash is None else type_description_hash
        info = TopicInfo(name=topic, type=type_name, offered_qos_profiles=qos, type_description_hash=hash_string)

        def register() -> int:
            if type_name not in self._schemas:
                text = msgdefs.full_text(type_name) if definition is None else definition
                self._schemas[type_name] = self._mcap.register_schema(
                    name=type_name, encoding=SCHEMA_ENCODING, data=text.encode("utf-8")
                )
            return self._mcap.register_channel(
                topic=topic,
                message_encoding=MESSAGE_ENCODING,
                schema_id=self._schemas[type_name],
                metadata={
                    "offered_qos_profiles": serialize_qos_profiles(qos),
                    "topic_type_hash": hash_string,
                },
            )

        channel_id = self._guard(register)
        self._topics[topic] = _Topic(info=info, channel_id=channel_id)
        self.metadata.topics.append(info)

    # --- messages ------------------------------------------------------------------------------
    def write_serialized(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Append one message: CDR ``data`` on a topic already added (:class:`UnknownTopicError`
        otherwise), received at ``log_time_ns`` (ROS clock, an int >= 0), stamped ``publish_time_ns``
        (an int, or None: ``log_time_ns``), sequence 0; no per-call conversions (the recorder's call)."""
        self._append_all(((topic, data, log_time_ns, publish_time_ns),))

    def write_batch(self, messages: Sequence[tuple[str, bytes, int, int | None]]) -> None:
        """:meth:`write_serialized` for each ``(topic, data, log_time_ns, publish_time_ns)`` of
        ``messages`` in order, in one call: the same checks per message (the first refused one
        raises, after the messages before it were written), the same chunks and metadata counts.
        The wall clock of the chunk-duration rule is read once per batch: give it messages that
        arrive together (e.g. one control period's), not a backlog."""
        self._append_all(messages)

    def write_messages(self, messages: MessageArrays) -> None:
        """:meth:`write_batch` for ``messages``, the same bytes, chunks and metadata counts, in bulk
        (the chunk ends found on the arrays, the wall clock read once); where a chunk would exceed
        ``chunk_size_bytes``, chunk by chunk. Messages :meth:`write_batch` would refuse, or log times
        that decrease, go through :meth:`write_batch` itself (which raises at the first refused one)."""
        self._check_open()
        n = len(messages)
        if self._failed is not None:
            self.dropped_messages += n
            raise self._failed
        if n == 0:
            return
        found = [self._topics.get(topic) for topic in messages.topics]
        log = np.asarray(messages.log_time_ns, dtype=np.int64)
        publish = np.asarray(messages.publish_time_ns, dtype=np.int64)
        lengths = np.asarray(messages.lengths, dtype=np.int64)
        if (None in found or int(log[0]) < 0 or int(publish.min()) < 0 or int(lengths.min()) < 4
                or np.any(np.diff(log) < 0) or (self._chunk_messages and int(log[0]) < self._chunk_first_log_ns)):
            self._append_all(list(messages))
            return
        entries = [entry for entry in found if entry is not None]
        topic_index = np.asarray(messages.topic_index, dtype=np.int64)
        channel_ids = np.array([entry.channel_id for entry in entries], dtype=np.int64)[topic_index]
        starts = np.asarray(messages.starts, dtype=np.int64)
        pools, pool_index = messages.pools, np.asarray(messages.pool_index, dtype=np.int64)
        sink = self._sink
        now = time.monotonic()
        if self._chunk_messages and (int(log[0]) - self._chunk_first_log_ns >= self.chunk_duration_ns
                                     or now - self._chunk_opened_s >= self._chunk_duration_s):
            self.flush()
        # the chunk ends on log time: a chunk holds chunk_duration_s from its first message
        first_log = self._chunk_first_log_ns if self._chunk_messages else int(log[0])
        ends: list[int] = []
        end = 0
        while end < n:
            end += int(np.searchsorted(log[end:], first_log + self.chunk_duration_ns))
            ends.append(end)
            if end < n:
                first_log = int(log[end])
        following = messages.next_log_time_ns  # the last chunk is full by then: closed now, as by that message
        close_last = following is not None and following - first_log >= self.chunk_duration_ns
        try:
            added_in_chunks = self._mcap.add_chunks(channel_ids, log, publish, pools, pool_index, starts, lengths, ends,
                                                    close_last=close_last)
        except BagWriteError as exc:  # a chunk could not be written
            self._fail(exc)
            raise
        if added_in_chunks and close_last:
            self._chunk_messages = 0
        elif added_in_chunks:
            last = ends[-2] if len(ends) > 1 else 0  # the first message of the chunk left open
            if len(ends) > 1 or self._chunk_messages == 0:
                self._chunk_first_log_ns, self._chunk_opened_s = int(log[last]), now
            self._chunk_messages = (self._chunk_messages if len(ends) == 1 else 0) + n - last
        i = n if added_in_chunks else 0
        while i < n:  # a chunk would exceed chunk_size_bytes: chunk by chunk, closed by size as write_batch does
            if self._chunk_messages and (int(log[i]) - self._chunk_first_log_ns >= self.chunk_duration_ns
                                         or now - self._chunk_opened_s >= self._chunk_duration_s):
                self.flush()
            if self._chunk_messages == 0:
                self._chunk_first_log_ns = int(log[i])
                self._chunk_opened_s = now
            end = i + int(np.searchsorted(log[i:], self._chunk_first_log_ns + self.chunk_duration_ns, side="left"))
            before = sink.offset
            try:
                added = self._mcap.add_messages(channel_ids[i:end], log[i:end], publish[i:end], pools, pool_index[i:end],
                                                starts[i:end], lengths[i:end])
            except BagWriteError as exc:  # a chunk closed by size could not be written
                self._fail(exc)
                raise
            self._chunk_messages = 0 if sink.offset != before else self._chunk_messages + added
            i += added
        for entry, count in zip(entries, np.bincount(topic_index, minlength=len(entries)).tolist()):
            entry.info.message_count += count
        md = self.metadata
        md.observe(int(log[0]))  # the log times do not decrease: the others only extend the duration
        md.duration_ns = max(md.duration_ns, int(log[-1]) - md.starting_time_ns)
        md.message_count += n - 1

    def _append_all(self, messages: Sequence[tuple[str, bytes, int, int | None]]) -> None:
        """Append ``messages`` (topic, CDR bytes, log time, publish time or None), each with the
        write_serialized checks; a chunk is closed before a message ``chunk_duration_s`` of log time
        after the chunk's first one, or when the chunk has been open that long on the wall clock
        (read once per call), and by the MCAP file when it exceeds ``chunk_size_bytes``."""
        if self._closed:  # inline (not _check_open): the recorder's per-message path
            raise BagWriteError(f"bag {self.bag_dir} is already closed")
        if self._failed is not None:
            self.dropped_messages += len(messages)
            raise self._failed
        topics = self._topics
        sink = self._sink
        md = self.metadata
        now = time.monotonic()
        for topic, data, log_time_ns, publish_time_ns in messages:
            entry = topics.get(topic)
            if entry is None:
                raise UnknownTopicError(f"topic {topic!r} was not added; call add_topic(topic, type) first")
            if log_time_ns < 0:
                raise BagWriteError(f"log_time_ns must be >= 0, got {log_time_ns} on {topic}")
            if len(data) < 4:
                raise MessageEncodeError(
                    f"{entry.info.type}: serialized message of {len(data)} bytes is shorter than a CDR header")
            if publish_time_ns is None:
                publish_time_ns = log_time_ns
            if not 0 <= publish_time_ns < 1 << 64:
                raise BagWriteError(f"publish_time_ns must be in [0, 2**64), got {publish_time_ns} on {topic}")
            if self._chunk_messages and (abs(log_time_ns - self._chunk_first_log_ns) >= self.chunk_duration_ns
                                         or now - self._chunk_opened_s >= self._chunk_duration_s):
                self.flush()
            if self._chunk_messages == 0:
                self._chunk_first_log_ns = log_time_ns
                self._chunk_opened_s = now
            before = sink.offset
            try:
                self._mcap.add_message(entry.channel_id, log_time_ns, data, publish_time_ns)
            except BagWriteError as exc:  # a chunk closed by size could not be written
                self._fail(exc)
                raise
            self._chunk_messages = 0 if sink.offset != before else self._chunk_messages + 1
            entry.info.message_count += 1
            if md.message_count and log_time_ns >= md.starting_time_ns:
                if log_time_ns - md.starting_time_ns > md.duration_ns:
                    md.duration_ns = log_time_ns - md.starting_time_ns
                md.message_count += 1
            else:
                md.observe(log_time_ns)

    def flush(self) -> None:
        """Close the open chunk (if it has messages) and hand it to the kernel."""
        self._check_open()
        if self._chunk_messages == 0:
            return
        self._guard(self._mcap.flush)
        self._chunk_messages = 0

    def flush_if_due(self) -> bool:
        """Flush when the open chunk has been open ``chunk_duration_s`` of wall time; call this
        periodically when messages may stop arriving. Returns True if a chunk was written."""
        if self._closed or self._failed is not None or self._chunk_messages == 0:
            return False
        if time.monotonic() - self._chunk_opened_s >= self._chunk_duration_s:
            self.flush()
            return True
        return False

    # --- closing -------------------------------------------------------------------------------
    def close(self) -> BagMetadata:
        """Finish the MCAP file (last chunk, metadata record, summary, footer) and write
        ``metadata.yaml``. After a write failure the file is left as it was (readable up to the last
        complete chunk; run ``hybrid-sim bag repair``) and the error is raised again."""
        if self._closed:
            return self.metadata
        self._closed = True
        if self._failed is None:
            try:
                if self._chunk_messages:
                    self._mcap.flush()
                self._write_metadata_record()
                self._mcap.finish()
            except BagWriteError as exc:
                self._fail(exc)
        self._sink.close()
        if self._failed is not None:
            raise self._failed
        try:
            write_metadata_yaml(self.bag_dir, self.metadata)
        except OSError as exc:
            raise BagWriteError(f"cannot write {self.bag_dir / 'metadata.yaml'}: {exc.strerror or exc}") from None
        return self.metadata

    def _check_open(self) -> None:
        if self._closed:
            raise BagWriteError(f"bag {self.bag_dir} is already closed")

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

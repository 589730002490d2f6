"""Reading rosbag2 MCAP bags into per-topic arrays of raw messages, without a ROS graph.

A bag is either a rosbag2 folder (``metadata.yaml`` listing its ``.mcap`` files in
``relative_file_paths``; a folder without ``metadata.yaml`` is read through its ``*.mcap`` files) or a
bare ``.mcap`` file. Files are read with the ``mcap`` library (magic, header and profile check, summary,
chunk indexes, chunk records); the messages of each chunk are located with one pass over the
decompressed chunk (MCAP's record framing: opcode, u64 length) and copied out with numpy, so the cost
per message is a few hundred nanoseconds. Files without a chunk index fall back to ``mcap``'s
streaming reader.

The result is one :class:`RawTopic` per topic: log and publish times (ns) and the serialized CDR
payloads, grouped by payload length as 2-D ``uint8`` arrays (one row per message), ready for the
columnar decoder in :mod:`hybrid_sim.analysis.columns`. Messages are in log-time order.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import AnalysisError, reraise_corrupt
from .raw import ChannelInfo, RawTopic

__all__ = ["BagContents", "ChannelInfo", "RawTopic", "find_mcap_files", "read_bag"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_MESSAGE = 0x05
_MSG_HEADER = 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time


@dataclass
class BagContents:
    """What :func:`read_bag` found: the files read, the channels and the raw topics."""

    path: Path
    files: list[Path]
    metadata: dict | None  # parsed metadata.yaml (rosbag2_bagfile_information) if present
    topics: dict[str, RawTopic]
    all_topics: dict[str, ChannelInfo]  # every topic in the bag, read or not
    message_counts: dict[str, int]  # every topic in the bag -> message count (from the summary if known)
    truncated_files: list[Path] = field(default_factory=list)  # read without a summary (allow_truncated)


def find_mcap_files(path: Path | str) -> tuple[list[Path], dict | None]:
    """The MCAP files of a bag (folder or bare file) and its parsed metadata.yaml, if any."""
    path = Path(path)
    if not path.exists():
        raise AnalysisError(f"{path}: no such file or directory")
    if path.is_file():
        return [path], None
    meta_path = path / "metadata.yaml"
    if meta_path.is_file():
        from hybrid_sim.bag.errors import BagReadError
        from hybrid_sim.bag.metadata import BagMetadata, resolve_bag_files
        from hybrid_sim.safe_yaml import YamlError, load_yaml_file

        try:
            meta = load_yaml_file(meta_path)
            info = meta["rosbag2_bagfile_information"]
            BagMetadata.from_node(info)  # the shape, checked once
        except YamlError as exc:
            raise AnalysisError(f"not a rosbag2 metadata file: {exc}") from None
        except BagReadError as exc:
            raise AnalysisError(f"{meta_path}: not a rosbag2 metadata file: {exc}") from None
        except (KeyError, TypeError) as exc:
            raise AnalysisError(f"{meta_path}: not a rosbag2 metadata file ({type(exc).__name__})") from None
        storage = info.get("storage_identifier", "mcap")
        if storage != "mcap":
            raise AnalysisError(f"{meta_path}: storage '{storage}' is not supported (only 'mcap')")
        mode = str(info.get("compression_mode") or "").upper()
        if mode in ("FILE", "MESSAGE"):
            raise AnalysisError(
                f"{meta_path}: rosbag2 compression_mode {mode} ({info.get('compression_format') or '?'}) is not "
                "supported; decompress the bag first (e.g. 'ros2 bag convert'), chunk compression inside MCAP is")
        rel = info.get("relative_file_paths") or [f.get("path") if isinstance(f, dict) else f for f in info.get("files") or []]
        try:
            files = resolve_bag_files(path, rel)
        except BagReadError as exc:
            raise AnalysisError(str(exc)) from None
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise AnalysisError(f"{meta_path}: listed file(s) missing: {', '.join(missing)}")
        if not files:
            raise AnalysisError(f"{meta_path}: lists no bag files")
        return files, info
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise AnalysisError(f"{path}: neither metadata.yaml nor *.mcap files in this folder")
    return files, None


def _decompress(chunk, file_size: int) -> bytes:
    """The chunk's records, decompressed within the cap of :mod:`hybrid_sim.bag.limits`."""
    from hybrid_sim.bag.errors import BagReadError
    from hybrid_sim.bag.limits import decompress_chunk

    try:
        return decompress_chunk(chunk, file_size, validate_crc=False)
    except BagReadError as exc:
        raise AnalysisError(f"corrupt chunk: {exc}") from None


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
        prev = np.empty_like(bucket)
        prev[0] = -1 if self.last_bucket is None else self.last_bucket
        prev[1:] = bucket[:-1]
        keep = bucket != prev
        self.last_bucket = int(bucket[-1])
        return np.flatnonzero(keep)

    def _note_tail(self, log: int, pub: int, data: bytes, kept: bool) -> None:
        if self.tail is None or log >= self.tail[0]:
            self.tail, self.tail_kept = (log, pub, data), kept

    def add_records(self, data: bytes, log: np.ndarray, pub: np.ndarray, lengths: np.ndarray,
                    starts: np.ndarray) -> None:
        if log.size == 0:
            return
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

    def add_messages(self, msgs: list[tuple[int, int, bytes]]) -> None:
        if not msgs:
            return
        self.seen += len(msgs)
        if self.period:
            msgs = sorted(msgs, key=lambda m: m[0])
            keep = self._sample(np.array([m[0] for m in msgs], dtype=np.int64))
            self._note_tail(*msgs[-1], kept=bool(keep.size and keep[-1] == len(msgs) - 1))
            msgs = [msgs[k] for k in keep]
        self.log.append(np.array([m[0] for m in msgs], dtype=np.int64))
        self.pub.append(np.array([m[1] for m in msgs], dtype=np.int64))
        self.lengths.append(np.array([len(m[2]) for m in msgs], dtype=np.int64))
        self.blobs.append(b"".join(m[2] for m in msgs))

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
                        buffer=buffer, starts=starts, lengths=lengths, total_count=self.seen,
                        sampled=bool(self.period))


def _gather_u64(buf: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    return buf[offsets[:, None] + np.arange(8)].copy().view("<u8").reshape(-1)


def _merge(found: dict[int, np.ndarray], wanted: dict[int, str]) -> dict[str, np.ndarray]:
    out: dict[str, list[np.ndarray]] = {}
    for cid, offs in found.items():
        out.setdefault(wanted[cid], []).append(offs)
    return {t: (np.sort(np.concatenate(v)) if len(v) > 1 else np.sort(v[0])) for t, v in out.items()}


def _scan_chunk(data: bytes, wanted: dict[int, str]) -> dict[str, np.ndarray]:
    """Offsets of the Message records of the wanted channels in a decompressed chunk (one pass)."""
    found: dict[int, list[int]] = {cid: [] for cid in wanted}
    unpack = struct.Struct("<BQH").unpack_from
    end = len(data)
    pos = 0
    while pos + 9 <= end:
        if pos + 11 <= end:
            op, length, cid = unpack(data, pos)
        else:
            op, length = struct.unpack_from("<BQ", data, pos)
            cid = -1
        if op == _OP_MESSAGE:
            lst = found.get(cid)
            if lst is not None:
                lst.append(pos)
        pos += 9 + length
    if pos != end:
        raise AnalysisError("corrupt chunk: record framing does not end at the chunk end")
    return _merge({cid: np.asarray(v, dtype=np.int64) for cid, v in found.items()}, wanted)


def _locate_by_index(f, ci, wanted: dict[int, str], buf: np.ndarray) -> dict[str, np.ndarray] | None:
    """Offsets of the wanted channels' Message records in a chunk, from its MessageIndex records.

    Returns None when the chunk has no usable message index (the caller then scans the chunk).
    Every offset is checked against the chunk (opcode 0x05 and the channel id) before use.
    """
    offsets = {cid: off for cid, off in ci.message_index_offsets.items() if cid in wanted}
    if not ci.message_index_offsets or ci.message_index_length <= 0:
        return None
    if not offsets:
        return {}
    base = min(ci.message_index_offsets.values())
    f.seek(base)
    block = f.read(ci.message_index_length)
    if len(block) != ci.message_index_length:
        return None
    found: dict[int, np.ndarray] = {}
    for cid, off in offsets.items():
        o = off - base
        if o < 0 or o + 15 > len(block) or block[o] != 0x07:
            return None
        rec_cid, rec_bytes = struct.unpack_from("<HI", block, o + 9)
        if rec_cid != cid or o + 15 + rec_bytes > len(block) or rec_bytes % 16:
            return None
        entries = np.frombuffer(block, dtype="<u8", count=rec_bytes // 16 * 2, offset=o + 15).reshape(-1, 2)
        p = entries[:, 1].astype(np.int64)
        if p.size and (p.min() < 0 or p.max() + 9 + _MSG_HEADER > buf.size):
            return None
        if p.size:
            if np.any(buf[p] != _OP_MESSAGE):
                return None
            cids = buf[p[:, None] + np.array([9, 10])].astype(np.int64)
            if np.any(cids[:, 0] + 256 * cids[:, 1] != cid):
                return None
        found[cid] = p
    return _merge(found, wanted)


def _channel_info(channel, schema) -> ChannelInfo:
    return ChannelInfo(
        topic=channel.topic,
        type_name=schema.name if schema is not None else "",
        schema_encoding=schema.encoding if schema is not None else "",
        schema_data=bytes(schema.data) if schema is not None else b"",
        message_encoding=channel.message_encoding,
        metadata=dict(channel.metadata),
    )


def _chunk_meta_records(data: bytes):
    """Schema and Channel records inside a decompressed chunk (parsed with mcap's record classes)."""
    import io

    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Schema

    out = []
    end = len(data)
    pos = 0
    while pos + 9 <= end:
        op, length = struct.unpack_from("<BQ", data, pos)
        if op in (0x03, 0x04):
            body = ReadDataStream(io.BytesIO(data[pos + 9 : pos + 9 + length]))
            out.append(Schema.read(body) if op == 0x03 else Channel.read(body))
        pos += 9 + length
    return out


def _read_truncated(f, path: Path, register, accs: dict, counts: dict[str, int], strict: bool = False) -> None:
    """Read a file without a valid summary (e.g. the recorder was killed) up to its last complete
    record, with mcap's StreamReader (chunks emitted whole, then handled like indexed chunks).
    ``strict``: a damaged record is an :class:`AnalysisError` instead of the end of the data."""
    from mcap.records import Channel, Chunk, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas: dict[int, object] = {}
    channels: dict[int, object] = {}
    wanted: dict[int, str] = {}
    loose: dict[str, list[tuple[int, int, bytes]]] = {}

    def add_channel(ch) -> None:
        if ch.id in channels:
            return
        channels[ch.id] = ch
        topic = register(ch, schemas.get(ch.schema_id))
        if topic is not None:
            wanted[ch.id] = topic

    f.seek(0)
    try:
        for rec in StreamReader(f, emit_chunks=True).records:
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                add_channel(rec)
            elif isinstance(rec, Message):
                ch = channels.get(rec.channel_id)
                if ch is not None:
                    counts[ch.topic] = counts.get(ch.topic, 0) + 1
                    if rec.channel_id in wanted:
                        loose.setdefault(wanted[rec.channel_id], []).append(
                            (rec.log_time, rec.publish_time, bytes(rec.data)))
            elif isinstance(rec, Chunk):
                data = _decompress(rec, os.fstat(f.fileno()).st_size)
                for meta in _chunk_meta_records(data):
                    if isinstance(meta, Schema):
                        schemas[meta.id] = meta
                    else:
                        add_channel(meta)
                found = _scan_chunk(data, {cid: ch.topic for cid, ch in channels.items()})
                buf = np.frombuffer(data, dtype=np.uint8)
                wanted_topics = set(wanted.values())
                for topic, p in found.items():
                    counts[topic] = counts.get(topic, 0) + int(p.size)
                    if p.size and topic in wanted_topics:
                        lengths = _gather_u64(buf, p + 1).astype(np.int64) - _MSG_HEADER
                        accs[topic].add_records(data, _gather_u64(buf, p + 15).astype(np.int64),
                                                _gather_u64(buf, p + 23).astype(np.int64), lengths,
                                                p + 9 + _MSG_HEADER)
    except Exception as exc:  # noqa: BLE001 - the end of the readable part: whatever the damaged tail raises
        if strict:
            raise AnalysisError(f"{path}: truncated or corrupt MCAP ({type(exc).__name__})") from None
    for topic, msgs in loose.items():
        accs[topic].add_messages(msgs)


def _read_file(path: Path, want: set[str] | None, accs: dict, infos: dict[str, ChannelInfo],
               counts: dict[str, int], sample: dict[str, int], columnar: dict,
               allow_truncated: bool = False) -> bool:
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader, SeekingReader
    from mcap.records import Chunk
    from mcap.data_stream import ReadDataStream

    try:
        size = path.stat().st_size
    except OSError as exc:
        raise AnalysisError(f"{path}: cannot read ({exc.strerror})") from None
    if size == 0:
        raise AnalysisError(f"{path}: empty file (0 bytes), not an MCAP bag")
    with open(path, "rb") as f:
        head = f.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            raise AnalysisError(f"{path}: not an MCAP file (bad magic {head[:8]!r})")
        f.seek(0)
        try:
            reader = SeekingReader(f)
            header = reader.get_header()
        except (McapError, struct.error, ValueError, EOFError) as exc:
            raise AnalysisError(f"{path}: corrupt MCAP header ({type(exc).__name__})") from None
        if header.profile != "ros2":
            raise AnalysisError(f"{path}: MCAP profile '{header.profile}' is not 'ros2' (not a rosbag2 MCAP file)")
        truncated = False
        try:
            summary = reader.get_summary()
        except (McapError, struct.error, ValueError, EOFError, OSError) as exc:
            if not allow_truncated:
                raise AnalysisError(
                    f"{path}: truncated or corrupt MCAP (no valid footer/summary: {type(exc).__name__}); "
                    "'hybrid-sim bag repair' can rebuild it (or read it as it is with --allow-truncated)") from None
            summary, truncated = None, True

        def register(channel, schema) -> str | None:
            info = _channel_info(channel, schema)
            old = infos.get(info.topic)
            if old is not None and old.type_name != info.type_name:
                raise AnalysisError(
                    f"{path}: topic {info.topic} has two types ({old.type_name}, {info.type_name})")
            infos.setdefault(info.topic, info)
            if info.message_encoding != "cdr" or info.schema_encoding != "ros2msg":
                return None
            if want is not None and info.topic not in want:
                return None
            if info.topic not in accs:
                if info.topic in columnar:
                    from .columns import ColumnAccumulator

                    accs[info.topic] = ColumnAccumulator(info, columnar[info.topic])
                else:
                    accs[info.topic] = _Accumulator(sample.get(info.topic))
            return info.topic

        if truncated:
            _read_truncated(f, path, register, accs, counts)
            return True
        if summary is None or not summary.chunk_indexes:
            # No index: stream through the file (chunk by chunk, decompression capped).
            _read_truncated(f, path, register, accs, counts, strict=True)
            return False

        wanted: dict[int, str] = {}
        for cid, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            topic = register(channel, schema)
            if topic is not None:
                wanted[cid] = topic
        if summary.statistics is not None:
            for cid, n in summary.statistics.channel_message_counts.items():
                ch = summary.channels.get(cid)
                if ch is not None:
                    counts[ch.topic] = counts.get(ch.topic, 0) + n
        if not wanted:
            return False
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            if ci.message_index_offsets and not any(c in wanted for c in ci.message_index_offsets):
                continue  # the chunk index says: none of our channels in this chunk
            try:
                f.seek(ci.chunk_start_offset + 1 + 8)
                chunk = Chunk.read(ReadDataStream(f))
                data = _decompress(chunk, size)
            except AnalysisError as exc:
                raise AnalysisError(f"{path}: {exc}") from None
            except Exception as exc:  # mcap, zstandard and lz4 raise assorted types for damaged data
                raise AnalysisError(f"{path}: corrupt chunk at offset {ci.chunk_start_offset} "
                                    f"({type(exc).__name__})") from None
            buf = np.frombuffer(data, dtype=np.uint8)
            found = _locate_by_index(f, ci, wanted, buf)
            if found is None:
                try:
                    found = _scan_chunk(data, wanted)
                except AnalysisError as exc:
                    raise AnalysisError(f"{path}: {exc} (chunk at offset {ci.chunk_start_offset})") from None
            for topic, p in found.items():
                if p.size == 0:
                    continue
                lengths = _gather_u64(buf, p + 1).astype(np.int64) - _MSG_HEADER
                log = _gather_u64(buf, p + 15).astype(np.int64)
                pub = _gather_u64(buf, p + 23).astype(np.int64)
                accs[topic].add_records(data, log, pub, lengths, p + 9 + _MSG_HEADER)
    return False


@reraise_corrupt
def read_bag(path: Path | str, topics: Iterable[str] | None = None,
             sample_period_s: dict[str, float] | None = None,
             columnar: dict[str, tuple[str, ...] | None] | None = None,
             allow_truncated: bool = False) -> BagContents:
    """Read the messages of ``topics`` (default: all CDR topics) of the bag at ``path``.

    ``sample_period_s``: topics of which only a time sample is kept (the first message of every
    period of log time, the first and the last message), e.g. diagnostics for the analysis.
    ``columnar``: topics decoded into columns while reading (``{topic: field prefixes or None}``): their
    entries in ``BagContents.topics`` are :class:`~hybrid_sim.analysis.columns.ColumnTopic` (no
    payload copies; the fastest path for long bags).
    ``allow_truncated``: read a file without a valid summary (recorder killed) up to its last complete
    chunk instead of refusing it.

    Raises :class:`AnalysisError` (one line naming the file) for a missing, empty, non-MCAP,
    non-``ros2``-profile, truncated or corrupt file.
    """
    path = Path(path)
    files, meta = find_mcap_files(path)
    want = set(topics) if topics is not None else None
    accs: dict = {}
    infos: dict[str, ChannelInfo] = {}
    counts: dict[str, int] = {}
    sample = {t: max(1, int(p * 1e9)) for t, p in (sample_period_s or {}).items()}
    truncated_files = []
    for f in files:
        if _read_file(f, want, accs, infos, counts, sample, dict(columnar or {}), allow_truncated):
            truncated_files.append(f)
    raw = {topic: acc.finish(infos[topic]) for topic, acc in accs.items()}
    for topic, rt in raw.items():
        counts[topic] = rt.total_count
    return BagContents(path=path, files=files, metadata=meta, topics=raw, all_topics=infos,
                       message_counts=counts, truncated_files=truncated_files)

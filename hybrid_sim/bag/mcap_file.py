"""The MCAP file of a bag, written on mcap-python's public records: the bytes of mcap's ``Writer``
with rosbag2's options (tests/bag/test_writer_fast_path.py compares them), on this module's own
message path (one ``struct.pack`` per record; many at once as numpy arrays and a compiled copy).
"""

from __future__ import annotations

import struct
from isal.isal_zlib import crc32  # zlib.crc32 (the same values), ~5x faster on a bag (benchmarks/README.md)
from collections import defaultdict
from collections.abc import Callable
from itertools import chain
from typing import Any

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Channel, DataEnd, Footer, Header, Metadata, MetadataIndex,
                          McapRecord, Schema, Statistics, SummaryOffset)

__all__ = ["COMPRESSIONS", "McapFile"]

MAGIC = struct.pack("<8B", 137, 77, 67, 65, 80, 48, 13, 10)
# Message record head: opcode, record length, channel id, sequence, log time, publish time
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_MESSAGE_FIXED = _MESSAGE_HEAD.size - 9  # record length without the data
_MESSAGE_HEAD_SIZE = _MESSAGE_HEAD.size  # 31 bytes: 1 + 8 + 2 + 4 + 8 + 8, as _assemble_messages writes them
_INDEX_ENTRY = struct.Struct("<QQ")  # a message index entry: log time, offset in the chunk
# MessageIndex record head: opcode, record length, channel id, byte length of the entries
_MESSAGE_INDEX_HEAD = struct.Struct("<BQHI")
# Chunk record head: opcode, record length, start and end time, uncompressed size and CRC; then the
# compression (a prefixed string) and the records (a u64-prefixed byte array), as mcap's Chunk.write
_CHUNK_HEAD = struct.Struct("<BQQQQI")
_U32, _U64 = struct.Struct("<I").pack, struct.Struct("<Q").pack


def _zstd(level: int) -> Callable[[], Callable[[Any], bytes]]:
    """A maker of zstandard's ``compress`` at ``level`` on one compressor, reused for every chunk
    (at 3, zstandard's default, the bytes of ``zstandard.compress``)."""

    def make() -> Callable[[Any], bytes]:
        import zstandard

        return zstandard.ZstdCompressor(level=level).compress

    return make


def _lz4() -> Callable[[Any], bytes]:
    import lz4.frame

    return lz4.frame.compress


# a bag's compression -> (the Chunk record's compression name, a maker of its compress function);
# zstd_fast: rosbag2's MCAP storage preset of that name, zstd at mcap's CompressionLevel::Fastest, -5
COMPRESSIONS = {"zstd": ("zstd", _zstd(3)), "zstd_fast": ("zstd", _zstd(-5)), "lz4": ("lz4", _lz4),
                "none": ("", None)}


def _packed_entries(records: list[tuple[int, int]]) -> bytes:
    """Message index entries (log time, offset) as the MessageIndex record stores them."""
    return struct.pack(f"<{2 * len(records)}Q", *chain.from_iterable(records))


def _message_index(channel_id: int, entries: bytes) -> bytes:
    """mcap's MessageIndex record of one channel, its entries already packed."""
    return _MESSAGE_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + len(entries), channel_id, len(entries)) + entries


_OPCODE_MESSAGE = int(Opcode.MESSAGE)


def _assemble_messages(block: np.ndarray, offsets: np.ndarray, channel_ids: np.ndarray, sequence: int,
                       log_times: np.ndarray, publish_times: np.ndarray, pools: tuple[np.ndarray, ...],
                       pool_index: np.ndarray, starts: np.ndarray, lengths: np.ndarray) -> None:
    """Message record ``m`` into ``block`` at ``offsets[m]``: its head (``_MESSAGE_HEAD``: opcode,
    record length, channel id, ``sequence``, log and publish time, little endian), then its data
    ``pools[pool_index[m]][starts[m]:starts[m] + lengths[m]]``; the same bytes as ``_MESSAGE_HEAD.pack``
    and the data, written straight from the topics' arrays (byte loops, compiled)."""
    for m in range(len(offsets)):
        at = offsets[m]
        length = lengths[m]
        head = block[at:at + _MESSAGE_HEAD_SIZE]  # slices, not offsets into block: ~20x faster compiled
        head[0] = _OPCODE_MESSAGE
        value = length + _MESSAGE_FIXED
        for k in range(8):
            head[1 + k] = (value >> (8 * k)) & 0xFF
        value = channel_ids[m]
        for k in range(2):
            head[9 + k] = (value >> (8 * k)) & 0xFF
        for k in range(4):
            head[11 + k] = (sequence >> (8 * k)) & 0xFF
        value = log_times[m]
        for k in range(8):
            head[15 + k] = (value >> (8 * k)) & 0xFF
        value = publish_times[m]
        for k in range(8):
            head[23 + k] = (value >> (8 * k)) & 0xFF
        start = starts[m]
        target = block[at + _MESSAGE_HEAD_SIZE:at + _MESSAGE_HEAD_SIZE + length]
        source = pools[pool_index[m]][start:start + length]
        for k in range(length):
            target[k] = source[k]


_OPCODE_MESSAGE_INDEX = int(Opcode.MESSAGE_INDEX)
_INDEX_HEAD_SIZE = _MESSAGE_INDEX_HEAD.size  # 15 bytes: 1 + 8 + 2 + 4, as _message_indexes writes them


def _message_indexes(out: np.ndarray, group_channels: np.ndarray, group_sizes: np.ndarray, group_counts: np.ndarray,
                     part_groups: np.ndarray, channel_ids: np.ndarray, log_times: np.ndarray, in_chunk: np.ndarray,
                     bounds: np.ndarray) -> None:
    """The MessageIndex records of the chunks of messages ``bounds[p]..bounds[p + 1] - 1`` (message
    ``m`` at ``in_chunk[m]`` in its chunk), one after another into ``out``: per chunk one record
    (``_MESSAGE_INDEX_HEAD``: opcode, record length, channel id, entries' length) per channel, in
    the order of the channel's first message, its entries (``_INDEX_ENTRY``: log time, offset) in
    message order. Group ``g`` (a record) is ``group_channels[g]``'s, ``group_sizes[g]`` bytes and
    ``group_counts[g]`` entries long; chunk ``p``'s are ``part_groups[p]..part_groups[p + 1] - 1``."""
    slot = np.full(channel_ids.max() + 1, -1, np.int64)  # a channel's group in the chunk, -1: none yet
    order = np.empty(len(slot), np.int64)
    counts = np.empty(len(slot), np.int64)
    position = np.empty(len(slot), np.int64)
    at = 0
    g = 0
    for p in range(len(bounds) - 1):
        part_groups[p] = g
        k = 0
        for m in range(bounds[p], bounds[p + 1]):
            c = channel_ids[m]
            if slot[c] < 0:
                slot[c] = k
                order[k] = c
                counts[k] = 0
                k += 1
            counts[slot[c]] += 1
        for j in range(k):
            size = _INDEX_HEAD_SIZE + 16 * counts[j]
            head = out[at:at + _INDEX_HEAD_SIZE]
            head[0] = _OPCODE_MESSAGE_INDEX
            value = size - 9
            for b in range(8):
                head[1 + b] = (value >> (8 * b)) & 0xFF
            value = order[j]
            for b in range(2):
                head[9 + b] = (value >> (8 * b)) & 0xFF
            value = 16 * counts[j]
            for b in range(4):
                head[11 + b] = (value >> (8 * b)) & 0xFF
            group_channels[g] = order[j]
            group_sizes[g] = size
            group_counts[g] = counts[j]
            position[j] = at + _INDEX_HEAD_SIZE
            at += size
            g += 1
        for m in range(bounds[p], bounds[p + 1]):
            j = slot[channel_ids[m]]
            entry = out[position[j]:position[j] + 16]
            value = log_times[m]
            for b in range(8):
                entry[b] = (value >> (8 * b)) & 0xFF
            value = in_chunk[m]
            for b in range(8):
                entry[8 + b] = (value >> (8 * b)) & 0xFF
            position[j] += 16
        for j in range(k):
            slot[order[j]] = -1
    part_groups[len(bounds) - 1] = g


_compiled: dict[str, Any] = {}


def _kernel(fn: Callable[..., None]) -> Callable[..., None]:
    """``fn`` (:func:`_assemble_messages`, :func:`_message_indexes`) compiled (numba, hybrid_sim.jit,
    without the GIL: a headless run's loop goes on meanwhile), on its first call: a process that
    writes per message (the recorder) does not import numba for it."""
    compiled = _compiled.get(fn.__name__)
    if compiled is None:
        from hybrid_sim import jit

        compiled = _compiled[fn.__name__] = jit.compile(fn, nogil=True)
    return compiled


def _message_records(channel_ids: np.ndarray, log_times: np.ndarray, publish_times: np.ndarray,
                     pools: tuple[np.ndarray, ...], pool_index: np.ndarray, starts: np.ndarray, lengths: np.ndarray,
                     sequence: int) -> tuple[np.ndarray, np.ndarray]:
    """The Message records of messages ``m`` (data ``pools[pool_index[m]][starts[m]:starts[m] + lengths[m]]``,
    uint8 arrays) one after another in one uint8 array, and the offset of each in it."""
    sizes = lengths + _MESSAGE_HEAD.size
    ends = np.cumsum(sizes)
    offsets = ends - sizes
    block = np.empty(int(ends[-1]), dtype=np.uint8)
    _kernel(_assemble_messages)(block, offsets, channel_ids, sequence, log_times, publish_times, pools, pool_index,
                                starts, lengths)
    return block, offsets


def _chunk_index(lo: int, hi: int, chunk_start: int, chunk_length: int, offsets: list[tuple[int, int]],
                 index_length: int, compression: bytes, compressed_size: int, uncompressed_size: int) -> bytes:
    """mcap's ChunkIndex record (``offsets``: (channel id, offset of its MessageIndex record))."""
    body = struct.pack(f"<QQQQI{'HQ' * len(offsets)}Q", lo, hi, chunk_start, chunk_length, 10 * len(offsets),
                       *chain.from_iterable(offsets), index_length)
    body += _U32(len(compression)) + compression + struct.pack("<QQ", compressed_size, uncompressed_size)
    return struct.pack("<BQ", Opcode.CHUNK_INDEX, len(body)) + body


def _record_bytes(*records: McapRecord) -> bytes:
    builder = RecordBuilder()
    for record in records:
        record.write(builder)
    return builder.end()


class McapFile:
    """Writes one MCAP file to ``stream`` (``write`` and ``tell``; each call's bytes are complete
    records). A chunk is closed once it holds more than ``chunk_size`` bytes, or by :meth:`flush`."""

    def __init__(self, stream: Any, *, chunk_size: int, compression: str) -> None:
        self._stream = stream
        self._chunk_size = chunk_size
        self._compression, make_compress = COMPRESSIONS[compression]
        self._compression_bytes = self._compression.encode()
        self._compress = None if make_compress is None else make_compress()
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes = bytearray()  # the ChunkIndex records of the summary
        self._metadata_indexes: list[MetadataIndex] = []
        self._stats = Statistics(message_count=0, schema_count=0, channel_count=0, attachment_count=0,
                                 metadata_count=0, chunk_count=0, message_start_time=0, message_end_time=0,
                                 channel_message_counts=defaultdict(int))
        self._chunk = bytearray()  # the open chunk's records
        self._index: dict[int, list[tuple[int, int]]] = {}  # channel -> [(log time, offset in the chunk)]
        # channel -> entries packed by add_messages, which come before that channel's _index entries
        self._packed_index: dict[int, list[bytes]] = {}
        self._messages = 0  # in the open chunk
        self._lo = self._hi = 0  # the open chunk's first and last log time

    def start(self, profile: str, library: str) -> None:
        self._stream.write(MAGIC)
        self._stream.write(_record_bytes(Header(profile=profile, library=library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._stats.schema_count += 1
        self._add_to_chunk(schema)
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata=metadata)
        self._channels.append(channel)
        self._stats.channel_count += 1
        self._add_to_chunk(channel)
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A Metadata record, written at once (outside the chunk), and its index entry."""
        offset = self._stream.tell()
        self._stats.metadata_count += 1
        record = _record_bytes(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=len(record), name=name))
        self._stream.write(record)

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0) -> None:
        chunk = self._chunk
        if self._messages:
            if log_time < self._lo:
                self._lo = log_time
            elif log_time > self._hi:
                self._hi = log_time
        else:
            self._lo = self._hi = log_time
        self._messages += 1
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = []
        index.append((log_time, len(chunk)))
        chunk += _MESSAGE_HEAD.pack(Opcode.MESSAGE, _MESSAGE_FIXED + len(data), channel_id, sequence, log_time,
                                    publish_time)
        chunk += data
        if len(chunk) > self._chunk_size:
            self._close_chunk()

    def add_messages(self, channel_ids: np.ndarray, log_times: np.ndarray, publish_times: np.ndarray,
                     pools: tuple[np.ndarray, ...], pool_index: np.ndarray, starts: np.ndarray, lengths: np.ndarray,
                     sequence: int = 0) -> int:
        """:meth:`add_message` for messages ``m`` in order (data ``pools[pool_index[m]][starts[m]:starts[m] +
        lengths[m]]``, uint8 arrays), the same records, until one closes the chunk by size: returns how many
        were added (all, or up to and including the one that closed the chunk)."""
        ends = np.cumsum(lengths + _MESSAGE_HEAD.size)
        count = min(int(np.searchsorted(ends, self._chunk_size - len(self._chunk), side="right")) + 1, len(ends))
        block, offsets = _message_records(channel_ids[:count], log_times[:count], publish_times[:count], pools,
                                          pool_index[:count], starts[:count], lengths[:count], sequence)
        self._append_records(block, offsets, channel_ids[:count], log_times[:count])
        if len(self._chunk) > self._chunk_size:
            self._close_chunk()
        return count

    def add_chunks(self, channel_ids: np.ndarray, log_times: np.ndarray, publish_times: np.ndarray,
                   pools: tuple[np.ndarray, ...], pool_index: np.ndarray, starts: np.ndarray, lengths: np.ndarray,
                   ends: list[int], sequence: int = 0, close_last: bool = False) -> bool:
        """:meth:`add_messages` for messages ``m`` split into chunks before each of ``ends`` (the
        messages before ``ends[0]`` continue the open chunk, those up to each next end open a new
        one, every chunk but the last is closed, and the last too if ``close_last``; each part holds
        at least one message), the same records, built at once. Adds nothing and returns False when
        a chunk would exceed the chunk size (which :meth:`add_messages` closes after the message
        that crosses it)."""
        block, offsets = _message_records(channel_ids, log_times, publish_times, pools, pool_index, starts, lengths,
                                          sequence)
        bounds = [0, *ends]
        byte_bounds = np.append(offsets, len(block))[bounds].tolist()
        sizes = np.diff(byte_bounds)
        if len(self._chunk) + int(sizes[0]) > self._chunk_size or int(sizes.max()) > self._chunk_size:
            return False
        closed = len(ends) if close_last else len(ends) - 1  # the parts before this one are closed here
        first = 0  # the first part written as a chunk of its own
        if len(self._chunk):  # the open chunk's records (messages, or only schemas and channels) come first
            self._append_records(block[:byte_bounds[1]], offsets[:bounds[1]], channel_ids[:bounds[1]],
                                 log_times[:bounds[1]])
            first = 1
            if closed:
                self._close_chunk()
        if closed > first:  # whole chunks, their message indexes built at once
            self._write_chunks(block, offsets, channel_ids, log_times, bounds[first:closed + 1],
                               byte_bounds[first:closed + 1])
        if first <= closed < len(ends):  # the last part, left open
            m0, m1, at = bounds[closed], bounds[closed + 1], byte_bounds[closed]
            self._append_records(block[at:byte_bounds[closed + 1]], offsets[m0:m1] - at, channel_ids[m0:m1],
                                 log_times[m0:m1])
        return True

    def _write_chunks(self, block: np.ndarray, offsets: np.ndarray, channel_ids: np.ndarray, log_times: np.ndarray,
                      bounds: list[int], byte_bounds: list[int]) -> None:
        """Messages ``bounds[p]..bounds[p + 1] - 1`` (records ``block[byte_bounds[p]:byte_bounds[p + 1]]``,
        message ``m`` at ``offsets[m]``) as closed chunks, the open chunk empty: the records of
        :meth:`_append_records` and :meth:`_close_chunk` per part, the MessageIndex records of all
        parts built by one compiled loop (:func:`_message_indexes`)."""
        m0, m1 = bounds[0], bounds[-1]
        counts = np.diff(bounds)
        ids, logs = channel_ids[m0:m1], log_times[m0:m1]
        in_chunk = offsets[m0:m1] - np.repeat(np.asarray(byte_bounds[:-1], dtype=np.int64), counts)
        parts = np.asarray(bounds, dtype=np.int64) - m0
        groups = min(len(ids), len(counts) * (int(ids.max()) + 1))  # at most a record per message, or per channel
        group_channels, group_sizes, group_counts = (np.empty(groups, dtype=np.int64) for _ in range(3))
        group_bounds = np.empty(len(counts) + 1, dtype=np.int64)
        index_block = np.empty(_MESSAGE_INDEX_HEAD.size * groups + _INDEX_ENTRY.size * len(ids), dtype=np.uint8)
        _kernel(_message_indexes)(index_block, group_channels, group_sizes, group_counts, group_bounds, ids, logs,
                                  in_chunk, parts)
        used = int(group_bounds[-1])
        index_bounds = np.r_[0, np.cumsum(group_sizes[:used])][group_bounds].tolist()
        part_groups = group_bounds.tolist()
        starts = parts[:-1]
        los, his = np.minimum.reduceat(logs, starts).tolist(), np.maximum.reduceat(logs, starts).tolist()
        channels, index_sizes = group_channels[:used].tolist(), group_sizes[:used].tolist()
        channel_counts = group_counts[:used].tolist()
        for p, count in enumerate(counts.tolist()):
            g0, g1 = part_groups[p], part_groups[p + 1]
            self._write_chunk(block[byte_bounds[p]:byte_bounds[p + 1]], los[p], his[p], count, channels[g0:g1],
                              index_sizes[g0:g1], channel_counts[g0:g1],
                              index_block[index_bounds[p]:index_bounds[p + 1]])

    def _append_records(self, block: np.ndarray, offsets: np.ndarray, channel_ids: np.ndarray,
                        log_times: np.ndarray) -> None:
        """Message records (``block``, message ``m`` at ``offsets[m]``) appended to the open chunk,
        with their index entries and the chunk's time range."""
        chunk = self._chunk
        count = len(offsets)
        lo, hi = int(log_times.min()), int(log_times.max())
        if self._messages:
            self._lo, self._hi = min(self._lo, lo), max(self._hi, hi)
        else:
            self._lo, self._hi = lo, hi
        self._messages += count
        # the entries grouped by channel (a stable sort keeps each channel's message order), the
        # channels taken in the order of their first message
        order = np.argsort(channel_ids, kind="stable")
        grouped = channel_ids[order]
        bounds = np.flatnonzero(grouped[1:] != grouped[:-1]) + 1
        group_starts = np.concatenate(([0], bounds))
        entries = np.empty((count, 2), dtype="<u8")
        entries[:, 0] = log_times[order]
        entries[:, 1] = offsets[order] + len(chunk)
        group_ends = [*bounds.tolist(), count]
        group_channels = grouped[group_starts].tolist()
        group_begin = group_starts.tolist()
        for g in np.argsort(order[group_starts]).tolist():
            channel_id = group_channels[g]
            index = self._index.get(channel_id)
            packed = self._packed_index.setdefault(channel_id, [])
            if index:  # earlier entries of this chunk come first
                packed.append(_packed_entries(index))
            self._index[channel_id] = []  # keeps the channel's place (its first message in the chunk)
            packed.append(entries[group_begin[g]:group_ends[g]].tobytes())
        chunk += block.data  # its buffer (+= of the array itself would be numpy's elementwise add)

    def flush(self) -> None:
        """Close the open chunk if it holds messages."""
        self._close_chunk()

    def finish(self) -> None:
        """The last chunk, the data end, the summary (schemas, channels, statistics, chunk, attachment
        and metadata indexes, summary offsets) and the footer."""
        self._close_chunk()
        stream = self._stream
        stream.write(_record_bytes(DataEnd(data_section_crc=0)))
        summary_start = stream.tell()
        summary = RecordBuilder()
        offsets: list[SummaryOffset] = []
        groups: tuple[tuple[int, list[Any]], ...] = (
            (Opcode.SCHEMA, self._schemas), (Opcode.CHANNEL, self._channels), (Opcode.STATISTICS, [self._stats]),
            (Opcode.CHUNK_INDEX, [self._chunk_indexes]), (Opcode.ATTACHMENT_INDEX, []),
            (Opcode.METADATA_INDEX, self._metadata_indexes))
        for opcode, records in groups:
            group_start = summary.count
            for record in records:
                if isinstance(record, bytearray):  # records packed already
                    summary.write(record)
                else:
                    record.write(summary)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + group_start,
                                         group_length=summary.count - group_start))
        summary_offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        summary_data = summary.end()
        summary_crc = crc32(summary_data)
        summary_crc = crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start),
                                 summary_crc)
        stream.write(summary_data)
        stream.write(_record_bytes(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
                                          summary_crc=summary_crc)))
        stream.write(MAGIC)

    def _add_to_chunk(self, record: McapRecord) -> None:
        self._chunk += _record_bytes(record)
        if len(self._chunk) > self._chunk_size:
            self._close_chunk()

    def _write_chunk(self, data: Any, lo: int, hi: int, messages: int, channels: list[int], index_sizes: list[int],
                     channel_counts: list[int], index_data: Any) -> None:
        """Write a Chunk record of ``data`` (its ``messages`` records, log times ``lo..hi``), then its
        MessageIndex records ``index_data`` (one per channel of ``channels``, ``index_sizes`` bytes
        long, ``channel_counts`` entries), and count them."""
        compressed = bytes(data) if self._compress is None else self._compress(data)
        chunk_start = self._stream.tell()
        compression = self._compression_bytes
        size = len(data)
        record = (_CHUNK_HEAD.pack(Opcode.CHUNK, 40 + len(compression) + len(compressed), lo, hi, size, crc32(data))
                  + _U32(len(compression)) + compression + _U64(len(compressed)) + compressed)
        self._stream.write(record)  # the chunk first: a full disk at its indexes still keeps it
        offset = self._stream.tell()
        offsets = []
        for channel_id, index_size in zip(channels, index_sizes):
            offsets.append((channel_id, offset))
            offset += index_size
        self._chunk_indexes += _chunk_index(lo, hi, chunk_start, len(record), offsets, len(index_data), compression,
                                            len(compressed), size)
        self._stream.write(index_data)
        stats = self._stats
        for channel_id, count in zip(channels, channel_counts):
            stats.channel_message_counts[channel_id] += count
        stats.chunk_count += 1
        stats.message_start_time = lo if stats.message_count == 0 else min(stats.message_start_time, lo)
        stats.message_end_time = max(stats.message_end_time, hi)
        stats.message_count += messages

    def _close_chunk(self) -> None:
        """Write the open chunk and its message indexes, and count its messages (a chunk without
        messages stays open: its schema and channel records go into the next one)."""
        if not self._messages:
            return
        channels, index_sizes, channel_counts, indexes = [], [], [], []
        packed_index = self._packed_index
        for channel_id, entries in self._index.items():
            packed = packed_index.get(channel_id)
            packed_entries = _packed_entries(entries) if packed is None else b"".join(packed) + _packed_entries(entries)
            indexes.append(_message_index(channel_id, packed_entries))
            channels.append(channel_id)
            index_sizes.append(len(indexes[-1]))
            channel_counts.append(len(packed_entries) // _INDEX_ENTRY.size)
        # compressed and checked in place (a new bytearray opens the next chunk)
        self._write_chunk(self._chunk, self._lo, self._hi, self._messages, channels, index_sizes, channel_counts,
                          b"".join(indexes))
        self._chunk = bytearray()
        self._index = {}
        self._packed_index = {}
        self._messages = 0

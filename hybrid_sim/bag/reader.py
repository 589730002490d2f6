"""The one MCAP reader of the project, tolerant of damaged files (docs/bags.md, "Reading and repair").

:func:`salvage_records` walks a file's records; :func:`iter_messages` and :func:`read_bag_info` read
with it up to the first damage, repair (:mod:`hybrid_sim.bag.repair`) past it. :func:`iter_chunks`
is the bulk path of the columnar analysis (whole decompressed :class:`RawChunk` s). Every chunk is
decompressed through :func:`decompress_chunk`, within a bounded size. ``path`` is a bag folder
(with or without ``metadata.yaml``) or an ``.mcap`` file. Pure Python.
"""

from __future__ import annotations

import mmap
import os
import struct
from isal.isal_zlib import crc32  # zlib.crc32 (the same values), ~5x faster on a bag (benchmarks/README.md)
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import IO, Any

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
# the record types are also this module's (the analysis takes them from here: bag/ is the one MCAP code)
from mcap.records import Channel, Chunk, ChunkIndex, Header, McapRecord, Message, Metadata, Schema, Statistics

from hybrid_sim.bag.errors import BagReadError
from hybrid_sim.bag.metadata import METADATA_FILE, BagMetadata, read_metadata_yaml, resolve_bag_files


@dataclass(frozen=True)
class BagMessage:
    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes
    message: Any = None  # decoded (mcap_ros2 object with attribute access) when decode=True


MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_MESSAGE, _OP_MESSAGE_INDEX = 0x05, 0x07
_MESSAGE_HEADER = 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time


def _no_bag(p: Path) -> BagReadError:
    return BagReadError(f"no bag at {p}: no such file or directory")


def _no_mcap(p: Path) -> BagReadError:
    return BagReadError(f"no .mcap file in bag folder {p} (neither metadata.yaml nor *.mcap files)")


def bag_files(path: str | os.PathLike[str]) -> tuple[list[Path], BagMetadata | None]:
    """Every MCAP file of a bag, in order, and its ``metadata.yaml`` (None for a bare file or a folder
    without one). Refused (one-line :class:`BagReadError`): a missing path, an unreadable metadata
    file, a storage other than MCAP, rosbag2 file or message compression, listed files outside the
    folder or missing."""
    p = Path(path)
    if p.is_file():
        return [p], None
    if not p.is_dir():
        raise _no_bag(p)
    meta_path = p / METADATA_FILE
    if not meta_path.is_file():
        files = sorted(p.glob("*.mcap"))
        if not files:
            raise _no_mcap(p)
        return files, None
    try:
        meta = read_metadata_yaml(p)
    except BagReadError as exc:
        raise BagReadError(f"{meta_path}: not a rosbag2 metadata file: {exc}") from None
    if meta.storage_identifier not in ("", "mcap"):
        raise BagReadError(f"{meta_path}: storage {meta.storage_identifier!r} is not supported (only 'mcap')")
    mode = meta.compression_mode.upper()
    if mode in ("FILE", "MESSAGE"):
        raise BagReadError(
            f"{meta_path}: rosbag2 compression_mode {mode} ({meta.compression_format or '?'}) is not supported; "
            "decompress the bag first (e.g. 'ros2 bag convert'), chunk compression inside MCAP is")
    files = resolve_bag_files(p, meta.relative_file_paths)
    missing = [str(f) for f in files if not f.is_file()]
    if missing:
        raise BagReadError(f"{meta_path}: listed file(s) missing: {', '.join(missing)}")
    if not files:
        raise BagReadError(f"{meta_path}: lists no bag files")
    return files, meta


def resolve_mcap_path(path: str | os.PathLike[str]) -> Path:
    """The one MCAP file of a bag, for the per-file tools (``bag info``, repair): ``path`` itself when
    it is a file, else ``relative_file_paths[0]`` of metadata.yaml (contained in the folder), else
    the folder's one ``*.mcap`` file (so that repair also finds a file whose metadata is lost)."""
    p = Path(path)
    if p.is_file():
        return p
    if not p.is_dir():
        raise _no_bag(p)
    if (p / METADATA_FILE).is_file():
        meta = read_metadata_yaml(p)
        files = resolve_bag_files(p, meta.relative_file_paths)
        if len(files) > 1:
            raise BagReadError(f"{p}: split bags ({len(files)} files) are not supported")
        if files and files[0].is_file():
            return files[0]
    candidates = sorted(p.glob("*.mcap"))
    if len(candidates) == 1:
        return candidates[0]
    if not candidates:
        raise _no_mcap(p)
    raise BagReadError(f"{p} holds {len(candidates)} .mcap files ({', '.join(c.name for c in candidates)}); name one")


_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x06
_OP_CHUNK_INDEX, _OP_METADATA, _OP_STATISTICS, _OP_DATA_END = 0x08, 0x0C, 0x0B, 0x0F
_SKIPPABLE = {0x08, 0x09, 0x0A, 0x0B, 0x0D, 0x0E}  # indexes, attachments, statistics, summary offsets
_FOOTER_SIZE = 1 + 8 + 20
_CHUNK_FIXED = 8 + 8 + 8 + 4 + 4  # start, end, uncompressed size, crc, compression string length
SCHEMA_AND_CHANNEL = frozenset((_OP_SCHEMA, _OP_CHANNEL))


# --- chunks of a file that may be corrupt or hostile: bounded decoding -------------------------
MAX_CHUNK_RATIO = 1000
"""Largest accepted uncompressed/compressed size ratio of a chunk (zstd reaches ~10-20x on this
project's messages; 1000x is only reached by long runs of identical bytes)."""

MIN_CHUNK_CAP = 1 << 20
"""A chunk may always claim up to 1 MiB, whatever its compressed size."""

_READ_STEP = 1 << 20


class ChunkLimitError(BagReadError):
    """A chunk claims or produces more data than the cap, or less/more than it claims."""


def chunk_size_cap(compressed_size: int, file_size: int) -> int:
    """Most bytes a chunk of ``compressed_size`` bytes in a file of ``file_size`` bytes may expand to."""
    return min(max(MIN_CHUNK_CAP, MAX_CHUNK_RATIO * compressed_size), max(MIN_CHUNK_CAP, MAX_CHUNK_RATIO * file_size))


def _zstd(data: bytes, limit: int) -> bytes:
    import zstandard

    parts: list[bytes] = []
    total = 0
    with zstandard.ZstdDecompressor().stream_reader(BytesIO(data), read_across_frames=True) as stream:
        while total <= limit:
            part = stream.read(min(_READ_STEP, limit + 1 - total))
            if not part:
                break
            parts.append(part)
            total += len(part)
    return b"".join(parts)


def _lz4(data: bytes, limit: int) -> bytes:
    import lz4.frame

    return lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=limit + 1)


def decompress_chunk(chunk: Chunk, file_size: int, *, validate_crc: bool = True) -> bytes:
    """The chunk's records area, decompressed within :func:`chunk_size_cap`: :class:`ChunkLimitError`
    when the claimed size exceeds the cap or the output differs from it, :class:`BagReadError` on an
    unknown compression, a bad stream or a CRC mismatch (with ``validate_crc``, when it has a CRC)."""
    claimed = int(chunk.uncompressed_size)
    cap = chunk_size_cap(len(chunk.data), file_size)
    if claimed > cap:
        raise ChunkLimitError(
            f"chunk claims {claimed} uncompressed bytes from {len(chunk.data)} compressed, over the cap of {cap} "
            f"({MAX_CHUNK_RATIO}x its compressed size, at least {MIN_CHUNK_CAP})"
        )
    compression = chunk.compression
    try:
        if compression == "":
            data = bytes(chunk.data)
        elif compression == "zstd":
            data = _zstd(chunk.data, claimed)
        elif compression == "lz4":
            data = _lz4(chunk.data, claimed)
        else:
            raise BagReadError(f"unsupported chunk compression {compression[:20]!r}")
    except BagReadError:
        raise
    except Exception as exc:  # noqa: BLE001 - zstd/lz4 raise their own error types on garbage
        raise BagReadError(f"chunk does not decompress ({compression}): {type(exc).__name__}") from None
    if len(data) != claimed:
        more = "more than" if len(data) > claimed else "only"
        raise ChunkLimitError(f"chunk decompresses to {more} {len(data)} bytes, not the {claimed} it claims")
    if validate_crc and chunk.uncompressed_crc != 0:
        crc = crc32(data)
        if crc != chunk.uncompressed_crc:
            raise BagReadError(f"chunk CRC mismatch (stored {chunk.uncompressed_crc:#010x}, computed {crc:#010x})")
    return data


def record_frames(data: bytes) -> Iterator[tuple[int, int, int]]:
    """``(opcode, start, body_end)`` of each record of a decompressed chunk, in order; a framing that
    does not end exactly at the end of the records area is a :class:`BagReadError`."""
    end = len(data)
    pos = 0
    while pos < end:
        if pos + 9 > end:
            raise BagReadError(f"chunk record framing cut at byte {pos} of {end}")
        body_end = pos + 9 + int.from_bytes(data[pos + 1 : pos + 9], "little")
        if body_end > end:
            raise BagReadError(f"chunk record at byte {pos} runs past the chunk ({body_end - pos - 9} bytes)")
        yield data[pos], pos, body_end
        pos = body_end


def records_in_chunk_data(data: bytes, opcodes: frozenset[int] = frozenset((_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE))) -> list[McapRecord]:
    """The records of a decompressed chunk whose opcode is in ``opcodes`` (Schema, Channel, Message)."""
    view = memoryview(data)
    records: list[McapRecord] = []
    pos = 0
    try:
        for opcode, pos, body_end in record_frames(data):
            if opcode in opcodes:
                stream = ReadDataStream(BytesIO(view[pos + 9 : body_end]))
                if opcode == _OP_MESSAGE:
                    records.append(Message.read(stream, body_end - pos - 9))
                elif opcode == _OP_CHANNEL:
                    records.append(Channel.read(stream))
                else:
                    records.append(Schema.read(stream))
    except BagReadError:
        raise
    except Exception as exc:  # noqa: BLE001 - struct/unicode errors on a corrupt record body
        raise BagReadError(f"corrupt record at byte {pos} of a chunk: {type(exc).__name__}") from None
    return records


# --- the record walker ------------------------------------------------------------------------


@dataclass(frozen=True)
class DroppedRegion:
    """Bytes ``[start, end)`` of the file that held no readable record."""

    start: int
    end: int
    reason: str
    lost_messages: dict[int, int] = field(default_factory=dict)  # channel id -> count, when known

    @property
    def size(self) -> int:
        return self.end - self.start


@dataclass
class SalvageReport:
    """What a walk of a file's records found (:func:`salvage_records`, :func:`iter_chunks`): filled in
    while iterating, ``complete`` and ``problem`` when the walk ends."""

    file_size: int = 0
    header: Header | None = None
    footer_ok: bool = False
    data_end_seen: bool = False
    summary_schemas: dict[int, Schema] = field(default_factory=dict)
    summary_channels: dict[int, Channel] = field(default_factory=dict)
    summary_message_count: int | None = None
    chunks: int = 0  # chunks salvaged
    good_offset: int = 0  # end of the last record read before the first damage
    dropped: list[DroppedRegion] = field(default_factory=list)
    complete: bool = False  # nothing dropped, the data section closed (DataEnd) and a readable footer
    problem: str | None = None  # why not complete: the first dropped region's reason, or the walk's error


class _Bad(Exception):
    """The record at an offset does not verify."""


def _parse(kind: Any, body: memoryview) -> Any:
    """Parse a record body with mcap's class and insist that it uses exactly the body."""
    stream = ReadDataStream(BytesIO(body))
    try:
        record = kind.read(stream)
    except Exception as exc:  # noqa: BLE001 - struct/unicode/EOF errors on a corrupt body
        raise _Bad(f"corrupt {kind.__name__} record ({type(exc).__name__})") from None
    if stream.count != len(body):
        raise _Bad(f"corrupt {kind.__name__} record (its fields do not fill its length)")
    return record


def _framing(mm: Any, pos: int, limit: int) -> tuple[int, int]:
    if pos + 9 > limit:
        raise _Bad(f"file ends inside a record at offset {pos}")
    opcode = mm[pos]
    length = int.from_bytes(mm[pos + 1 : pos + 9], "little")
    if pos + 9 + length > limit:
        raise _Bad(f"record at offset {pos} (opcode {opcode:#04x}, {length} bytes) runs past the end of the data ({limit})")
    return opcode, pos + 9 + length


def _chunk_at(mm: Any, pos: int, limit: int, file_size: int, validate_crc: bool = True,
              raw: bool = False) -> tuple[bytes, list[Any], int]:
    """The chunk at ``pos``: its records area decompressed, its records (with ``raw``, the Schemas
    and Channels only) and the end of its record."""
    opcode, end = _framing(mm, pos, limit)
    if opcode != _OP_CHUNK:
        raise _Bad(f"no chunk at offset {pos}")
    chunk = _parse(Chunk, memoryview(mm)[pos + 9 : end])
    try:
        data = decompress_chunk(chunk, file_size, validate_crc=validate_crc)
        return data, records_in_chunk_data(data, SCHEMA_AND_CHANNEL) if raw else records_in_chunk_data(data), end
    except BagReadError as exc:
        raise _Bad(f"corrupt chunk at offset {pos}: {exc}") from None


def _plausible_chunk_header(mm: Any, q: int, limit: int) -> bool:
    """Cheap test of a candidate chunk start: the record, compression and data lengths agree."""
    if q + 9 + _CHUNK_FIXED > limit:
        return False
    length = int.from_bytes(mm[q + 1 : q + 9], "little")
    if length < _CHUNK_FIXED + 8 or q + 9 + length > limit:
        return False
    clen = int.from_bytes(mm[q + 9 + 28 : q + 9 + 32], "little")
    if clen > 8 or q + 9 + _CHUNK_FIXED + clen + 8 > limit:
        return False
    data_at = q + 9 + _CHUNK_FIXED + clen
    data_len = int.from_bytes(mm[data_at : data_at + 8], "little")
    return data_len == length - _CHUNK_FIXED - clen - 8


def _read_summary(mm: Any, size: int, report: SalvageReport) -> tuple[int, dict[int, ChunkIndex]]:
    """Parse the footer and what can be read of the summary; returns (end of data, chunk index by offset)."""
    index: dict[int, ChunkIndex] = {}
    footer_at = size - len(MCAP_MAGIC) - _FOOTER_SIZE
    if footer_at < len(MCAP_MAGIC) or mm[size - len(MCAP_MAGIC) :] != MCAP_MAGIC or mm[footer_at] != _OP_FOOTER:
        return size, index
    if int.from_bytes(mm[footer_at + 1 : footer_at + 9], "little") != 20:
        return size, index
    summary_start, _offsets, _crc = struct.unpack_from("<QQI", mm, footer_at + 9)
    report.footer_ok = True
    if summary_start == 0 or not len(MCAP_MAGIC) < summary_start <= footer_at:
        return footer_at, index
    pos = summary_start
    view = memoryview(mm)
    try:
        while pos < footer_at:
            opcode, end = _framing(mm, pos, footer_at)
            body = view[pos + 9 : end]
            if opcode == _OP_SCHEMA:
                schema = _parse(Schema, body)
                report.summary_schemas[schema.id] = schema
            elif opcode == _OP_CHANNEL:
                channel = _parse(Channel, body)
                report.summary_channels[channel.id] = channel
            elif opcode == _OP_CHUNK_INDEX:
                ci = _parse(ChunkIndex, body)
                index[ci.chunk_start_offset] = ci
            elif opcode == _OP_STATISTICS:
                report.summary_message_count = _parse(Statistics, body).message_count
            pos = end
    except _Bad:
        pass  # the readable part of the summary is used; every indexed chunk is verified anyway
    return summary_start, index


def _lost_from_index(mm: Any, ci: ChunkIndex | None, limit: int) -> dict[int, int]:
    """Messages per channel of a dropped chunk, from its MessageIndex records (stored uncompressed)."""
    if ci is None:
        return {}
    lost: dict[int, int] = {}
    view = memoryview(mm)
    for channel_id, offset in ci.message_index_offsets.items():
        try:
            opcode, end = _framing(mm, offset, limit)
        except _Bad:
            return {}
        body = view[offset + 9 : end]
        count = _index_entries(body)
        if opcode != _OP_MESSAGE_INDEX or count is None or int.from_bytes(body[:2], "little") != channel_id:
            return {}
        lost[channel_id] = count
    return lost


def _index_entries(body: memoryview) -> int | None:
    """The entry count of a MessageIndex record's body (channel id, byte length, 16-byte entries),
    None when its lengths disagree."""
    if len(body) < 6:
        return None
    records_length = int.from_bytes(body[2:6], "little")
    return records_length // 16 if 6 + records_length == len(body) and records_length % 16 == 0 else None


def salvage_records(mm: Any, report: SalvageReport, *, stop_at_damage: bool = False, validate_crc: bool = True,
                    raw_chunks: bool = False) -> Iterator[Any]:
    """Yield the Header, Schema, Channel, Message and Metadata records that verify, in file order
    (with ``raw_chunks``: a chunk's Schemas and Channels, then the chunk as a :class:`RawChunk`).

    ``mm`` is the whole file (``bytes`` or an ``mmap``). Past a record that does not verify the walk
    resynchronises on the next chunk that does (docs/bags.md), or ends with ``stop_at_damage``;
    ``report.dropped`` lists what was skipped. Raises :class:`BagReadError` when the file does not
    start with the MCAP magic and a Header record.
    """
    size = len(mm)
    report.file_size = size
    if size < len(MCAP_MAGIC) or mm[: len(MCAP_MAGIC)] != MCAP_MAGIC:
        raise BagReadError(f"not an MCAP file (bad magic, {size} bytes)")
    view = memoryview(mm)
    try:
        opcode, pos = _framing(mm, len(MCAP_MAGIC), size)
        if opcode != _OP_HEADER:
            raise _Bad("the first record is not an MCAP header")
        report.header = _parse(Header, view[len(MCAP_MAGIC) + 9 : pos])
    except _Bad as exc:
        raise BagReadError(f"no MCAP header could be read ({exc})") from None
    yield report.header
    try:
        yield from _records_after_header(mm, report, pos, stop_at_damage, validate_crc, raw_chunks)
    finally:
        report.complete = report.footer_ok and report.data_end_seen and not report.dropped
        if report.dropped:
            report.problem = report.dropped[0].reason
        elif not report.complete:
            report.problem = "no footer or summary"


def _records_after_header(mm: Any, report: SalvageReport, pos: int, stop_at_damage: bool, validate_crc: bool,
                          raw_chunks: bool) -> Iterator[Any]:
    size = len(mm)
    view = memoryview(mm)
    limit, index = _read_summary(mm, size, report)
    while pos < limit:
        report.good_offset = pos
        try:
            opcode, end = _framing(mm, pos, limit)
            body = view[pos + 9 : end]
            if opcode == _OP_CHUNK:
                data, inner, end = _chunk_at(mm, pos, limit, size, validate_crc, raw_chunks)
                report.chunks += 1
                yield from inner
                if raw_chunks:
                    yield RawChunk(pos, data)
            elif opcode == _OP_SCHEMA:
                yield _parse(Schema, body)
            elif opcode == _OP_CHANNEL:
                yield _parse(Channel, body)
            elif opcode == _OP_MESSAGE:
                if len(body) < 22:
                    raise _Bad(f"corrupt Message record at offset {pos}")
                yield Message.read(ReadDataStream(BytesIO(body)), len(body))
            elif opcode == _OP_METADATA:
                yield _parse(Metadata, body)
            elif opcode == _OP_MESSAGE_INDEX:
                if _index_entries(body) is None:
                    raise _Bad(f"corrupt MessageIndex record at offset {pos}")
            elif opcode == _OP_DATA_END:
                report.data_end_seen = True
                report.good_offset = size if report.footer_ok else end
                return
            elif opcode == _OP_FOOTER or opcode not in _SKIPPABLE:
                raise _Bad(f"unexpected record (opcode {opcode:#04x}) at offset {pos}")
            pos = end
        except _Bad as exc:
            reason = str(exc) if "offset" in str(exc) else f"{exc} at offset {pos}"
            nxt = None if stop_at_damage else _resynchronise(mm, pos, limit, size, index)
            report.dropped.append(
                DroppedRegion(pos, limit if nxt is None else nxt, reason, _lost_from_index(mm, index.get(pos), limit))
            )
            if nxt is None:
                return
            pos = nxt
    report.good_offset = pos


def _resynchronise(mm: Any, pos: int, limit: int, size: int, index: dict[int, ChunkIndex]) -> int | None:
    """Offset of the next chunk after ``pos`` that verifies, or None."""
    def verifies(offset: int) -> bool:
        try:
            _chunk_at(mm, offset, limit, size)
        except _Bad:
            return False
        return True

    for offset in sorted(o for o in index if pos < o < limit):
        if verifies(offset):
            return offset
    q = pos
    while True:
        q = mm.find(b"\x06", q + 1, limit)
        if q < 0:
            return None
        if _plausible_chunk_header(mm, q, limit) and verifies(q):
            return q


def open_mapped(path: Any) -> Any:
    """The file mapped read-only (``b""`` for an empty file); close it with :func:`close_mapped`."""
    with open(path, "rb") as handle:
        size = handle.seek(0, 2)
        if size == 0:
            return b""
        return mmap.mmap(handle.fileno(), 0, access=mmap.ACCESS_READ)


def close_mapped(mm: Any) -> None:
    """Unmap what :func:`open_mapped` mapped (a record still referencing it keeps it until collected)."""
    if hasattr(mm, "close"):
        try:
            mm.close()
        except BufferError:
            pass


def _scan(mm: Any, state: SalvageReport, *, validate_crc: bool = True, raw_chunks: bool = False) -> Iterator[Any]:
    """:func:`salvage_records` up to the first damage, into ``state``."""
    try:
        yield from salvage_records(mm, state, stop_at_damage=True, validate_crc=validate_crc, raw_chunks=raw_chunks)
    except BagReadError as exc:  # no magic or header
        state.problem = str(exc)


def _gather_u64(buf: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    return buf[offsets[:, None] + np.arange(8)].copy().view("<u8").reshape(-1).astype(np.int64)


@dataclass
class RawChunk:
    """A chunk's records area, decompressed (within :func:`chunk_size_cap`)."""

    offset: int  # of the Chunk record in the file
    data: bytes
    message_index: dict[int, np.ndarray] | None = None  # channel id -> Message record offsets, from the file's index

    def message_offsets(self, channel_ids: Iterable[int]) -> dict[int, np.ndarray]:
        """Offsets in ``data`` of the Message records of each of ``channel_ids`` (file order), from
        the message index when it covers them, else from one pass over the record framing."""
        ids = set(channel_ids)
        if self.message_index is not None and ids <= self.message_index.keys():
            return {cid: self.message_index[cid] for cid in ids}
        found: dict[int, list[int]] = {cid: [] for cid in ids}
        data = self.data
        try:
            for opcode, pos, body_end in record_frames(data):
                if opcode == _OP_MESSAGE and body_end - pos >= 11:
                    offsets = found.get(data[pos + 9] | data[pos + 10] << 8)
                    if offsets is not None:
                        offsets.append(pos)
        except BagReadError as exc:
            raise BagReadError(f"corrupt chunk at offset {self.offset}: {exc}") from None
        return {cid: np.asarray(v, dtype=np.int64) for cid, v in found.items()}

    def message_fields(self, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(log_time_ns, publish_time_ns, payload_start, payload_length)`` of the Message records
        at ``offsets`` (int64 arrays)."""
        buf = np.frombuffer(self.data, dtype=np.uint8)
        lengths = _gather_u64(buf, offsets + 1) - _MESSAGE_HEADER
        return _gather_u64(buf, offsets + 15), _gather_u64(buf, offsets + 23), offsets + 9 + _MESSAGE_HEADER, lengths


def _indexed_offsets(handle: IO[bytes], index: ChunkIndex, wanted: set[int], data: bytes) -> dict[int, np.ndarray] | None:
    """The wanted channels' Message record offsets in a chunk, from its MessageIndex records
    (read raw: mcap builds a tuple per entry); None when the index is absent or does not match
    the chunk (every offset must point at a Message record of that channel)."""
    if not index.message_index_offsets or index.message_index_length <= 0:
        return None
    base = min(index.message_index_offsets.values())
    handle.seek(base)
    block = handle.read(index.message_index_length)
    if len(block) != index.message_index_length:
        return None
    buf = np.frombuffer(data, dtype=np.uint8)
    found = {cid: np.zeros(0, dtype=np.int64) for cid in wanted}
    for cid, offset in index.message_index_offsets.items():
        if cid not in wanted:
            continue
        o = offset - base
        if o < 0 or o + 15 > len(block) or block[o] != _OP_MESSAGE_INDEX:
            return None
        record_cid = int.from_bytes(block[o + 9 : o + 11], "little")
        size = int.from_bytes(block[o + 11 : o + 15], "little")
        if record_cid != cid or o + 15 + size > len(block) or size % 16:
            return None
        p = np.frombuffer(block, dtype="<u8", count=size // 8, offset=o + 15).reshape(-1, 2)[:, 1].astype(np.int64)
        if p.size:
            if p.min() < 0 or p.max() + 9 + _MESSAGE_HEADER > buf.size or np.any(buf[p] != _OP_MESSAGE):
                return None
            if np.any(buf[p + 9].astype(np.int64) + 256 * buf[p + 10].astype(np.int64) != cid):
                return None
        found[cid] = np.sort(p)
    return found


def _open_checked(path: Path) -> IO[bytes]:
    """``path`` opened for reading, its size and magic checked (one-line :class:`BagReadError`)."""
    try:
        size = path.stat().st_size
        handle = open(path, "rb")
    except OSError as exc:
        raise BagReadError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if size == 0:
        handle.close()
        raise BagReadError(f"{path}: empty file (0 bytes), not an MCAP bag")
    head = handle.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        handle.close()
        raise BagReadError(f"{path}: not an MCAP file (bad magic {head[:8]!r})")
    handle.seek(0)
    return handle


def iter_chunks(
    path: Path,
    state: SalvageReport,
    topics: set[str] | None = None,
    *,
    allow_truncated: bool = False,
) -> Iterator[Header | Schema | Channel | Statistics | Message | RawChunk]:
    """The bulk records of one MCAP file: its Header, then Schemas and Channels, the summary's
    Statistics (when it has one), loose Messages and decompressed :class:`RawChunk` s.

    A complete file with a chunk index is read chunk by chunk through its summary; chunks that hold
    none of ``topics`` (None: all) are skipped. A file without a summary is refused (one line naming
    the file) unless ``allow_truncated``: then it is walked up to its last complete record and
    ``state.complete`` is False. A file without a chunk index is walked record by record; damage
    there is an error. CRCs are not checked (the analysis reads every chunk of long bags).
    """
    with _open_checked(path) as handle:
        reader = SeekingReader(handle, record_size_limit=os.fstat(handle.fileno()).st_size)
        try:
            header = reader.get_header()
        except (McapError, struct.error, ValueError, EOFError, StopIteration) as exc:
            raise BagReadError(f"{path}: corrupt MCAP header ({type(exc).__name__})") from None
        yield header
        try:
            summary = reader.get_summary()
        except (McapError, struct.error, ValueError, EOFError, OSError) as exc:
            if not allow_truncated:
                raise BagReadError(
                    f"{path}: truncated or corrupt MCAP (no valid footer/summary: {type(exc).__name__}); "
                    "'hybrid-sim bag repair' can rebuild it (or read it as it is with --allow-truncated)") from None
            summary = None
        if summary is None or not summary.chunk_indexes:
            mm = mmap.mmap(handle.fileno(), 0, access=mmap.ACCESS_READ)
            try:
                for record in _scan(mm, state, validate_crc=False, raw_chunks=True):
                    if isinstance(record, (Schema, Channel, Message, RawChunk)):
                        yield record
            finally:
                close_mapped(mm)
            if not state.complete and not (allow_truncated and summary is None):
                raise BagReadError(f"{path}: truncated or corrupt MCAP ({state.problem})")
            return
        state.complete = True
        yield from summary.schemas.values()
        yield from summary.channels.values()
        if summary.statistics is not None:
            yield summary.statistics
        wanted = {cid for cid, ch in summary.channels.items() if topics is None or ch.topic in topics}
        file_size = os.fstat(handle.fileno()).st_size
        for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            if index.message_index_offsets and not wanted & index.message_index_offsets.keys():
                continue  # the chunk index says: none of the wanted channels in this chunk
            try:
                handle.seek(index.chunk_start_offset + 1 + 8)
                data = decompress_chunk(Chunk.read(ReadDataStream(handle)), file_size, validate_crc=False)
            except BagReadError as exc:
                raise BagReadError(f"{path}: corrupt chunk at offset {index.chunk_start_offset}: {exc}") from None
            except Exception as exc:  # noqa: BLE001 - mcap, struct and unicode errors on damaged data
                raise BagReadError(f"{path}: corrupt chunk at offset {index.chunk_start_offset} ({type(exc).__name__})") from None
            state.chunks += 1
            yield RawChunk(index.chunk_start_offset, data, _indexed_offsets(handle, index, wanted, data))


def _walk(mcap_path: Path, state: SalvageReport) -> Iterator[Any]:
    """:func:`_scan` of the file at ``mcap_path`` (one-line :class:`BagReadError` if it cannot be opened)."""
    try:
        mm = open_mapped(mcap_path)
    except OSError as exc:
        raise BagReadError(f"cannot open {mcap_path}: {exc.strerror or exc}") from None
    try:
        yield from _scan(mm, state)
    finally:
        close_mapped(mm)


def iter_messages(
    path: str | os.PathLike[str],
    topics: Iterable[str] | None = None,
    *,
    decode: bool = True,
    allow_truncated: bool = False,
) -> Iterator[BagMessage]:
    """Messages of a bag (every file of a split bag, in order) in file order (the order they were
    written).

    A file cut short raises :class:`BagReadError` (naming the file and offset) after its last
    complete chunk, unless ``allow_truncated`` is True.
    """
    wanted = None if topics is None else set(topics)
    factory = None
    if decode:
        from mcap_ros2.decoder import DecoderFactory

        factory = DecoderFactory()
    for mcap_path in bag_files(path)[0]:
        yield from _file_messages(mcap_path, wanted, factory, allow_truncated)


def _file_messages(mcap_path: Path, wanted: set[str] | None, factory: Any, allow_truncated: bool) -> Iterator[BagMessage]:
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    decoders: dict[int, Any] = {}
    state = SalvageReport()
    for record in _walk(mcap_path, state):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                raise BagReadError(f"{mcap_path}: message on unknown channel id {record.channel_id}")
            if wanted is not None and channel.topic not in wanted:
                continue
            schema = schemas.get(channel.schema_id)
            type_name = schema.name if schema is not None else ""
            decoded = None
            if factory is not None:
                if channel.id not in decoders:
                    decoder = factory.decoder_for(channel.message_encoding, schema) if schema else None
                    if decoder is None:
                        raise BagReadError(f"{mcap_path}: cannot decode {channel.message_encoding!r} messages of {type_name!r} on {channel.topic}")
                    decoders[channel.id] = decoder
                decoded = decoders[channel.id](record.data)
            yield BagMessage(
                topic=channel.topic,
                type=type_name,
                log_time_ns=record.log_time,
                publish_time_ns=record.publish_time,
                sequence=record.sequence,
                data=bytes(record.data),
                message=decoded,
            )
    if not state.complete and not allow_truncated:
        raise BagReadError(
            f"{mcap_path} is incomplete: {state.problem or 'no footer'}; the last complete record ends at "
            f"offset {state.good_offset} of {state.file_size} (run `hybrid-sim bag repair`)"
        )


@dataclass(kw_only=True)
class BagInfo(SalvageReport):
    """:func:`read_bag_info`'s summary of one MCAP file: what the walk found, and its topics."""

    mcap_path: Path
    profile: str = ""
    library: str = ""
    topics: dict[str, str] = field(default_factory=dict)  # topic -> type
    message_counts: dict[str, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    metadata_yaml: BagMetadata | None = None  # metadata.yaml, when the folder has one

    @property
    def message_count(self) -> int:
        return sum(self.message_counts.values())


def read_bag_info(path: str | os.PathLike[str]) -> BagInfo:
    """Walk the whole file and summarise it (works on truncated files too)."""
    mcap_path = resolve_mcap_path(path)
    info = BagInfo(mcap_path=mcap_path)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    for record in _walk(mcap_path, info):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
            schema = schemas.get(record.schema_id)
            info.topics[record.topic] = schema.name if schema else ""
            info.message_counts.setdefault(record.topic, 0)
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is not None:
                info.message_counts[channel.topic] = info.message_counts.get(channel.topic, 0) + 1
            info.start_ns = record.log_time if info.start_ns is None else min(info.start_ns, record.log_time)
            info.end_ns = record.log_time if info.end_ns is None else max(info.end_ns, record.log_time)
    if info.header is not None:
        info.profile, info.library = info.header.profile, info.header.library
    if (mcap_path.parent / METADATA_FILE).is_file():
        info.metadata_yaml = read_metadata_yaml(mcap_path.parent)
    return info

"""Bounded decoding of MCAP chunks from a file that may be corrupt or hostile (docs/bags.md, "Reading
and repair"): every reader of chunks decompresses through :func:`decompress_chunk`. Pure Python.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterator
from io import BytesIO

from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Chunk, McapRecord, Message, Schema

from hybrid_sim.bag.errors import BagReadError

MAX_CHUNK_RATIO = 1000
"""Largest accepted uncompressed/compressed size ratio of a chunk (zstd reaches ~10-20x on this
project's messages; 1000x is only reached by long runs of identical bytes)."""

MIN_CHUNK_CAP = 1 << 20
"""A chunk may always claim up to 1 MiB, whatever its compressed size."""

_READ_STEP = 1 << 20

_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE = 0x03, 0x04, 0x05
SCHEMA_AND_CHANNEL = frozenset((_OP_SCHEMA, _OP_CHANNEL))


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
        crc = zlib.crc32(data)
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

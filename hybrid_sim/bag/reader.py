"""Small reading helpers for rosbag2 MCAP bags (this project's, or any other writer's).

``iter_messages(path)`` yields :class:`BagMessage` (topic, type, log/publish time in ns, sequence,
the CDR bytes and, with ``decode=True``, the message decoded by ``mcap_ros2``) in file order. It
walks the records itself, so it also reads a file cut short by a crash (``allow_truncated=True``):
every complete chunk is used (its CRC checked when it has one), the cut one is not.
``read_bag_info(path)`` summarises a bag (metadata, topics, counts, whether the file is complete).

``path`` is a bag folder (with or without ``metadata.yaml``) or an ``.mcap`` file. Pure Python.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from mcap.exceptions import RecordLengthLimitExceeded
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from hybrid_sim.bag.errors import BagReadError
from hybrid_sim.bag.limits import chunk_records
from hybrid_sim.bag.metadata import METADATA_FILE, BagMetadata, read_metadata_yaml, resolve_bag_files
from hybrid_sim.safe_yaml import YamlError, load_yaml

__all__ = [
    "BagMessage",
    "BagInfo",
    "ScanState",
    "resolve_mcap_path",
    "iter_records",
    "iter_messages",
    "read_bag_info",
    "read_messages",
]


@dataclass(frozen=True)
class BagMessage:
    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes
    message: Any = None  # decoded (mcap_ros2 object with attribute access) when decode=True


@dataclass
class ScanState:
    """Outcome of walking a file's records (filled in while iterating)."""

    path: Path
    file_size: int = 0
    good_offset: int = 0  # end of the last complete, valid record
    complete: bool = False  # the footer and closing magic were read
    problem: str | None = None  # why the walk stopped early
    chunks: int = 0
    header: Header | None = None


def resolve_mcap_path(path: str | os.PathLike[str]) -> Path:
    """The MCAP file of a bag folder (``relative_file_paths[0]`` of metadata.yaml, contained in the
    folder, else the one ``*.mcap`` file), or ``path`` itself when it is a file."""
    p = Path(path)
    if p.is_file():
        return p
    if not p.is_dir():
        raise BagReadError(f"no bag at {p}: not a folder or a file")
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
        raise BagReadError(f"no .mcap file in bag folder {p}")
    raise BagReadError(f"{p} holds {len(candidates)} .mcap files ({', '.join(c.name for c in candidates)}); name one")


class _ExactReads:
    """File wrapper whose ``read(n)`` returns exactly ``n`` bytes or raises (a cut record)."""

    def __init__(self, handle: IO[bytes]) -> None:
        self._handle = handle

    def read(self, n: int = -1) -> bytes:
        data = self._handle.read(n)
        if n is not None and n >= 0 and len(data) < n:
            raise _Truncated(self._handle.tell() - len(data), n)
        return data


class _Truncated(Exception):
    def __init__(self, offset: int, wanted: int) -> None:
        super().__init__(f"file ends inside a record at offset {offset} ({wanted} bytes wanted)")


def iter_records(handle: IO[bytes], state: ScanState, *, validate_crcs: bool = True) -> Iterator[Any]:
    """Yield the records of an MCAP stream in file order, chunks broken up into their records.

    A chunk's records are yielded only once the whole chunk is read, decompressed and (when it
    carries a CRC) validated. The walk stops at the footer (``state.complete``) or at the first
    incomplete/invalid record (``state.problem`` says what and where; ``state.good_offset`` is the
    end of the last good record).
    """
    handle.seek(0, os.SEEK_END)
    state.file_size = handle.tell()
    handle.seek(0)
    reader = StreamReader(_ExactReads(handle), skip_magic=False, emit_chunks=True, record_size_limit=state.file_size)  # type: ignore[arg-type]
    records = reader.records
    while True:
        start = handle.tell()
        try:
            record = next(records)
        except StopIteration:
            state.complete = True
            state.good_offset = handle.tell()
            return
        except _Truncated as exc:
            state.problem = str(exc)
            return
        except RecordLengthLimitExceeded as exc:
            state.problem = f"record at offset {start} runs past the end of the file ({state.file_size} bytes): {exc}"
            return
        except Exception as exc:  # noqa: BLE001 - McapError, struct/zstd/unicode errors on garbage
            state.problem = f"invalid record at offset {start}: {type(exc).__name__}: {exc}"
            return
        if isinstance(record, Chunk):
            try:
                inner = chunk_records(record, state.file_size, validate_crc=validate_crcs)
            except BagReadError as exc:
                state.problem = f"corrupt chunk at offset {start}: {exc}"
                return
            state.chunks += 1
            state.good_offset = handle.tell()
            yield from inner
            continue
        if isinstance(record, Header):
            state.header = record
        state.good_offset = handle.tell()
        yield record
        if isinstance(record, Footer):
            # StreamReader reads the closing magic after the footer; the next call ends the walk.
            continue


def _decoder_factory():
    from mcap_ros2.decoder import DecoderFactory

    return DecoderFactory()


def iter_messages(
    path: str | os.PathLike[str],
    topics: Iterable[str] | None = None,
    *,
    decode: bool = True,
    allow_truncated: bool = False,
) -> Iterator[BagMessage]:
    """Messages of a bag in file order (the order they were written).

    A file cut short raises :class:`BagReadError` (naming the file and offset) after its last
    complete chunk, unless ``allow_truncated`` is True.
    """
    mcap_path = resolve_mcap_path(path)
    wanted = None if topics is None else set(topics)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    decoders: dict[int, Any] = {}
    factory = _decoder_factory() if decode else None
    state = ScanState(mcap_path)
    try:
        handle = open(mcap_path, "rb")
    except OSError as exc:
        raise BagReadError(f"cannot open {mcap_path}: {exc.strerror or exc}") from None
    with handle:
        for record in iter_records(handle, state):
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


def read_messages(path: str | os.PathLike[str], **kwargs: Any) -> list[BagMessage]:
    return list(iter_messages(path, **kwargs))


@dataclass
class BagInfo:
    mcap_path: Path
    complete: bool
    problem: str | None
    file_size: int
    good_offset: int
    chunks: int
    profile: str
    library: str
    topics: dict[str, str] = field(default_factory=dict)  # topic -> type
    message_counts: dict[str, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    metadata_yaml: BagMetadata | None = None  # metadata.yaml, when the folder has one
    metadata_record: dict[str, Any] | None = None  # the last rosbag2 metadata record, parsed
    channel_metadata: dict[str, dict[str, str]] = field(default_factory=dict)

    @property
    def message_count(self) -> int:
        return sum(self.message_counts.values())


def read_bag_info(path: str | os.PathLike[str]) -> BagInfo:
    """Walk the whole file and summarise it (works on truncated files too)."""
    mcap_path = resolve_mcap_path(path)
    state = ScanState(mcap_path)
    topics: dict[str, str] = {}
    counts: dict[str, int] = {}
    channel_meta: dict[str, dict[str, str]] = {}
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    start = end = None
    record_meta: dict[str, Any] | None = None
    try:
        handle = open(mcap_path, "rb")
    except OSError as exc:
        raise BagReadError(f"cannot open {mcap_path}: {exc.strerror or exc}") from None
    with handle:
        for record in iter_records(handle, state):
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
                schema = schemas.get(record.schema_id)
                topics[record.topic] = schema.name if schema else ""
                counts.setdefault(record.topic, 0)
                channel_meta[record.topic] = dict(record.metadata)
            elif isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is not None:
                    counts[channel.topic] = counts.get(channel.topic, 0) + 1
                start = record.log_time if start is None else min(start, record.log_time)
                end = record.log_time if end is None else max(end, record.log_time)
            elif isinstance(record, Metadata) and record.name == "rosbag2":
                try:
                    record_meta = load_yaml(record.metadata.get("serialized_metadata", ""), "rosbag2 metadata record") or None
                except YamlError:
                    record_meta = None
    folder = mcap_path.parent
    meta_yaml = read_metadata_yaml(folder) if (folder / METADATA_FILE).is_file() else None
    header = state.header
    return BagInfo(
        mcap_path=mcap_path,
        complete=state.complete,
        problem=state.problem,
        file_size=state.file_size,
        good_offset=state.good_offset,
        chunks=state.chunks,
        profile=header.profile if header else "",
        library=header.library if header else "",
        topics=topics,
        message_counts=counts,
        start_ns=start,
        end_ns=end,
        metadata_yaml=meta_yaml,
        metadata_record=record_meta,
        channel_metadata=channel_meta,
    )

"""Rebuild a bag cut short by a crash (SIGKILL, power loss, full disk).

``repair_bag(path)`` walks the MCAP file record by record (:func:`hybrid_sim.bag.reader.iter_records`),
keeps everything up to the last complete chunk (CRC-checked when the chunk has a CRC) and writes a
new, complete file with the ``mcap`` library: same header profile, schemas, channels (ids, topic
metadata) and messages (log/publish times, sequence, bytes), fresh chunks, message and chunk
indexes, statistics, summary and a final ``rosbag2`` metadata record; then ``metadata.yaml``, built
from what the file holds (QoS and type hashes from the channel metadata). The original is kept as
``<file>.orig`` unless ``keep_original=False``. A complete file only gets its ``metadata.yaml``
rewritten (``force=True`` rewrites the file as well).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.records import Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter

from hybrid_sim.bag.errors import BagError, BagRepairError
from hybrid_sim.bag.metadata import (
    BagMetadata,
    TopicInfo,
    parse_qos_profiles,
    write_metadata_yaml,
)
from hybrid_sim.bag.reader import ScanState, iter_records, resolve_mcap_path
from hybrid_sim.bag.writer import flush_chunk

__all__ = ["RepairResult", "repair_bag"]

_CHUNK_DURATION_NS = 500_000_000


@dataclass
class RepairResult:
    mcap_path: Path
    was_complete: bool
    rewritten: bool
    problem: str | None  # why the original file was incomplete
    original_size: int
    kept_bytes: int  # end of the last complete record in the original
    messages: int
    chunks_read: int
    backup_path: Path | None
    metadata: BagMetadata


def _compression_of(name: str) -> CompressionType:
    return {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}.get(name, CompressionType.NONE)


def repair_bag(
    path: str | os.PathLike[str],
    *,
    keep_original: bool = True,
    force: bool = False,
    compression: str = "zstd",
) -> RepairResult:
    """Repair the bag at ``path`` (folder or ``.mcap`` file); see the module docstring."""
    mcap_path = resolve_mcap_path(path)
    bag_dir = mcap_path.parent
    state = ScanState(mcap_path)
    tmp_path = mcap_path.with_name(mcap_path.name + ".repair.tmp")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    channel_map: dict[int, int] = {}
    schema_map: dict[int, int] = {}
    topics: dict[str, TopicInfo] = {}
    meta = BagMetadata(relative_file_paths=[mcap_path.name])
    record_meta: dict | None = None
    other_metadata: list[Metadata] = []
    messages = 0

    # First pass: is the file complete? (cheap enough; a complete file needs no rewrite)
    with open(mcap_path, "rb") as handle:
        for _ in iter_records(handle, state, validate_crcs=True):
            pass
    if state.header is not None and state.header.profile != "ros2":
        raise BagRepairError(
            f"{mcap_path}: MCAP profile {state.header.profile!r} is not 'ros2': not a rosbag2 bag, nothing was written"
        )
    was_complete = state.complete
    rewrite = force or not was_complete
    problem = state.problem

    out = None
    writer: McapWriter | None = None
    if rewrite:
        try:
            out = open(tmp_path, "wb")
        except OSError as exc:
            raise BagRepairError(f"cannot create {tmp_path}: {exc.strerror or exc}") from None
    chunk_first: int | None = None
    state2 = ScanState(mcap_path)
    try:
        with open(mcap_path, "rb") as handle:
            for record in iter_records(handle, state2, validate_crcs=True):
                if state2.header is not None and writer is None and out is not None:
                    writer = McapWriter(out, compression=_compression_of(compression), index_types=IndexType.ALL)
                    writer.start(profile=state2.header.profile, library=state2.header.library)
                if isinstance(record, Schema):
                    schemas[record.id] = record
                    if writer is not None and record.id not in schema_map:
                        schema_map[record.id] = writer.register_schema(record.name, record.encoding, record.data)
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    schema = schemas.get(record.schema_id)
                    if record.topic not in topics:
                        try:
                            qos = parse_qos_profiles(record.metadata.get("offered_qos_profiles", ""))
                        except (BagError, yaml.YAMLError):
                            qos = []
                        info = TopicInfo(
                            name=record.topic,
                            type=schema.name if schema else "",
                            offered_qos_profiles=qos,
                            type_description_hash=record.metadata.get("topic_type_hash", ""),
                            serialization_format=record.message_encoding,
                        )
                        topics[record.topic] = info
                        meta.topics.append(info)
                    if writer is not None and record.id not in channel_map:
                        channel_map[record.id] = writer.register_channel(
                            record.topic,
                            record.message_encoding,
                            schema_map.get(record.schema_id, 0),
                            dict(record.metadata),
                        )
                elif isinstance(record, Message):
                    channel = channels.get(record.channel_id)
                    if channel is None:
                        continue  # its channel was in the lost part: cannot be interpreted
                    topics[channel.topic].message_count += 1
                    meta.observe(record.log_time)
                    messages += 1
                    if writer is not None:
                        if chunk_first is not None and abs(record.log_time - chunk_first) >= _CHUNK_DURATION_NS:
                            flush_chunk(writer)
                            chunk_first = None
                        writer.add_message(
                            channel_map[record.channel_id], record.log_time, record.data, record.publish_time, record.sequence
                        )
                        if chunk_first is None:
                            chunk_first = record.log_time
                elif isinstance(record, Metadata):
                    if record.name == "rosbag2":
                        try:
                            record_meta = yaml.safe_load(record.metadata.get("serialized_metadata", "")) or None
                        except yaml.YAMLError:
                            record_meta = None
                    else:
                        other_metadata.append(record)
        if state2.header is None:
            raise BagRepairError(f"{mcap_path}: no MCAP header could be read ({state2.problem or 'empty file'})")
        # Carry over what rosbag2 itself knew (distro, custom data) from its last metadata record.
        if isinstance(record_meta, dict):
            meta.ros_distro = str(record_meta.get("ros_distro") or meta.ros_distro)
            meta.custom_data = {str(k): str(v) for k, v in (record_meta.get("custom_data") or {}).items()}
            meta.compression_format = str(record_meta.get("compression_format") or "")
            meta.compression_mode = str(record_meta.get("compression_mode") or "")
        if writer is not None:
            for md in other_metadata:
                writer.add_metadata(md.name, dict(md.metadata))
            writer.add_metadata("rosbag2", {"serialized_metadata": meta.serialized()})
            writer.finish()
    except BaseException:
        if out is not None:
            out.close()
            tmp_path.unlink(missing_ok=True)
        raise
    backup = None
    if out is not None:
        out.flush()
        os.fsync(out.fileno())
        out.close()
        if keep_original:
            backup = mcap_path.with_name(mcap_path.name + ".orig")
            os.replace(mcap_path, backup)
        os.replace(tmp_path, mcap_path)
    write_metadata_yaml(bag_dir, meta)
    return RepairResult(
        mcap_path=mcap_path,
        was_complete=was_complete,
        rewritten=rewrite,
        problem=problem,
        original_size=state.file_size,
        kept_bytes=state.good_offset,
        messages=messages,
        chunks_read=state.chunks,
        backup_path=backup,
        metadata=meta,
    )

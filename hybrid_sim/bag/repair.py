"""Rebuild a damaged bag without losing what reads (docs/bags.md, "Reading and repair"): what
:func:`~hybrid_sim.bag.reader.salvage_records` finds goes into a new file written with the ``mcap``
library, then ``metadata.yaml``; the originals are kept as backups and replaced only once the new
content is written whole.
"""

from __future__ import annotations

import errno
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.records import Channel, Header, Message, Metadata, Schema
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter

from hybrid_sim.bag.errors import BagError, BagPathError, BagReadError, BagRepairError
from hybrid_sim.bag.metadata import METADATA_FILE, BagMetadata, TopicInfo, parse_qos_profiles
from hybrid_sim.bag.record import RECORD_KEYS, record_updates
from hybrid_sim.bag.reader import DroppedRegion, SalvageReport, close_mapped, open_mapped, resolve_mcap_path, salvage_records
from hybrid_sim.safe_yaml import YamlError, load_yaml

_CHUNK_DURATION_NS = 500_000_000
MAX_BACKUPS = 100
"""Numbered backups ``.orig``, ``.orig.1`` ... ``.orig.99``; beyond that repair refuses."""


@dataclass
class RepairResult:
    mcap_path: Path
    was_complete: bool
    rewritten: bool
    problem: str | None  # why the original file was incomplete (the first dropped region)
    messages: int
    chunks_read: int  # chunks salvaged from the original
    backup_path: Path | None
    metadata: BagMetadata
    dropped: list[DroppedRegion] = field(default_factory=list)
    orphan_messages: int = 0  # messages whose channel was lost with a damaged chunk
    metadata_backup_path: Path | None = None
    summary_message_count: int | None = None  # what the original summary said, when readable
    notes: list[str] = field(default_factory=list)

    @property
    def dropped_bytes(self) -> int:
        return sum(d.size for d in self.dropped)


def _compression_of(name: str) -> CompressionType:
    return {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}.get(name, CompressionType.NONE)


def _locate(path: str | os.PathLike[str]) -> tuple[Path, Path, list[str]]:
    """(bag folder, MCAP file inside it, notes). A metadata.yaml that cannot be parsed is rebuilt
    from the folder's one ``*.mcap`` file; one that lists a file outside the folder is refused."""
    p = Path(path)
    notes: list[str] = []
    if p.is_file() or p.is_symlink():
        mcap_path = p
    else:
        try:
            mcap_path = resolve_mcap_path(p)
        except BagPathError:
            raise
        except BagReadError as exc:
            candidates = sorted(p.glob("*.mcap")) if p.is_dir() else []
            if len(candidates) != 1 or not (p / METADATA_FILE).is_file():
                raise
            mcap_path = candidates[0]
            notes.append(f"metadata.yaml was unreadable ({exc}); rebuilt from {mcap_path.name}")
    if mcap_path.is_symlink():
        raise BagPathError(f"{mcap_path} is a symlink; repair only rewrites regular files inside the bag folder")
    if not mcap_path.is_file():
        raise BagRepairError(f"{mcap_path}: not a regular file")
    return mcap_path.parent, mcap_path, notes


def _carried_metadata(record: Metadata | None, meta: BagMetadata) -> None:
    """Distro, compression and custom data of the last ``rosbag2`` record, when it is well formed."""
    if record is None:
        return
    try:
        node = load_yaml(record.metadata.get("serialized_metadata", ""), "rosbag2 metadata record")
    except YamlError:
        return
    if not isinstance(node, dict):
        return
    for key in ("ros_distro", "compression_format", "compression_mode"):
        value = node.get(key)
        if isinstance(value, str) and value:
            setattr(meta, key, value)
    custom = node.get("custom_data")
    if isinstance(custom, dict):
        meta.custom_data = {str(k): str(v) for k, v in custom.items() if isinstance(v, (str, int, float, bool))}


class _Rebuild:
    """State of one salvage pass: what was seen, and (when writing) the new file."""

    def __init__(self, mcap_name: str, report: SalvageReport, writer: McapWriter | None) -> None:
        self.report = report
        self.writer = writer
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.schema_ids: dict[int, int] = {}
        self.channel_ids: dict[int, int] = {}
        self.topics: dict[str, TopicInfo] = {}
        self.meta = BagMetadata(relative_file_paths=[mcap_name])
        self.rosbag2_record: Metadata | None = None
        self.other_metadata: list[Metadata] = []
        self.messages = 0
        self.orphans = 0
        self.chunk_first: int | None = None
        self.record: dict[str, bytes] = {}  # the last message of each of the run's record topics

    def _channel(self, channel_id: int) -> Channel | None:
        channel = self.channels.get(channel_id) or self.report.summary_channels.get(channel_id)
        if channel is None:
            return None
        if channel_id not in self.channels:
            self.channels[channel_id] = channel
        schema = self.schemas.get(channel.schema_id) or self.report.summary_schemas.get(channel.schema_id)
        if channel.topic not in self.topics:
            try:
                qos = parse_qos_profiles(channel.metadata.get("offered_qos_profiles", ""))
            except BagError:
                qos = []
            info = TopicInfo(
                name=channel.topic,
                type=schema.name if schema else "",
                offered_qos_profiles=qos,
                type_description_hash=channel.metadata.get("topic_type_hash", ""),
                serialization_format=channel.message_encoding,
            )
            self.topics[channel.topic] = info
            self.meta.topics.append(info)
        if self.writer is not None and channel_id not in self.channel_ids:
            schema_id = 0
            if schema is not None:
                if schema.id not in self.schema_ids:
                    self.schema_ids[schema.id] = self.writer.register_schema(schema.name, schema.encoding, schema.data)
                schema_id = self.schema_ids[schema.id]
            self.channel_ids[channel_id] = self.writer.register_channel(
                channel.topic, channel.message_encoding, schema_id, dict(channel.metadata)
            )
        return channel

    def add(self, record: Any) -> None:
        if isinstance(record, Schema):
            self.schemas.setdefault(record.id, record)
        elif isinstance(record, Channel):
            self.channels.setdefault(record.id, record)
        elif isinstance(record, Message):
            channel = self._channel(record.channel_id)
            if channel is None:
                self.orphans += 1  # its channel was lost with a damaged chunk and the summary
                return
            self.topics[channel.topic].message_count += 1
            if channel.topic in RECORD_KEYS:
                self.record[channel.topic] = bytes(record.data)
            self.meta.observe(record.log_time)
            self.messages += 1
            if self.writer is not None:
                if self.chunk_first is not None and abs(record.log_time - self.chunk_first) >= _CHUNK_DURATION_NS:
                    self.writer.flush()
                    self.chunk_first = None
                self.writer.add_message(
                    self.channel_ids[record.channel_id], record.log_time, record.data, record.publish_time, record.sequence
                )
                if self.chunk_first is None:
                    self.chunk_first = record.log_time
        elif isinstance(record, Metadata):
            if record.name == "rosbag2":
                self.rosbag2_record = record
            else:
                self.other_metadata.append(record)

    def finish(self) -> None:
        _carried_metadata(self.rosbag2_record, self.meta)
        # the run's record from its messages where the carried custom_data lacks it (a recorder killed before its close)
        self.meta.custom_data.update(record_updates(self.record, self.meta.custom_data))
        if self.writer is not None:
            for md in self.other_metadata:
                self.writer.add_metadata(md.name, dict(md.metadata))
            self.writer.add_metadata("rosbag2", {"serialized_metadata": self.meta.serialized()})
            self.writer.finish()


def _salvage_pass(mm: Any, mcap_name: str, out: Any | None, compression: str) -> _Rebuild:
    report = SalvageReport()
    records = salvage_records(mm, report)
    header = next(records)
    assert isinstance(header, Header)
    if header.profile != "ros2":
        raise BagRepairError(f"MCAP profile {header.profile[:40]!r} is not 'ros2': not a rosbag2 bag, nothing was written")
    writer = None
    if out is not None:
        writer = McapWriter(out, compression=_compression_of(compression), index_types=IndexType.ALL)
        writer.start(profile=header.profile, library=header.library)
    state = _Rebuild(mcap_name, report, writer)
    for record in records:
        state.add(record)
    state.finish()
    return state


def _link_backup(path: Path) -> Path:
    """Hard-link ``path`` to the first free ``<path>.orig[.N]``; never replaces an existing file."""
    for n in range(MAX_BACKUPS):
        backup = path.with_name(path.name + (".orig" if n == 0 else f".orig.{n}"))
        try:
            os.link(path, backup)
            return backup
        except FileExistsError:
            continue
        except OSError as exc:
            if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EXDEV, errno.EMLINK):
                raise
            if backup.exists() or backup.is_symlink():
                continue
            fd = os.open(backup, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)  # no hard links here: copy
            with os.fdopen(fd, "wb") as dst, open(path, "rb") as src:
                while block := src.read(1 << 20):
                    dst.write(block)
                dst.flush()
                os.fsync(dst.fileno())
            return backup
    raise BagRepairError(f"{path}: {MAX_BACKUPS} backups exist already ({path.name}.orig ...); remove some, nothing was changed")


def _temporary(folder: Path, name: str) -> tuple[int, Path]:
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".repair.tmp", dir=folder)
    except OSError as exc:
        raise BagRepairError(f"cannot write in the bag folder {folder}: {exc.strerror or exc}; nothing was changed") from None
    return fd, Path(tmp)


def _write_error(folder: Path, exc: OSError) -> BagRepairError:
    what = "no space left on the device" if exc.errno in (errno.ENOSPC, errno.EDQUOT) else (exc.strerror or str(exc))
    return BagRepairError(f"cannot write the repaired bag in {folder}: {what}; nothing was changed (temporary files removed)")


def repair_bag(
    path: str | os.PathLike[str],
    *,
    keep_original: bool = True,
    force: bool = False,
    compression: str = "zstd",
) -> RepairResult:
    """Repair the bag at ``path`` (folder or ``.mcap`` file); see the module docstring."""
    bag_dir, mcap_path, notes = _locate(path)
    try:
        mm = open_mapped(mcap_path)
    except OSError as exc:
        raise BagRepairError(f"cannot read {mcap_path}: {exc.strerror or exc}") from None
    temporaries: list[Path] = []
    try:
        try:
            first = _salvage_pass(mm, mcap_path.name, None, compression)
        except BagReadError as exc:
            raise BagRepairError(f"{mcap_path}: {exc}; nothing was written") from None
        report = first.report
        was_complete = report.complete and first.orphans == 0
        rewrite = force or not was_complete
        state = first
        try:
            if rewrite:
                fd, tmp = _temporary(bag_dir, mcap_path.name)
                temporaries.append(tmp)
                with os.fdopen(fd, "wb") as out:
                    state = _salvage_pass(mm, mcap_path.name, out, compression)
                    out.flush()
                    os.fsync(out.fileno())
            text = state.meta.metadata_yaml()
            meta_path = bag_dir / METADATA_FILE
            try:
                old_text: bytes | None = meta_path.read_bytes() if meta_path.is_file() else None
            except OSError:
                old_text = None
            meta_tmp = None
            if old_text != text.encode("utf-8"):
                fd, meta_tmp = _temporary(bag_dir, METADATA_FILE)
                temporaries.append(meta_tmp)
                with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as handle:
                    handle.write(text)
                    handle.flush()
                    os.fsync(handle.fileno())
            backup = meta_backup = None
            if keep_original and meta_tmp is not None and old_text is not None and not meta_path.is_symlink():
                meta_backup = _link_backup(meta_path)
            if rewrite:
                if keep_original:
                    backup = _link_backup(mcap_path)
                os.replace(temporaries[0], mcap_path)
            if meta_tmp is not None:
                os.replace(meta_tmp, meta_path)
            temporaries.clear()
        except OSError as exc:
            raise _write_error(bag_dir, exc) from None
    finally:
        for tmp in temporaries:
            try:
                tmp.unlink()
            except OSError:
                pass
        close_mapped(mm)
    return RepairResult(
        mcap_path=mcap_path,
        was_complete=was_complete,
        rewritten=rewrite,
        problem=report.problem,
        messages=state.messages,
        chunks_read=report.chunks,
        backup_path=backup,
        metadata=state.meta,
        dropped=list(report.dropped),
        orphan_messages=state.orphans,
        metadata_backup_path=meta_backup,
        summary_message_count=report.summary_message_count,
        notes=notes,
    )

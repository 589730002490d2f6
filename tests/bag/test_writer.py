"""BagWriter: round trip, rosbag2 Jazzy conventions in the MCAP file and metadata.yaml, errors."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from bag_samples import PERIOD_NS, encode, message_stream
from mcap.reader import make_reader

from hybrid_sim.interface import topics as T
from hybrid_sim.bag import msgdefs
from hybrid_sim.bag.errors import BagWriteError, DiskFullError, UnknownTopicError
from hybrid_sim.bag.metadata import QosProfile, parse_qos_profiles, read_metadata_yaml
from hybrid_sim.bag.reader import iter_messages, read_bag_info
from hybrid_sim.bag.msgdefs import shipped_type_hash
from hybrid_sim.bag.writer import BagWriter


def _write(bag: Path, periods: int = 300, **kwargs) -> list[tuple[str, bytes, int, int]]:
    """Write the sample stream; return what was written as (topic, cdr bytes, log, publish)."""
    written = []
    with BagWriter(bag, **kwargs) as writer:
        for i, (topic, msg, stamp_ns) in enumerate(message_stream(periods)):
            data = encode(T.TOPIC_TYPES[topic], msg)
            log_ns = stamp_ns + 1000 + i  # receive time a little after the stamp
            publish_ns = None if topic == T.REGIME else stamp_ns  # a String has no stamp: publish time = log time
            writer.add_topic(topic)
            writer.write_serialized(topic, data, log_ns, publish_ns)
            written.append((topic, data, log_ns, log_ns if publish_ns is None else publish_ns))
    return written


def test_round_trip_count_order_payload_and_times(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    written = _write(bag)
    read = list(iter_messages(bag))
    assert len(read) == len(written) == 300 * 9 + 8  # 9 topics per period, regime every 40th
    assert [(m.topic, m.data, m.log_time_ns, m.publish_time_ns) for m in read] == written
    assert [m.type for m in read] == [T.TOPIC_TYPES[w[0]] for w in written]
    # decoded values survive: the 3rd period's joint velocities
    js = [m for m in read if m.topic == T.JOINT_STATES][3]
    assert list(js.message.name) == list(T.JOINT_NAMES)
    assert js.message.header.stamp.nanosec == 3 * PERIOD_NS


def test_mcap_follows_rosbag2_storage_mcap_conventions(tmp_path: Path) -> None:
    bag = tmp_path / "conv"
    _write(bag, periods=50)
    mcap_path = bag / "conv_0.mcap"
    assert sorted(p.name for p in bag.iterdir()) == ["conv_0.mcap", "metadata.yaml"]
    with open(mcap_path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = list(reader.iter_metadata())
    assert header.profile == "ros2"
    assert header.library.startswith("hybrid_sim ")
    assert {s.name for s in summary.schemas.values()} == set(T.TOPIC_TYPES.values())
    for schema in summary.schemas.values():
        assert schema.encoding == "ros2msg"
        assert schema.data.decode() == msgdefs.shipped_full_text(schema.name)
    assert {c.topic for c in summary.channels.values()} == set(T.TOPIC_TYPES) - {T.LEDGER, *T.RECORD_TOPICS}  # bag_samples' topics
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert channel.message_encoding == "cdr"
        assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        assert channel.metadata["topic_type_hash"] == shipped_type_hash(schema.name)
        qos = parse_qos_profiles(channel.metadata["offered_qos_profiles"])
        durability = "transient_local" if channel.topic == T.REGIME else "volatile"
        assert qos == [QosProfile(reliability="reliable", durability=durability)]
        assert channel.metadata["offered_qos_profiles"].startswith("- history: unknown\n  depth: 0\n")
    # chunked, compressed, indexed; statistics right
    assert summary.statistics.message_count == 50 * 9 + 2
    assert summary.statistics.chunk_count == len(summary.chunk_indexes) >= 1
    assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)
    assert all(ci.message_index_length > 0 for ci in summary.chunk_indexes)
    # a rosbag2 metadata record at the start (empty bag) and one before the summary (final)
    assert [m.name for m in metadata] == ["rosbag2", "rosbag2"]
    first, last = (yaml.safe_load(m.metadata["serialized_metadata"]) for m in metadata)
    assert first["message_count"] == 0 and first["topics_with_message_count"] == []
    assert last["message_count"] == 452 and last["version"] == 9
    assert last == yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def test_chunks_hold_at_most_chunk_duration_of_data(tmp_path: Path) -> None:
    bag = tmp_path / "chunks"
    _write(bag, periods=300, chunk_duration_s=0.25)
    with open(bag / "chunks_0.mcap", "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    spans = [c.message_end_time - c.message_start_time for c in chunks]
    assert len(chunks) >= 12  # 3 s of data / 0.25 s
    assert max(spans) < 250_000_000


def test_metadata_yaml_has_every_field_jazzy_writes(tmp_path: Path) -> None:
    bag = tmp_path / "meta"
    written = _write(bag, periods=20)
    text = (bag / "metadata.yaml").read_text()
    node = yaml.safe_load(text)["rosbag2_bagfile_information"]
    assert list(node) == ["version", "storage_identifier", "duration", "starting_time", "message_count",
                          "topics_with_message_count", "compression_format", "compression_mode",
                          "relative_file_paths", "files", "custom_data", "ros_distro"]
    start, end = written[0][2], max(w[2] for w in written)
    assert node["version"] == 9 and node["storage_identifier"] == "mcap"
    assert node["starting_time"] == {"nanoseconds_since_epoch": start}
    assert node["duration"] == {"nanoseconds": end - start}
    assert node["message_count"] == len(written)
    assert node["relative_file_paths"] == ["meta_0.mcap"]
    assert node["files"] == [{"path": "meta_0.mcap", "starting_time": {"nanoseconds_since_epoch": start},
                              "duration": {"nanoseconds": end - start}, "message_count": len(written)}]
    assert node["compression_format"] == "" and node["compression_mode"] == ""
    assert node["custom_data"] == {} and node["ros_distro"] == "jazzy"
    topics = {t["topic_metadata"]["name"]: t for t in node["topics_with_message_count"]}
    assert topics[T.JOINT_STATES]["message_count"] == 20
    assert topics[T.REGIME]["message_count"] == 1
    tm = topics[T.BATTERY]["topic_metadata"]
    assert list(tm) == ["name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash"]
    assert tm["type_description_hash"] == shipped_type_hash("sensor_msgs/msg/BatteryState")
    assert tm["offered_qos_profiles"][0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    # yaml-cpp's layout: sequences indented under their key
    assert "  topics_with_message_count:\n    - topic_metadata:\n        name: " in text


AWKWARD_STRINGS = {"yes": "yes", "number": "1e5", "separated": "1_0", "base60": "1:30", "null": "~", "empty": "",
                   "colon": "a: b", "dash": "- x", "quote": "it's \"q\"", "unicode": "2004–2009 Prius",
                   "lines": "a: 1\nb: [2]\n", "trailing space": "end \nx", "no newline at end": "a\nb"}


def test_custom_data_strings_read_back_unchanged_by_every_reader(tmp_path: Path) -> None:
    """Values that plain YAML would read as a bool, a number or null, and multi-line text: our reader,
    PyYAML's and rosbags' (ruamel, YAML 1.2) all get the same strings back."""
    from rosbags.rosbag2 import Reader
    from ruamel.yaml import YAML

    bag = tmp_path / "custom"
    written = _write(bag, periods=2, custom_data=AWKWARD_STRINGS)
    text = (bag / "metadata.yaml").read_text(encoding="utf-8")
    assert read_metadata_yaml(bag).custom_data == AWKWARD_STRINGS
    for load in (yaml.safe_load, YAML(typ="safe").load):
        assert load(text)["rosbag2_bagfile_information"]["custom_data"] == AWKWARD_STRINGS
    with Reader(bag) as reader:
        assert reader.message_count == len(written) and reader.storage.metadata.custom == AWKWARD_STRINGS


def test_lz4_and_uncompressed_bags_read_back(tmp_path: Path) -> None:
    for compression in ("lz4", "none"):
        bag = tmp_path / compression
        written = _write(bag, periods=30, compression=compression)
        assert [m.data for m in iter_messages(bag)] == [w[1] for w in written]
        with open(bag / f"{compression}_0.mcap", "rb") as f:
            chunks = make_reader(f).get_summary().chunk_indexes
        assert {c.compression for c in chunks} == {"lz4" if compression == "lz4" else ""}


@pytest.mark.parametrize(("compression", "level"), [("zstd", 3), ("zstd_fast", -5)])
def test_zstd_chunks_are_zstandards_frames_at_the_level_of_the_compression(tmp_path: Path, compression: str,
                                                                           level: int) -> None:
    """zstd: zstandard's default level 3; zstd_fast: rosbag2's preset, mcap's Fastest (-5)."""
    import zstandard
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    bag = tmp_path / compression
    written = _write(bag, periods=60, compression=compression)
    assert [m.data for m in iter_messages(bag)] == [w[1] for w in written]
    with open(bag / f"{compression}_0.mcap", "rb") as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    assert len(chunks) >= 2 and {c.compression for c in chunks} == {"zstd"}
    for chunk in chunks:
        data = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        assert zstandard.ZstdCompressor(level=level).compress(data) == chunk.data


def test_foreign_topic_needs_a_type_and_bad_arguments_are_refused(tmp_path: Path) -> None:
    with pytest.raises(BagWriteError, match="chunk_duration_s must be in"):
        BagWriter(tmp_path / "a", chunk_duration_s=2.0)
    with pytest.raises(BagWriteError, match="compression must be one of"):
        BagWriter(tmp_path / "b", compression="gzip")
    (tmp_path / "exists").mkdir()
    with pytest.raises(BagWriteError, match="already exists"):
        BagWriter(tmp_path / "exists")
    string_x = encode("std_msgs/msg/String", {"data": "x"})
    with BagWriter(tmp_path / "c") as writer:
        with pytest.raises(UnknownTopicError, match="'/other' is not in"):
            writer.add_topic("/other")
        with pytest.raises(UnknownTopicError, match="'/other' was not added"):
            writer.write_serialized("/other", string_x, 1)
        writer.add_topic("/other", "std_msgs/msg/String")
        writer.write_serialized("/other", string_x, 2)
        with pytest.raises(BagWriteError, match="already added with type"):
            writer.add_topic("/other", "sensor_msgs/msg/JointState")
        with pytest.raises(BagWriteError, match="log_time_ns must be >= 0"):
            writer.write_serialized("/other", string_x, -1)
    assert read_bag_info(tmp_path / "c").message_counts == {"/other": 1}
    with pytest.raises(BagWriteError, match="already closed"):
        writer.write_serialized("/other", string_x, 3)


def test_disk_full_keeps_what_was_written_and_stops_writing(tmp_path: Path, monkeypatch) -> None:
    """ENOSPC after ~1.5 chunks: the writer raises DiskFullError once, truncates the partial record,
    refuses further messages; the file reads (truncated) up to the last complete chunk, repair
    completes it."""
    import os as os_module

    from disk_full import LimitedDisk

    from hybrid_sim.bag.repair import repair_bag

    disk = LimitedDisk(monkeypatch)
    bag = tmp_path / "full"
    writer = BagWriter(bag, chunk_duration_s=0.1)
    accepted = 0
    error = None
    for topic, msg, stamp_ns in message_stream(100):
        if accepted == 200 and disk.left is None:
            disk.left = 3000  # about one more chunk fits
        try:
            writer.add_topic(topic)
            writer.write_serialized(topic, encode(T.TOPIC_TYPES[topic], msg), stamp_ns, stamp_ns)
            accepted += 1
        except DiskFullError as exc:
            error = exc
            break
    assert error is not None and "disk full writing" in str(error) and "full_0.mcap" in str(error)
    with pytest.raises(DiskFullError):
        writer.write_serialized(T.CLOCK, encode(T.TOPIC_TYPES[T.CLOCK], {"clock": {"sec": 9, "nanosec": 0}}), 9)
    assert writer.dropped_messages == 1
    with pytest.raises(DiskFullError):
        writer.close()
    disk.restore()
    assert os_module.path.getsize(bag / "full_0.mcap") == writer._sink.good_offset
    kept = list(iter_messages(bag, allow_truncated=True))
    assert 200 <= len(kept) <= accepted
    result = repair_bag(bag)
    assert result.messages == len(kept)
    assert [m.data for m in iter_messages(bag)] == [m.data for m in kept]


def test_version_8_qos_enum_numbers_parse_as_the_v9_names() -> None:
    """rosbag2 metadata version 8 wrote the rmw enum values; they read as the names v9 writes."""
    (profile,) = parse_qos_profiles("- history: 1\n  depth: 5\n  reliability: 2\n  durability: 1\n  liveliness: 3\n")
    assert (profile.history, profile.depth, profile.reliability, profile.durability, profile.liveliness) == (
        "keep_last", 5, "best_effort", "transient_local", "manual_by_topic")


def test_without_the_wall_clock_rule_the_chunks_follow_log_time_alone(tmp_path: Path, monkeypatch) -> None:
    """A headless run's bag (``wall_clock_chunks=False``) has the same bytes however slowly it was
    written; the default writer closes a chunk open 0.5 s on the wall clock (the live recorder's
    crash-safety), so on a clock that jumps 1 s a call it writes a chunk per message."""
    import itertools

    from hybrid_sim.bag import writer as writer_module

    def chunk_count(bag: Path) -> int:
        with open(bag / f"{bag.name}_0.mcap", "rb") as f:
            return len(make_reader(f).get_summary().chunk_indexes)

    _write(tmp_path / "fast" / "bag", periods=60, wall_clock_chunks=False)  # the same name: it is in the file
    ticks = itertools.count()
    monkeypatch.setattr(writer_module.time, "monotonic", lambda: float(next(ticks)))
    _write(tmp_path / "slow" / "bag", periods=60, wall_clock_chunks=False)
    written = _write(tmp_path / "slow_wall_rule" / "bag", periods=60)
    assert (tmp_path / "fast" / "bag" / "bag_0.mcap").read_bytes() == (tmp_path / "slow" / "bag" / "bag_0.mcap").read_bytes()
    assert chunk_count(tmp_path / "fast" / "bag") == 2  # 0.6 s of log time in chunks of 0.5 s
    assert chunk_count(tmp_path / "slow_wall_rule" / "bag") == len(written)

"""BagWriter's MCAP file (hybrid_sim.bag.mcap_file, on mcap's public records) is byte for byte the
file mcap's own ``Writer`` writes with the same calls, in every situation that touches chunks:
size-based and time-based chunk ends, explicit flushes, a topic added in the middle of a chunk,
log times going backwards, several channels, every compression."""

from __future__ import annotations

from pathlib import Path

import pytest
from bag_samples import encode, message_stream
from mcap.writer import CompressionType, IndexType, Writer

from hybrid_sim.interface import topics as T
from hybrid_sim.bag import writer as writer_mod
from hybrid_sim.bag.errors import BagWriteError, UnknownTopicError
from hybrid_sim.bag.reader import iter_messages
from hybrid_sim.bag.writer import BagWriter

LATE = "/late/topic"


def _mcap_writer(stream, *, chunk_size: int, compression: str) -> Writer:
    """mcap's Writer with the options of rosbag2's files, in McapFile's place."""
    kind = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
    return Writer(stream, chunk_size=chunk_size, compression=kind, index_types=IndexType.ALL, repeat_channels=True,
                  repeat_schemas=True, use_chunking=True, use_statistics=True, use_summary_offsets=True,
                  enable_crcs=True)


class _FrozenClock:
    """time.monotonic for the writer: constant, so wall-clock chunk ends cannot differ between
    the two runs; log-time chunk ends (chunk_duration_s) still happen."""

    @staticmethod
    def monotonic() -> float:
        return 1000.0


def _write_scenario(bag: Path, *, compression: str, chunk_size_bytes: int) -> int:
    count = 0
    with BagWriter(bag, compression=compression, chunk_size_bytes=chunk_size_bytes, chunk_duration_s=0.25) as w:
        for i, (topic, msg, stamp_ns) in enumerate(message_stream(120)):
            data = encode(T.TOPIC_TYPES[topic], msg)
            # log times mostly increasing, every 7th a little in the past (reordered delivery)
            log_ns = 10_000_000 + stamp_ns + 1000 + i - (3_000_000 if i % 7 == 0 else 0)
            w.add_topic(topic)  # nothing for a topic already added
            if i % 3 == 0:
                w.write_batch([(topic, data, log_ns, stamp_ns)])
            else:
                w.write_serialized(topic, data, log_ns, stamp_ns if i % 2 else None)
            count += 1
            if i == 333:
                # a topic discovered late: its channel record lands in the middle of a chunk
                w.add_topic(LATE, "std_msgs/msg/String")
            if i > 333 and i % 5 == 0:
                w.write_serialized(LATE, encode("std_msgs/msg/String", {"data": f"late {i}"}), log_ns)
                count += 1
            if i == 500:
                w.flush()
    return count


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
@pytest.mark.parametrize("chunk_size_bytes", [2048, 768 * 1024])
def test_mcap_file_writes_the_bytes_of_mcaps_writer(tmp_path: Path, monkeypatch, compression: str,
                                                    chunk_size_bytes: int) -> None:
    monkeypatch.setattr(writer_mod, "time", _FrozenClock)
    files = {}
    for fast in (True, False):
        if not fast:
            monkeypatch.setattr(writer_mod, "McapFile", _mcap_writer)
        bag = tmp_path / ("fast" if fast else "slow") / "b"
        n = _write_scenario(bag, compression=compression, chunk_size_bytes=chunk_size_bytes)
        files[fast] = ((bag / "b_0.mcap").read_bytes(), (bag / "metadata.yaml").read_text())
        assert len(list(iter_messages(bag))) == n
    assert files[True][1] == files[False][1]
    assert files[True][0] == files[False][0]
    if chunk_size_bytes == 2048:  # the scenario really ended chunks by size (many chunks)
        from mcap.reader import make_reader

        with open(tmp_path / "fast" / "b" / "b_0.mcap", "rb") as f:
            assert len(make_reader(f).get_summary().chunk_indexes) > 50


def test_write_serialized_checks_its_input(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "b") as w:
        with pytest.raises(UnknownTopicError, match="was not added"):
            w.write_serialized(T.JOINT_STATES, b"\x00\x01\x00\x00" + bytes(8), 5)
        w.add_topic(T.JOINT_STATES)
        with pytest.raises(BagWriteError, match="shorter than a CDR header"):
            w.write_serialized(T.JOINT_STATES, b"\x00\x01", 5)
        with pytest.raises(BagWriteError, match="log_time_ns must be >= 0"):
            w.write_serialized(T.JOINT_STATES, b"\x00\x01\x00\x00", -1)
        with pytest.raises(BagWriteError, match="publish_time_ns must be in"):
            w.write_serialized(T.JOINT_STATES, b"\x00\x01\x00\x00", 5, -3)
        w.write_serialized(T.JOINT_STATES, b"\x00\x01\x00\x00", 5, None)
        assert w.metadata.message_count == 1  # the rejected ones were not counted, the writer still works
    (m,) = list(iter_messages(tmp_path / "b", decode=False))
    assert (m.log_time_ns, m.publish_time_ns) == (5, 5)


def test_write_batch_checks_each_message_and_keeps_the_ones_before_a_refused_one(tmp_path: Path) -> None:
    header = b"\x00\x01\x00\x00"
    with BagWriter(tmp_path / "b") as w:
        w.add_topic(T.JOINT_STATES)
        for bad, match in (((T.ODOMETRY, header, 5, None), "was not added"), ((T.JOINT_STATES, b"\x00", 5, None),
                           "shorter than a CDR header"), ((T.JOINT_STATES, header, -1, None), "log_time_ns must be >= 0"),
                           ((T.JOINT_STATES, header, 5, -3), "publish_time_ns must be in")):
            with pytest.raises(BagWriteError, match=match):
                w.write_batch([(T.JOINT_STATES, header + bytes(4), 7, 6), bad, (T.JOINT_STATES, header, 8, None)])
        assert w.metadata.message_count == 4  # the first message of each batch; the writer still works
        w.write_batch([(T.JOINT_STATES, header, 9, None), (T.JOINT_STATES, header, 10, 3)])
        w.write_batch([])
    got = [(m.log_time_ns, m.publish_time_ns, m.data) for m in iter_messages(tmp_path / "b", decode=False)]
    assert got == [(7, 6, header + bytes(4))] * 4 + [(9, 9, header), (10, 3, header)]

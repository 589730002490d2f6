"""BagWriter.write_messages (many messages at once, as arrays: a headless run's bag) writes the bytes
of one write_serialized call per message: the MCAP file and metadata.yaml, with chunks ended by
size and by log time, per-message writes before and after a bulk call in the same open chunk,
several bulk calls; messages it cannot take in bulk go through write_batch (the same errors)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from hybrid_sim.bag import writer as writer_mod
from hybrid_sim.bag.errors import UnknownTopicError
from hybrid_sim.bag.reader import iter_messages
from hybrid_sim.bag.writer import BagWriter, MessageArrays
from hybrid_sim.interface import topics as T

TOPICS = (T.CLOCK, T.JOINT_STATES, T.DIAGNOSTICS, T.TORQUE_CMD)
PERIOD_NS = 10_000_000


class _FrozenClock:
    """time.monotonic for the writer: constant, so that no chunk ends by wall time in either bag."""

    @staticmethod
    def monotonic() -> float:
        return 1000.0


def _payload(k: int, size: int) -> bytes:
    """A CDR-shaped payload (encapsulation header, then bytes that vary with ``k``)."""
    return b"\x00\x01\x00\x00" + bytes((k * 7 + j) % 251 for j in range(size - 4))


def _blocks(first: int, periods: int) -> list[tuple[str, np.ndarray, object]]:
    """Periods ``first..first + periods - 1``: a fixed-size clock and joint state every period, a
    variable-size diagnostics message every 7th, a command in the even ones."""
    every = np.arange(first, first + periods)
    rows = {topic: np.array([np.frombuffer(_payload(k, size), dtype=np.uint8) for k in every])
            for topic, size in ((T.CLOCK, 12), (T.JOINT_STATES, 220), (T.TORQUE_CMD, 132))}
    sparse = every[every % 7 == 0]
    even = every[every % 2 == 0]
    return [(T.CLOCK, every - first, rows[T.CLOCK]), (T.JOINT_STATES, every - first, rows[T.JOINT_STATES]),
            (T.DIAGNOSTICS, sparse - first, [_payload(k, 40 + 4 * (k % 50)) for k in sparse.tolist()]),
            (T.TORQUE_CMD, even - first, rows[T.TORQUE_CMD][(even - first)])]


def _arrays(first: int, periods: int) -> MessageArrays:
    return MessageArrays.interleave(np.arange(first, first + periods) * PERIOD_NS, _blocks(first, periods))


def _bag_bytes(bag: Path) -> tuple[bytes, str]:
    return (bag / "b_0.mcap").read_bytes(), (bag / "metadata.yaml").read_text()


@pytest.mark.parametrize("chunk_size_bytes", [3000, 768 * 1024])
def test_bulk_writes_are_the_bytes_of_one_write_serialized_per_message(tmp_path: Path, monkeypatch,
                                                                       chunk_size_bytes: int) -> None:
    monkeypatch.setattr(writer_mod, "time", _FrozenClock)
    parts = [_arrays(0, 40), _arrays(40, 25), _arrays(65, 300)]
    loose = [(T.CLOCK, _payload(1000, 12), 39 * PERIOD_NS + 5, 7), (T.JOINT_STATES, _payload(1001, 220), 64 * PERIOD_NS, 64)]
    bags = {}
    for bulk in (True, False):
        bag = tmp_path / ("bulk" if bulk else "single") / "b"
        w = BagWriter(bag, chunk_size_bytes=chunk_size_bytes, chunk_duration_s=0.25)
        for topic in TOPICS:
            w.add_topic(topic)
        for k, part in enumerate(parts):
            if bulk:
                w.write_messages(part)
            else:
                for topic, data, log_ns, publish_ns in part:
                    w.write_serialized(topic, data, log_ns, publish_ns)
            if k < len(loose):  # a message of the recorder's call in the open chunk, between bulk calls
                w.write_serialized(*loose[k])
        w.close()
        bags[bulk] = _bag_bytes(bag)
    assert bags[True][1] == bags[False][1]
    assert bags[True][0] == bags[False][0]
    got = [(m.topic, m.log_time_ns, m.data) for m in iter_messages(tmp_path / "bulk" / "b", decode=False)]
    assert len(got) == sum(len(part) for part in parts) + len(loose)
    assert got[:len(parts[0])] == [(topic, log_ns, data) for topic, data, log_ns, _ in parts[0]]
    with open(tmp_path / "bulk" / "b" / "b_0.mcap", "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    # 3.65 s of log time in chunks of 0.25 s; ~140 kB in chunks of 3000 bytes end them first
    assert len(chunks) > (40 if chunk_size_bytes == 3000 else 14)


@pytest.mark.parametrize("chunk_size_bytes", [3000, 768 * 1024])
def test_bulk_writes_that_say_the_next_log_time_are_the_bytes_of_one_write_serialized_per_message(
        tmp_path: Path, monkeypatch, chunk_size_bytes: int) -> None:
    """``next_log_time_ns`` closes a last chunk that is full by then at once (the blocks of periods
    75-99, 100-124 and 400-424 fill a chunk of 0.25 s, the others end inside one): the file grows by
    that chunk at once; a message of the recorder's call at that time comes after it, as per message."""
    monkeypatch.setattr(writer_mod, "time", _FrozenClock)
    spans = [(0, 40), (40, 25), (65, 35), (100, 25), (125, 300)]
    loose = {1: (T.CLOCK, _payload(1000, 12), 65 * PERIOD_NS, 7)}  # after part 1, at its next log time
    bags, sizes = {}, {}
    for mode in ("told", "bulk", "single"):
        bag = tmp_path / mode / "b"
        w = BagWriter(bag, chunk_size_bytes=chunk_size_bytes, chunk_duration_s=0.25)
        for topic in TOPICS:
            w.add_topic(topic)
        sizes[mode] = []
        for k, (first, periods) in enumerate(spans):
            part = MessageArrays.interleave(np.arange(first, first + periods) * PERIOD_NS, _blocks(first, periods),
                                            next_log_time_ns=(first + periods) * PERIOD_NS if mode == "told" else None)
            if mode == "single":
                for topic, data, log_ns, publish_ns in part:
                    w.write_serialized(topic, data, log_ns, publish_ns)
            else:
                w.write_messages(part)
            sizes[mode].append((bag / "b_0.mcap").stat().st_size)
            if k in loose:
                w.write_serialized(*loose[k])
        w.close()
        bags[mode] = _bag_bytes(bag)
    assert bags["told"] == bags["bulk"] == bags["single"]
    if chunk_size_bytes > 3000:  # (chunks of 3000 bytes end on size first)
        assert [a > b for a, b in zip(sizes["told"], sizes["bulk"])] == [False, False, True, True, True]


def test_interleave_orders_a_periods_messages_as_its_blocks() -> None:
    arrays = _arrays(0, 15)
    got = [(topic, log_ns, data) for topic, data, log_ns, _ in arrays]
    expected = []
    for k in range(15):
        for topic, periods, data in _blocks(0, 15):
            hits = np.flatnonzero(periods == k)
            if hits.size:
                row = data[hits[0]]
                expected.append((topic, k * PERIOD_NS, row.tobytes() if isinstance(row, np.ndarray) else row))
    assert got == expected
    assert list(arrays.publish_time_ns) == list(arrays.log_time_ns)
    with pytest.raises(ValueError, match="not increasing"):
        MessageArrays.interleave(np.arange(3), [(T.CLOCK, np.array([1, 0]), [b"abcd", b"efgh"])])


def test_what_cannot_be_written_in_bulk_goes_through_write_batch(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(writer_mod, "time", _FrozenClock)
    backwards = _arrays(0, 30)
    backwards = MessageArrays(backwards.topics, backwards.topic_index, backwards.pools, backwards.pool_index,
                              backwards.starts, backwards.lengths, backwards.log_time_ns[::-1].copy(),
                              backwards.publish_time_ns)
    bags = {}
    for bulk in (True, False):
        bag = tmp_path / ("bulk" if bulk else "single") / "b"
        with BagWriter(bag, chunk_size_bytes=3000, chunk_duration_s=0.05) as w:
            for topic in TOPICS:
                w.add_topic(topic)
            if bulk:
                w.write_messages(backwards)
            else:
                w.write_batch(list(backwards))
        bags[bulk] = _bag_bytes(bag)
    assert bags[True] == bags[False]
    with BagWriter(tmp_path / "unknown", chunk_size_bytes=3000) as w:
        w.add_topic(T.CLOCK)
        with pytest.raises(UnknownTopicError, match="was not added"):
            w.write_messages(_arrays(0, 5))
        assert w.metadata.message_count == 1  # the clock of period 0, before the first joint state, as write_batch

"""A headless bag (BagSink: one ``BagWriter.write_batch`` call per control period, or, given to
``run_headless`` itself, the compiled loop's recorded periods encoded and written in bulk) is byte
for byte the bag of one ``write_serialized`` call per message, the recorder's call: the MCAP file
and metadata.yaml, on a short window of UDDS whose chunks end by log time (1 s) many times."""

from __future__ import annotations

from pathlib import Path

import pytest

from hybrid_sim.bag import writer as writer_mod
from hybrid_sim.bag.reader import iter_messages
from hybrid_sim.cycles import load_cycle
from hybrid_sim.interface import topics
from hybrid_sim.sim.headless import HEADLESS_COMPRESSION, RECORDED_TOPICS, BagSink, run_headless

pytestmark = pytest.mark.filterwarnings("ignore::hybrid_sim.model.params.ParameterWarning")


class _FrozenClock:
    """time.monotonic for the writer: constant, so wall-clock chunk ends cannot differ between
    the two bags; log-time chunk ends still happen."""

    @staticmethod
    def monotonic() -> float:
        return 1000.0


def _assert_is_the_bag_of_one_write_serialized_per_message(written: Path, messages, single_dir: Path,
                                                           custom_data=None) -> None:
    """``written``/b is byte for byte (MCAP file and metadata.yaml) the bag that one
    ``write_serialized`` per message of ``messages`` gives (written to ``single_dir``/b), and
    reads back as those messages."""
    single = writer_mod.BagWriter(single_dir / "b", custom_data=custom_data, compression=HEADLESS_COMPRESSION,
                                  chunk_duration_s=writer_mod.MAX_CHUNK_DURATION_S)
    for topic in RECORDED_TOPICS:
        single.add_topic(topic)
    for topic, stamp_ns, data in messages:
        single.write_serialized(topic, data, stamp_ns, stamp_ns)
    single.close()
    files = [((d / "b" / "b_0.mcap").read_bytes(), (d / "b" / "metadata.yaml").read_text()) for d in (written, single_dir)]
    assert files[0][1] == files[1][1]
    assert files[0][0] == files[1][0]
    read = [(m.topic, m.log_time_ns, m.data) for m in iter_messages(written / "b", decode=False)]
    assert read == [(topic, stamp_ns, data) for topic, stamp_ns, data in messages]


def test_a_headless_bag_is_the_bag_of_one_write_serialized_per_message(tmp_path: Path, monkeypatch) -> None:
    messages: list[tuple[str, int, bytes]] = []
    run_headless("prius_gen4", load_cycle("udds").window(0.0, 12.0), sink=lambda *m: messages.append(m))
    assert len(messages) > 10_000 and len({stamp for _, stamp, _ in messages}) > 1000
    monkeypatch.setattr(writer_mod, "time", _FrozenClock)
    from hybrid_sim.model import load_params

    batched = BagSink(tmp_path / "batched" / "b", load_params("prius_gen4"))
    for message in messages:
        batched.write(*message)
    batched.close()
    from hybrid_sim.bag.record import CONTROLLER_KEY, VEHICLE_KEY, VEHICLE_YAML_KEY

    custom = batched.w.metadata.custom_data  # the run's record (docs/bags.md)
    assert set(custom) == {VEHICLE_KEY, VEHICLE_YAML_KEY, CONTROLLER_KEY}
    _assert_is_the_bag_of_one_write_serialized_per_message(tmp_path / "batched", messages, tmp_path / "single",
                                                           custom_data=custom)
    from mcap.reader import make_reader

    with open(tmp_path / "batched" / "b" / "b_0.mcap", "rb") as f:
        assert len(make_reader(f).get_summary().chunk_indexes) >= 12  # 12 s in chunks of 1 s


@pytest.mark.parametrize("vehicle, dt_s, block_periods", [("prius_gen4", 0.001, None), ("prius_gen2", 0.01, 333)])
def test_a_bag_written_in_bulk_is_the_bag_of_one_write_serialized_per_message(tmp_path: Path, monkeypatch, vehicle,
                                                                              dt_s, block_periods) -> None:
    """``run_headless(sink=BagSink(...))``: the encoder's rows and BagWriter.write_messages, a block
    of periods per call (333: blocks that end between two /diagnostics and between regime
    changes); against the messages a plain sink gets (checked against the Python loop's
    per-message encodes by tests/sim/test_compiled.py), each written by write_serialized."""
    from hybrid_sim.model import load_params
    from hybrid_sim.sim import headless

    monkeypatch.setattr(writer_mod, "time", _FrozenClock)
    if block_periods is not None:
        monkeypatch.setattr(headless, "BAG_BLOCK_PERIODS", block_periods)
    params = load_params(vehicle)
    window = load_cycle("udds").window(0.0, 15.0)
    messages: list[tuple[str, int, bytes]] = []
    run_headless(params, window, dt_s=dt_s, sink=lambda *m: messages.append(m))
    bulk_sink = BagSink(tmp_path / "bulk" / "b", params)
    write = BagSink.write

    def per_message(self, topic, stamp_ns, data):
        if topic not in topics.RECORD_TOPICS:  # the run's record (two messages) comes first, on its own
            raise AssertionError("a message given to the BagSink one by one, not in bulk")
        write(self, topic, stamp_ns, data)

    monkeypatch.setattr(BagSink, "write", per_message)
    monkeypatch.setattr(BagSink, "__call__", per_message)
    run_headless(params, window, dt_s=dt_s, sink=bulk_sink)
    bulk_sink.close()
    _assert_is_the_bag_of_one_write_serialized_per_message(tmp_path / "bulk", messages, tmp_path / "single",
                                                           custom_data=bulk_sink.w.metadata.custom_data)
    assert {topic for topic, _, _ in messages} == set(RECORDED_TOPICS)


def _bag_files(bag: Path) -> tuple[bytes, str]:
    return (bag / "b_0.mcap").read_bytes(), (bag / "metadata.yaml").read_text()


def test_a_run_the_compiled_gate_refuses_gives_the_sink_each_message_once(tmp_path: Path, monkeypatch) -> None:
    """The compiled loop stops on a command its gate refuses (``run_periods`` returns -2 - k) after
    the bag's thread wrote the blocks of the periods recorded until then; run_headless then runs the
    Python loop from the start (the same floats), which gives the sink the messages after those
    blocks: the bag of a run without the refusal, byte for byte."""
    from hybrid_sim.model import load_params
    from hybrid_sim.sim import compiled, headless

    monkeypatch.setattr(writer_mod, "time", _FrozenClock)
    monkeypatch.setattr(headless, "BAG_BLOCK_PERIODS", 700)
    params = load_params("prius_gen2")
    window = load_cycle("udds").window(0.0, 45.0)
    whole = BagSink(tmp_path / "whole" / "b", params)
    run_headless(params, window, dt_s=0.01, sink=whole)
    whole.close()
    run_periods = compiled.run_periods
    starts: list[int] = []

    def refused_in_the_fourth_chunk(k0, k1, *args):
        starts.append(k0)
        k = run_periods(k0, k1, *args)
        return -2 - (k0 + 10) if len(starts) == 4 else k

    bulk_periods: list[int] = []
    write_messages = BagSink.write_messages

    def counted(self, messages):
        bulk_periods.append(len(set(messages.log_time_ns.tolist())))
        write_messages(self, messages)

    monkeypatch.setattr(compiled, "run_periods", refused_in_the_fourth_chunk)
    monkeypatch.setattr(BagSink, "write_messages", counted)
    refused = BagSink(tmp_path / "refused" / "b", params)
    result = run_headless(params, window, dt_s=0.01, sink=refused)
    refused.close()
    assert starts == [0, 1000, 2000, 3000]  # the fourth chunk refused; the Python loop ran the rest
    assert bulk_periods == [700, 700, 700, 700]  # the whole blocks of the 3000 periods recorded
    assert result.summary["loop"]["steps"] == len(result.command_stamps_ns) - 1 > 3000
    assert _bag_files(tmp_path / "refused" / "b") == _bag_files(tmp_path / "whole" / "b")


def test_a_full_disk_on_the_bag_thread_is_the_callers_error(tmp_path: Path, monkeypatch) -> None:
    """ENOSPC while the bag's thread writes a block: run_headless raises the writer's DiskFullError,
    leaves no thread running, and the bag keeps the chunks written before, a prefix of the run's
    messages (the writer's own disk-full handling, tests/bag/test_writer.py)."""
    import threading

    from disk_full import LimitedDisk

    from hybrid_sim.bag.errors import DiskFullError
    from hybrid_sim.model import load_params

    params = load_params("prius_gen2")
    window = load_cycle("udds").window(0.0, 60.0)
    messages: list[tuple[str, int, bytes]] = []
    run_headless(params, window, dt_s=0.01, sink=lambda *m: messages.append(m))
    disk = LimitedDisk(monkeypatch, left=200_000)
    sink = BagSink(tmp_path / "full" / "b", params)
    with pytest.raises(DiskFullError, match="disk full writing"):
        run_headless(params, window, dt_s=0.01, sink=sink)
    assert not [t for t in threading.enumerate() if t.name == "hybrid_sim bag"]
    with pytest.raises(DiskFullError):
        sink.close()
    disk.restore()
    kept = [(m.topic, m.log_time_ns, m.data) for m in iter_messages(tmp_path / "full" / "b", decode=False,
                                                                      allow_truncated=True)]
    assert 1000 < len(kept) < len(messages)
    assert kept == [(topic, stamp_ns, data) for topic, stamp_ns, data in messages[:len(kept)]]


def _blocks_thread(encode_waits_from: int, write_fails_at: tuple[int, str] | None = None,
                   encode_fails_at: int | None = None):
    """A ``headless._BagThread`` over 5 blocks of ``BAG_BLOCK_PERIODS`` whose encode of each block
    from ``encode_waits_from`` on waits until :meth:`finish` has taken the writes over; returns
    (the thread, the (block, thread name) of each write) once the thread wrote the blocks before."""
    import threading
    import time

    from hybrid_sim.sim import headless

    written: list[tuple[tuple[int, int], str]] = []
    bag: headless._BagThread | None = None

    def encode(blocks):
        for block in blocks:
            if block[0] // headless.BAG_BLOCK_PERIODS >= encode_waits_from:
                deadline = time.monotonic() + 60.0
                while bag is not None and bag._handover is None and time.monotonic() < deadline:
                    time.sleep(0.001)
            if block[0] // headless.BAG_BLOCK_PERIODS == encode_fails_at:
                raise ValueError("the encode failed")
            yield block

    def write(block):
        name = threading.current_thread().name
        if write_fails_at == (block[0] // headless.BAG_BLOCK_PERIODS, name):
            raise OSError("the write failed")
        written.append((block, name))

    bag = headless._BagThread(encode, write)
    bag.recorded(5 * headless.BAG_BLOCK_PERIODS, final=True)
    deadline = time.monotonic() + 60.0
    while len(written) < encode_waits_from and time.monotonic() < deadline:  # the thread's own writes first
        time.sleep(0.001)
    return bag, written


def test_the_bag_thread_hands_its_writes_to_finish_in_the_blocks_order() -> None:
    import threading

    from hybrid_sim.sim.headless import BAG_BLOCK_PERIODS

    bag, written = _blocks_thread(encode_waits_from=2)
    assert bag.finish() == 5 * BAG_BLOCK_PERIODS
    assert [block for block, _ in written] == [(k * BAG_BLOCK_PERIODS, (k + 1) * BAG_BLOCK_PERIODS) for k in range(5)]
    assert [name for _, name in written[2:]] == [threading.current_thread().name] * 3  # after the hand-over
    assert written[0][1] == "hybrid_sim bag"
    assert not [t for t in threading.enumerate() if t.name == "hybrid_sim bag"]


def test_a_failed_write_after_the_hand_over_is_finishs_error_and_writes_nothing_after() -> None:
    import threading

    bag, written = _blocks_thread(encode_waits_from=2, write_fails_at=(3, threading.current_thread().name))
    with pytest.raises(OSError, match="the write failed"):
        bag.finish()
    assert [block[0] for block, _ in written] == [0, 2000, 4000]
    assert not [t for t in threading.enumerate() if t.name == "hybrid_sim bag"]


def test_an_encode_error_after_the_hand_over_is_raised_once_the_blocks_before_it_are_written() -> None:
    import threading

    bag, written = _blocks_thread(encode_waits_from=2, encode_fails_at=4)
    with pytest.raises(ValueError, match="the encode failed"):
        bag.finish()
    assert [block[0] for block, _ in written] == [0, 2000, 4000, 6000]
    assert not [t for t in threading.enumerate() if t.name == "hybrid_sim bag"]

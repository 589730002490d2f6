"""Truncated files (as after SIGKILL) read up to the last complete chunk; repair restores a full
summary and metadata.yaml; a writer process killed with SIGKILL leaves such a file."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from bag_samples import message_stream, write_sample_bag
from mcap.reader import make_reader

from hybrid_sim.bag.errors import BagReadError
from hybrid_sim.bag.metadata import read_metadata_yaml
from hybrid_sim.bag.reader import iter_messages, read_bag_info
from hybrid_sim.bag.repair import repair_bag

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def complete_bag(tmp_path_factory) -> Path:
    return write_sample_bag(tmp_path_factory.mktemp("src") / "whole", 200, chunk_duration_s=0.2)


def _chunk_ends(mcap_path: Path) -> list[tuple[int, int]]:
    """(start offset, end offset of each chunk record, messages up to and including that chunk)."""
    import io

    from mcap.records import Chunk, Message
    from mcap.stream_reader import StreamReader, breakup_chunk

    with open(mcap_path, "rb") as f:
        summary = make_reader(f).get_summary()
        data = f.seek(0) or f.read()
    out, total = [], 0
    for ci in summary.chunk_indexes:
        raw = data[ci.chunk_start_offset: ci.chunk_start_offset + ci.chunk_length]
        chunk = next(iter(StreamReader(io.BytesIO(raw), skip_magic=True, emit_chunks=True).records))
        assert isinstance(chunk, Chunk)
        total += sum(isinstance(r, Message) for r in breakup_chunk(chunk))
        out.append((ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length, total))
    return out


def _cut_copy(src_bag: Path, dst_bag: Path, size: int) -> Path:
    dst_bag.mkdir(parents=True)
    src = next(src_bag.glob("*.mcap"))
    (dst_bag / f"{dst_bag.name}_0.mcap").write_bytes(src.read_bytes()[:size])
    return dst_bag


def test_truncated_files_read_up_to_the_last_complete_chunk_and_repair(complete_bag: Path, tmp_path: Path) -> None:
    original = list(iter_messages(complete_bag))
    mcap_path = next(complete_bag.glob("*.mcap"))
    ends = _chunk_ends(mcap_path)
    assert len(ends) >= 8
    for n in range(1, len(ends)):
        start, end, count = ends[n]
        before = ends[n - 1][2]
        # inside the chunk record: that chunk is lost; once the record is complete it is kept
        # (even if its message indexes after it are cut)
        for size, expected in ((start, before), (start + 20, before), ((start + end) // 2, before),
                               (end - 1, before), (end, count), (end + 5, count)):
            bag = _cut_copy(complete_bag, tmp_path / f"cut_{size}", size)
            with pytest.raises(BagReadError, match=r"is incomplete: .* offset"):
                list(iter_messages(bag))
            kept = list(iter_messages(bag, allow_truncated=True))
            assert [m.data for m in kept] == [m.data for m in original[:expected]], size
            assert [(m.log_time_ns, m.publish_time_ns) for m in kept] == [
                (m.log_time_ns, m.publish_time_ns) for m in original[:expected]]
            result = repair_bag(bag)
            assert not result.was_complete and result.rewritten and result.messages == expected
            assert result.backup_path is not None and result.backup_path.stat().st_size == size
            # full summary: statistics, chunk indexes, schemas/channels repeated, metadata index
            with open(bag / f"{bag.name}_0.mcap", "rb") as f:
                reader = make_reader(f)
                summary = reader.get_summary()
                assert summary.statistics.message_count == expected
                assert len(summary.chunk_indexes) == summary.statistics.chunk_count >= 1
                assert len(summary.channels) == 10 and len(summary.schemas) == 9
                assert [m.name for m in reader.iter_metadata()][-1] == "rosbag2"
            assert [m.data for m in iter_messages(bag)] == [m.data for m in kept]
            meta = read_metadata_yaml(bag)
            assert meta.message_count == expected
            assert sum(t.message_count for t in meta.topics) == expected
            assert meta.starting_time_ns == original[0].log_time_ns
            assert meta.duration_ns == original[expected - 1].log_time_ns - original[0].log_time_ns
            assert {t.type_description_hash[:7] for t in meta.topics} == {"RIHS01_"}
            shutil.rmtree(bag)
        if n > 3:
            break  # six cut points in each of the first chunks is enough


def test_repair_of_a_complete_bag_only_rewrites_metadata_yaml(complete_bag: Path, tmp_path: Path) -> None:
    bag = tmp_path / "done"
    shutil.copytree(complete_bag, bag)
    (bag / "metadata.yaml").unlink()
    before = (bag / "whole_0.mcap").read_bytes()
    result = repair_bag(bag)
    assert result.was_complete and not result.rewritten and result.backup_path is None
    assert (bag / "whole_0.mcap").read_bytes() == before
    assert read_metadata_yaml(bag).metadata_yaml() == read_metadata_yaml(complete_bag).metadata_yaml()


def test_repaired_bag_opens_in_rosbags(complete_bag: Path, tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader

    mcap_path = next(complete_bag.glob("*.mcap"))
    start, _, count = _chunk_ends(mcap_path)[4]
    bag = _cut_copy(complete_bag, tmp_path / "for_rosbags", start + 100)
    count = _chunk_ends(mcap_path)[3][2]
    repair_bag(bag)
    with AnyReader([bag]) as reader:
        n = sum(1 for c, _, raw in reader.messages() if reader.deserialize(raw, c.msgtype) is not None)
    assert n == count


def test_info_and_cli_on_a_truncated_bag(complete_bag: Path, tmp_path: Path) -> None:
    from hybrid_sim.cli import main

    mcap_path = next(complete_bag.glob("*.mcap"))
    _, end, count = _chunk_ends(mcap_path)[2]
    bag = _cut_copy(complete_bag, tmp_path / "cli", end + 10)
    info = read_bag_info(bag)
    assert not info.complete and info.message_count == count and end <= info.good_offset <= end + 10
    assert main(["bag", "repair", str(bag)]) == 0
    assert read_bag_info(bag).complete
    assert main(["bag", "info", str(tmp_path / "missing")]) == 2


_WRITER_SCRIPT = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {tests!r})
    from bag_samples import message_stream, write_stream
    from hybrid_sim.bag.writer import BagWriter
    w = BagWriter(sys.argv[1], chunk_duration_s=0.2)
    for i, message in enumerate(message_stream(100000)):
        write_stream(w, [message])
        if i == 2000:
            print("running", flush=True)
        if i % 9 == 0:
            time.sleep(0.001)
""")


def test_sigkill_of_a_writing_process_leaves_a_bag_readable_to_the_last_chunk(tmp_path: Path) -> None:
    bag = tmp_path / "killed"
    script = tmp_path / "writer.py"
    script.write_text(_WRITER_SCRIPT.format(tests=str(Path(__file__).parent)))
    proc = subprocess.Popen([sys.executable, str(script), str(bag)], stdout=subprocess.PIPE, cwd=REPO,
                            env={**os.environ, "PYTHONPATH": str(REPO)}, start_new_session=True)
    try:
        assert proc.stdout.readline().strip() == b"running"
        time.sleep(0.5)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    assert not (bag / "metadata.yaml").exists()
    kept = list(iter_messages(bag, allow_truncated=True))
    assert len(kept) >= 1800  # chunks of 0.2 s (180 messages) complete before "running" was printed
    # what survived is exactly the beginning of the stream, in order
    expected = list(message_stream(len(kept) // 9 + 2))[: len(kept)]
    assert [(m.topic, m.publish_time_ns) for m in kept] == [(t, s) for t, _, s in expected]
    result = repair_bag(bag)
    assert result.messages == len(kept) and read_bag_info(bag).complete
    assert read_metadata_yaml(bag).message_count == len(kept)


def test_repair_records_the_run_record_of_a_bag_cut_before_its_close(tmp_path: Path) -> None:
    """A bag cut before its close (a recorder killed) has the run's record only as messages (its
    first ``rosbag2`` metadata record, written at the start, has no custom_data): repair puts it into
    custom_data, so that ``analyze`` finds the recorded vehicle."""
    from hybrid_sim.analysis import analyze_bag
    from hybrid_sim.bag.record import CONTROLLER_KEY, VEHICLE_KEY, VEHICLE_YAML_KEY
    from hybrid_sim.cycles import load_cycle
    from hybrid_sim.interface import topics
    from hybrid_sim.interface.decoder import string_data
    from hybrid_sim.sim.headless import BagSink, run_headless

    whole = tmp_path / "run"
    sink = BagSink(whole)  # no parameters: nothing recorded when the bag opens
    try:
        run_headless("prius_gen4", load_cycle("udds").window(0.0, 20.0), sink=sink, dt_s=0.01)
    finally:
        sink.close()
    texts = {m.topic: string_data(m.data) for m in iter_messages(whole, decode=False) if m.topic in topics.RECORD_TOPICS}
    ends = _chunk_ends(next(whole.glob("*.mcap")))
    assert len(ends) >= 3
    bag = _cut_copy(whole, tmp_path / "cut", ends[1][1])
    result = repair_bag(bag)
    assert not result.was_complete and result.messages == ends[1][2]
    custom = read_metadata_yaml(bag).custom_data
    assert custom[VEHICLE_KEY] == "prius_gen4"
    assert (custom[VEHICLE_YAML_KEY], custom[CONTROLLER_KEY]) == (texts[topics.VEHICLE], texts[topics.CONTROLLER_CONFIG])
    assert analyze_bag(bag).vehicle_source == "bag record"

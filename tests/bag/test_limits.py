"""Chunk decompression is capped: a chunk claiming 3 GiB, or a zstd bomb, is refused at a bounded
cost by every reader (bag reader, bag info, repair, analysis), with one error naming the cap."""

from __future__ import annotations

import resource
import shutil
import struct
import time
from pathlib import Path

import pytest
import zstandard
from bag_samples import write_sample_bag
from mcap.reader import make_reader
from mcap.records import Chunk

from hybrid_sim.bag.errors import BagReadError
from hybrid_sim.bag.reader import MAX_CHUNK_RATIO, ChunkLimitError, chunk_size_cap, decompress_chunk
from hybrid_sim.bag.reader import iter_messages, read_bag_info
from hybrid_sim.bag.repair import repair_bag

CLAIM = 3 << 30


def _chunk(data: bytes, claimed: int, compression: str = "zstd") -> Chunk:
    return Chunk(compression=compression, data=data, message_end_time=0, message_start_time=0,
                 uncompressed_crc=0, uncompressed_size=claimed)


def test_a_claim_over_the_cap_is_refused_before_decompressing() -> None:
    data = zstandard.ZstdCompressor().compress(b"x" * 1000)
    with pytest.raises(ChunkLimitError, match="over the cap"):
        decompress_chunk(_chunk(data, CLAIM), file_size=99_000)


def test_a_zstd_bomb_is_refused_at_the_cap() -> None:
    payload = bytes(200 << 20)  # 200 MiB of zeros: zstd packs it into a few kB
    data = zstandard.ZstdCompressor(level=19).compress(payload)
    assert len(data) * MAX_CHUNK_RATIO < len(payload)
    with pytest.raises(ChunkLimitError, match="over the cap"):
        decompress_chunk(_chunk(data, len(payload)), file_size=len(data) + 1000)


def test_an_output_larger_or_smaller_than_the_claim_is_corrupt() -> None:
    data = zstandard.ZstdCompressor().compress(b"abc" * 1000)
    claim = chunk_size_cap(len(data), 10**6)
    with pytest.raises(ChunkLimitError, match="only 3000 bytes"):
        decompress_chunk(_chunk(data, claim), file_size=10**6)
    with pytest.raises(ChunkLimitError, match="more than"):
        decompress_chunk(_chunk(data, 100), file_size=10**6)
    assert decompress_chunk(_chunk(data, 3000), file_size=10**6) == b"abc" * 1000
    with pytest.raises(BagReadError, match="does not decompress"):
        decompress_chunk(_chunk(b"garbage!" * 10, 3000), file_size=10**6)


@pytest.fixture
def lying_bag(tmp_path: Path) -> Path:
    """A small bag whose first chunk claims 3 GiB uncompressed (the field is not under the CRC)."""
    bag = write_sample_bag(tmp_path / "liar", 50, chunk_duration_s=0.1)
    path = next(bag.glob("*.mcap"))
    with open(path, "rb") as f:
        first = min(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    data = bytearray(path.read_bytes())
    struct.pack_into("<Q", data, first.chunk_start_offset + 9 + 16, CLAIM)
    path.write_bytes(bytes(data))
    return bag


def test_every_reader_refuses_the_lying_chunk_quickly(lying_bag: Path, tmp_path: Path) -> None:
    from hybrid_sim.analysis.bagfile import read_bag
    from hybrid_sim.analysis.errors import AnalysisError

    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    info = read_bag_info(lying_bag)
    assert "over the cap" in (info.problem or "")
    with pytest.raises(BagReadError, match="over the cap"):
        list(iter_messages(lying_bag, decode=False))
    with pytest.raises(AnalysisError, match="over the cap"):
        read_bag(lying_bag)
    copy = tmp_path / "copy"
    shutil.copytree(lying_bag, copy)
    result = repair_bag(copy)
    assert len(result.dropped) == 1 and "over the cap" in result.dropped[0].reason
    assert result.messages > 0 and read_bag_info(copy).complete
    elapsed = time.perf_counter() - t0
    grown_mib = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss_before) / 1024
    assert grown_mib < 500, f"peak RSS grew by {grown_mib:.0f} MiB"
    print(f"lying chunk: refused by info, reader, analysis and repair in {elapsed:.2f} s, peak RSS +{grown_mib:.0f} MiB")

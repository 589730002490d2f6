"""Repair salvages every chunk that decodes, reports what it dropped with offsets, never overwrites
a backup, writes only inside the bag folder and leaves no temporary file after an error.

Every damaged or hostile input is built here from a freshly written bag."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from bag_samples import write_sample_bag
from mcap.reader import make_reader

from hybrid_sim.bag.errors import BagPathError, BagReadError, BagRepairError
from hybrid_sim.bag.metadata import read_metadata_yaml
from hybrid_sim.bag.reader import iter_messages, read_bag_info
from hybrid_sim.bag.repair import repair_bag

REPO = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-c", "import sys; from hybrid_sim.cli import main; sys.exit(main())"]


@pytest.fixture(scope="module")
def many_chunks(tmp_path_factory) -> Path:
    """A bag of 41 chunks (0.05 s each) of the full topic set."""
    return write_sample_bag(tmp_path_factory.mktemp("src") / "many", 205, chunk_duration_s=0.05)


def _mcap(bag: Path) -> Path:
    return next(bag.glob("*.mcap"))


def _chunk_index(mcap_path: Path):
    with open(mcap_path, "rb") as f:
        summary = make_reader(f).get_summary()
    return sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset), summary.statistics.message_count


def _chunk_messages(mcap_path: Path, ci) -> list[tuple[int, bytes]]:
    """(log time, payload) of the messages of one chunk of an intact file."""
    import io

    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk, Message

    from hybrid_sim.bag.reader import decompress_chunk, records_in_chunk_data

    data = mcap_path.read_bytes()[ci.chunk_start_offset + 9: ci.chunk_start_offset + ci.chunk_length]
    chunk = Chunk.read(ReadDataStream(io.BytesIO(data)))
    return [(r.log_time, bytes(r.data)) for r in records_in_chunk_data(decompress_chunk(chunk, len(data))) if isinstance(r, Message)]


def _count_chunk(mcap_path: Path, ci) -> int:
    return len(_chunk_messages(mcap_path, ci))


def _damaged_copy(src: Path, dst: Path, edit) -> Path:
    shutil.copytree(src, dst)
    path = _mcap(dst)
    data = bytearray(path.read_bytes())
    edit(data)
    path.write_bytes(bytes(data))
    return dst


def _flip_middle(offset: int, length: int):
    def edit(data: bytearray) -> None:
        mid = offset + length // 2
        for i in range(8):
            data[mid + i] ^= 0xFF
    return edit


def _flip_length(offset: int):
    def edit(data: bytearray) -> None:
        data[offset + 4] ^= 0x5A  # a high byte of the chunk record's u64 length
    return edit


@pytest.mark.parametrize("damage", ["middle", "length"])
@pytest.mark.parametrize("summary", ["intact", "cut"])
def test_repair_keeps_every_chunk_but_the_corrupt_one(many_chunks: Path, tmp_path: Path, damage: str, summary: str) -> None:
    chunks, total = _chunk_index(_mcap(many_chunks))
    assert len(chunks) >= 30
    bad = chunks[10]
    in_bad = _chunk_messages(_mcap(many_chunks), bad)
    lost = len(in_bad)
    assert lost > 0
    original = [(m.log_time_ns, m.data) for m in iter_messages(many_chunks, decode=False)]

    def edit(data: bytearray) -> None:
        (_flip_middle(bad.chunk_start_offset, bad.chunk_length) if damage == "middle" else _flip_length(bad.chunk_start_offset))(data)
        if summary == "cut":  # as if the recorder died before writing the summary
            del data[chunks[-1].chunk_start_offset + chunks[-1].chunk_length:]

    bag = _damaged_copy(many_chunks, tmp_path / "bag", edit)
    size = _mcap(bag).stat().st_size
    result = repair_bag(bag)
    assert not result.was_complete and result.rewritten
    assert result.chunks_read == len(chunks) - 1
    assert result.messages == total - lost
    assert len(result.dropped) == 1
    region = result.dropped[0]
    assert region.start == bad.chunk_start_offset
    assert region.end >= bad.chunk_start_offset + bad.chunk_length
    assert "offset" in region.reason
    if summary == "intact":
        assert region.end == chunks[11].chunk_start_offset and sum(region.lost_messages.values()) == lost
        assert result.summary_message_count == total
    kept = [(m.log_time_ns, m.data) for m in iter_messages(bag, decode=False)]
    bad_set = set(in_bad)
    assert kept == [m for m in original if m not in bad_set]  # every other message, in file order
    assert result.backup_path is not None and result.backup_path.stat().st_size == size
    assert read_bag_info(bag).complete and read_metadata_yaml(bag).message_count == total - lost


def test_cli_reports_the_dropped_offsets(many_chunks: Path, tmp_path: Path) -> None:
    chunks, _ = _chunk_index(_mcap(many_chunks))
    bad = chunks[10]
    bag = _damaged_copy(many_chunks, tmp_path / "bag", _flip_middle(bad.chunk_start_offset, bad.chunk_length))
    proc = subprocess.run([*CLI, "bag", "repair", str(bag)], capture_output=True,
                          text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 0, proc.stderr
    assert f"dropped bytes {bad.chunk_start_offset}-{chunks[11].chunk_start_offset}" in proc.stdout
    assert "CRC" in proc.stdout or "decompress" in proc.stdout


def test_a_second_repair_never_overwrites_the_first_backup(many_chunks: Path, tmp_path: Path) -> None:
    chunks, _ = _chunk_index(_mcap(many_chunks))
    bag = _damaged_copy(many_chunks, tmp_path / "bag", lambda d: d.__delitem__(slice(chunks[20].chunk_start_offset + 50, None)))
    original = _mcap(bag).read_bytes()
    first = repair_bag(bag)
    second = repair_bag(bag, force=True)
    third = repair_bag(bag, force=True)
    assert first.backup_path.name.endswith(".orig")
    assert second.backup_path.name.endswith(".orig.1") and third.backup_path.name.endswith(".orig.2")
    assert first.backup_path.read_bytes() == original  # the truncated original, intact
    assert first.metadata_backup_path is not None or second.metadata_backup_path is None
    assert [m.data for m in iter_messages(bag, decode=False)] == [
        m.data for m in iter_messages(first.backup_path, decode=False, allow_truncated=True)]


def test_no_backup_is_permanent_but_salvages(many_chunks: Path, tmp_path: Path) -> None:
    chunks, total = _chunk_index(_mcap(many_chunks))
    bad = chunks[3]
    bag = _damaged_copy(many_chunks, tmp_path / "bag", _flip_middle(bad.chunk_start_offset, bad.chunk_length))
    result = repair_bag(bag, keep_original=False)
    assert result.backup_path is None and not list(bag.glob("*.orig*"))
    assert result.messages == total - _count_chunk(_mcap(many_chunks), bad)


def _listing(bag: Path, listed: list[str]) -> None:
    """Rewrite the bag's ``relative_file_paths`` (and its ``files``) to ``listed``."""
    path = bag / "metadata.yaml"
    meta = yaml.safe_load(path.read_text())
    info = meta["rosbag2_bagfile_information"]
    info["relative_file_paths"] = listed
    info["files"] = [dict(info["files"][0], path=p) for p in listed]
    path.write_text(yaml.safe_dump(meta, sort_keys=False))


@pytest.fixture
def victim(tmp_path: Path, many_chunks: Path) -> Path:
    """A bag folder outside the hostile bag, cut short (something repair would rewrite)."""
    dst = tmp_path / "victim"
    shutil.copytree(many_chunks, dst)
    path = _mcap(dst)
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    return dst


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.parametrize("kind", ["dotdot", "absolute", "symlink", "twice"])
def test_paths_from_metadata_are_contained_in_the_bag_folder(many_chunks: Path, tmp_path: Path, victim: Path,
                                                             kind: str) -> None:
    bag = tmp_path / "hostile"
    shutil.copytree(many_chunks, bag)
    name = _mcap(bag).name
    target = _mcap(victim)
    if kind == "dotdot":
        _listing(bag, [f"../victim/{target.name}"])
    elif kind == "absolute":
        _listing(bag, [str(target)])
    elif kind == "symlink":
        _mcap(bag).unlink()
        (bag / name).symlink_to(target)
        _listing(bag, [name])
    else:
        _listing(bag, [name, name, f"./{name}"])
    before = _snapshot(victim)
    for call in (lambda: repair_bag(bag), lambda: list(iter_messages(bag)), lambda: read_bag_info(bag)):
        with pytest.raises(BagPathError) as err:
            call()
        assert "\n" not in str(err.value)
        assert ("twice" if kind == "twice" else "bag folder") in str(err.value)
    from hybrid_sim.analysis.bagfile import read_bag
    from hybrid_sim.analysis.errors import AnalysisError

    with pytest.raises(AnalysisError, match="twice" if kind == "twice" else "bag folder"):
        read_bag(bag)
    assert _snapshot(victim) == before  # nothing renamed, truncated, created or replaced there
    assert not list(bag.glob("*.tmp")) and not list(bag.glob(".*.tmp"))


def test_an_unreadable_metadata_yaml_is_rebuilt_and_kept(many_chunks: Path, tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    shutil.copytree(many_chunks, bag)
    (bag / "metadata.yaml").write_bytes(b"rosbag2_bagfile_information: \xff\xfe hello\n")
    with pytest.raises(BagReadError, match="UTF-8"):
        read_bag_info(bag)
    result = repair_bag(bag)
    assert result.was_complete and result.metadata_backup_path is not None
    assert result.metadata_backup_path.read_bytes().startswith(b"rosbag2_bagfile_information: \xff")
    assert read_metadata_yaml(bag).message_count == read_bag_info(bag).message_count


def _in_tmpfs(tmp_path: Path, bag: Path, size_kb: int, then: str) -> subprocess.CompletedProcess:
    """Copy ``bag`` into a private tmpfs of ``size_kb``, run ``then`` (shell), repair, list the folder."""
    if shutil.which("unshare") is None or os.geteuid() != 0:
        pytest.fail("the full-disk and read-only cases need `unshare -m` and root (mount a tmpfs)", pytrace=False)
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    script = (f'mount -t tmpfs -o size={size_kb}k tmpfs "$0" || exit 97; cp -a "{bag}" "$0/bag" || exit 98; {then}; '
              f'"$@" bag repair "$0/bag"; rc=$?; echo "LISTING: $(ls -A "$0/bag" | tr "\\n" " ")"; exit $rc')
    return subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c", script, str(mnt),
                           *CLI], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(REPO)})


def _cut_bag(many_chunks: Path, tmp_path: Path) -> Path:
    chunks, _ = _chunk_index(_mcap(many_chunks))
    return _damaged_copy(many_chunks, tmp_path / "cut", lambda d: d.__delitem__(slice(chunks[30].chunk_start_offset + 9, None)))


def test_repair_on_a_full_disk_changes_nothing_and_leaves_no_temporary_file(many_chunks: Path, tmp_path: Path) -> None:
    bag = _cut_bag(many_chunks, tmp_path)
    size_kb = (sum(p.stat().st_size for p in bag.iterdir()) + 8191) // 1024 + 8
    proc = _in_tmpfs(tmp_path, bag, size_kb, "true")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "no space left" in proc.stderr and "nothing was changed" in proc.stderr
    listing = proc.stdout.split("LISTING:")[1].split()
    assert sorted(listing) == sorted(p.name for p in bag.iterdir()), listing


def test_repair_on_a_read_only_file_system_is_one_line(many_chunks: Path, tmp_path: Path) -> None:
    bag = _cut_bag(many_chunks, tmp_path)
    proc = _in_tmpfs(tmp_path, bag, 4096, 'mount -o remount,ro "$0"')
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "Read-only file system" in proc.stderr and "nothing was changed" in proc.stderr
    listing = proc.stdout.split("LISTING:")[1].split()
    assert sorted(listing) == sorted(p.name for p in bag.iterdir()), listing


def test_repair_refuses_what_is_not_a_rosbag2_mcap(tmp_path: Path) -> None:
    bag = tmp_path / "text"
    bag.mkdir()
    (bag / "text_0.mcap").write_bytes(b"hello, not mcap\n" * 10)
    with pytest.raises(BagRepairError, match="not an MCAP file"):
        repair_bag(bag)
    assert sorted(p.name for p in bag.iterdir()) == ["text_0.mcap"]

"""The one MCAP reader: a split bag (metadata.yaml listing two files) is read whole, in file order,
by the per-message reader and by the analysis' bulk reader alike; a folder of two files without
metadata.yaml too."""

from __future__ import annotations

import shutil
from pathlib import Path

import yaml
from bag_samples import write_sample_bag

from hybrid_sim.analysis.bagfile import read_bag
from hybrid_sim.bag.reader import bag_files, iter_messages


def _split_bag(tmp_path: Path) -> tuple[Path, list[bytes]]:
    """Two bags of 30 and 20 periods, the second's file moved into the first's folder and listed."""
    parts = []
    for name, periods, t0 in (("a", 30, 0), ("b", 20, 10**9)):
        parts.append(next(write_sample_bag(tmp_path / name, periods, t0).glob("*.mcap")))
    bag = tmp_path / "a"
    second = bag / "b_0.mcap"
    shutil.move(parts[1], second)
    meta_path = bag / "metadata.yaml"
    meta = yaml.safe_load(meta_path.read_text())
    meta["rosbag2_bagfile_information"]["relative_file_paths"].append(second.name)
    meta_path.write_text(yaml.safe_dump(meta))
    payloads = [m.data for part in (parts[0], second) for m in iter_messages(part, decode=False)]
    return bag, payloads


def test_a_split_bag_is_read_whole_by_both_readers(tmp_path: Path) -> None:
    bag, payloads = _split_bag(tmp_path)
    files, meta = bag_files(bag)
    assert [f.name for f in files] == ["a_0.mcap", "b_0.mcap"] and meta is not None
    assert [m.data for m in iter_messages(bag, decode=False)] == payloads
    contents = read_bag(bag)
    assert sum(contents.message_counts.values()) == len(payloads)
    assert sorted(payloads) == sorted(raw.message_bytes(i) for raw in contents.topics.values() for i in range(len(raw)))
    (bag / "metadata.yaml").unlink()
    assert [m.data for m in iter_messages(bag, decode=False)] == payloads  # the folder's *.mcap, sorted

"""Unreadable bags give one clear AnalysisError naming the file, never a crash or a wrong figure."""

from __future__ import annotations

import shutil

import pytest

from hybrid_sim.analysis import AnalysisError, analyze_bag


def _mcap_of(folder):
    return next(folder.glob("*.mcap"))


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from synthetic_bag import write_synthetic_bag

    path = tmp_path_factory.mktemp("err") / "run"
    write_synthetic_bag(path, duration_s=3.0)
    return path


def _one_line(exc: AnalysisError) -> str:
    text = str(exc)
    assert "\n" not in text
    return text


def test_missing_path(tmp_path):
    with pytest.raises(AnalysisError) as ei:
        analyze_bag(tmp_path / "nope")
    assert "no such file" in _one_line(ei.value)


def test_empty_file(tmp_path):
    f = tmp_path / "empty.mcap"
    f.write_bytes(b"")
    with pytest.raises(AnalysisError) as ei:
        analyze_bag(f)
    assert "empty file" in _one_line(ei.value) and "empty.mcap" in str(ei.value)


def test_not_an_mcap_file(tmp_path):
    f = tmp_path / "notes.mcap"
    f.write_text("this is not a bag\n" * 10)
    with pytest.raises(AnalysisError) as ei:
        analyze_bag(f)
    assert "not an MCAP file" in _one_line(ei.value)


def test_folder_without_bag(tmp_path):
    with pytest.raises(AnalysisError) as ei:
        analyze_bag(tmp_path)
    assert "neither metadata.yaml nor *.mcap" in _one_line(ei.value)


def test_metadata_listing_a_missing_file(small, tmp_path):
    bag = tmp_path / "bag"
    bag.mkdir()
    shutil.copy(small / "metadata.yaml", bag / "metadata.yaml")
    with pytest.raises(AnalysisError) as ei:
        analyze_bag(bag)
    assert "missing" in _one_line(ei.value)


def test_wrong_profile(tmp_path):
    from mcap.writer import Writer

    f = tmp_path / "other.mcap"
    with open(f, "wb") as fh:
        w = Writer(fh)
        w.start(profile="x-custom", library="test")
        sid = w.register_schema(name="S", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/a", message_encoding="json", schema_id=sid)
        w.add_message(channel_id=cid, log_time=1, data=b"{}", publish_time=1)
        w.finish()
    with pytest.raises(AnalysisError) as ei:
        analyze_bag(f)
    assert "profile 'x-custom' is not 'ros2'" in _one_line(ei.value)


@pytest.mark.parametrize("fraction", [0.3, 0.9])
def test_truncated_file(small, tmp_path, fraction):
    data = _mcap_of(small).read_bytes()
    f = tmp_path / "cut.mcap"
    f.write_bytes(data[: int(len(data) * fraction)])
    with pytest.raises(AnalysisError) as ei:
        analyze_bag(f)
    msg = _one_line(ei.value)
    assert "truncated or corrupt" in msg and "cut.mcap" in msg


def test_corrupt_chunk(small, tmp_path):
    data = bytearray(_mcap_of(small).read_bytes())
    mid = len(data) // 3
    data[mid : mid + 64] = b"\xff" * 64
    f = tmp_path / "bad.mcap"
    f.write_bytes(bytes(data))
    with pytest.raises(AnalysisError) as ei:
        analyze_bag(f)
    assert "bad.mcap" in _one_line(ei.value)


def test_bag_without_simulator_topics(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    path = tmp_path / "chatter"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
        w.write(c, 1, ts.serialize_cdr(ts.types["std_msgs/msg/String"](data="hi"), "std_msgs/msg/String"))
    with pytest.raises(AnalysisError) as ei:
        analyze_bag(path)
    assert "no simulator state topics" in _one_line(ei.value) and "/chatter" in str(ei.value)


def test_topic_with_the_wrong_type(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    path = tmp_path / "wrongtype"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/powertrain/odometry", "std_msgs/msg/String", typestore=ts)
        w.write(c, 1, ts.serialize_cdr(ts.types["std_msgs/msg/String"](data="hi"), "std_msgs/msg/String"))
    with pytest.raises(AnalysisError) as ei:
        analyze_bag(path)
    assert "has type std_msgs/msg/String, expected nav_msgs/msg/Odometry" in _one_line(ei.value)


@pytest.mark.parametrize("mode", ["FILE", "MESSAGE"])
def test_rosbag2_file_or_message_compression_is_refused_clearly(small, tmp_path, mode):
    import yaml

    bag = tmp_path / "compressed"
    shutil.copytree(small, bag)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    meta["rosbag2_bagfile_information"]["compression_mode"] = mode
    meta["rosbag2_bagfile_information"]["compression_format"] = "zstd"
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    with pytest.raises(AnalysisError) as ei:
        analyze_bag(bag)
    assert f"compression_mode {mode}" in _one_line(ei.value)


def test_allow_truncated_reads_up_to_the_last_complete_chunk(tmp_path):
    """A file cut in the middle (recorder killed): refused by default, analysed up to its last
    complete chunk with allow_truncated; the figures equal the profile at the last readable sample."""
    import sys
    from pathlib import Path

    import numpy as np

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from synthetic_bag import speed_profile, write_synthetic_bag

    bag = tmp_path / "long"
    exp = write_synthetic_bag(bag, duration_s=40.0, t0_s=0.0)
    data = _mcap_of(bag).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with pytest.raises(AnalysisError, match="allow-truncated"):
        analyze_bag(cut)
    res = analyze_bag(cut, allow_truncated=True)
    assert res.truncated
    assert 5.0 < res.duration_s < 0.7 * exp.duration_s
    _, dist = speed_profile(np.array([res.duration_s]), 40.0, 15.0)
    assert res.distance_m == pytest.approx(float(dist[0]), rel=1e-9)
    # the cut may end the fuel topic up to a period (10 ms) before joint_states
    assert res.fuel_g == pytest.approx(1.5 * res.duration_s, abs=1.5 * 0.0101)
    assert res.kinematic_residual_max_rad_s < 1e-9
    assert not analyze_bag(bag, allow_truncated=True).truncated

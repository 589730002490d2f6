"""CDR from rclpy's serialize_message and from rosbags' serde (the tests' encoder of dicts,
bag_samples.encode), and hybrid_sim.bag.msgdefs' type lookups.

Measured here (rclpy 7.1 / Fast-CDR 2.2): the two agree on every value byte, but rclpy leaves
alignment padding uninitialized (different garbage per process) and may add alignment bytes after a
trailing empty sequence of 8-byte elements, so the buffers are not identical; rosbags writes zero
padding. The tests pin exactly that: byte-identical where no padding occurs, otherwise identical
on every non-padding byte (positions where the two differ are zero in rosbags' output and lie
only in padding or after its end), and each side decodes the other's bytes to the same message.
"""

from __future__ import annotations

import math
from typing import Any

import pytest

from hybrid_sim.bag import msgdefs
from hybrid_sim.interface.topics import TOPIC_TYPES

from bag_samples import encode, period_messages

rclpy_serialization = pytest.importorskip("rclpy.serialization")
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402


def _samples() -> list[tuple[str, str, dict[str, Any]]]:
    out = []
    for k in (0, 40, 41):
        for topic, msg, _ in period_messages(k):
            out.append((topic, TOPIC_TYPES[topic], msg))
    return out


def _rclpy_bytes(type_name: str, msg: dict[str, Any]) -> bytes:
    """rclpy's serialization of the dict (filled into the rclpy message by the tests' fill_message)."""
    from rclpy_messages import fill_message

    return serialize_message(fill_message(msgdefs.message_class(type_name)(), msg))


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    return a == b


def _assert_fields_equal(decoded: Any, expected: Any, path: str = "") -> None:
    if isinstance(expected, dict):
        for key, value in expected.items():
            _assert_fields_equal(getattr(decoded, key), value, f"{path}.{key}")
    elif isinstance(expected, list):
        got = list(decoded)
        assert len(got) == len(expected), path
        for i, (g, e) in enumerate(zip(got, expected)):
            _assert_fields_equal(g, e, f"{path}[{i}]")
    elif isinstance(decoded, bytes) and isinstance(expected, int):  # rclpy's `byte` fields
        assert decoded == bytes([expected]), path
    elif isinstance(expected, float):
        assert _same(float(decoded), expected) or abs(float(decoded) - expected) <= 1e-6 * max(1.0, abs(expected)), path
    else:
        assert decoded == expected, (path, decoded, expected)


@pytest.mark.parametrize("topic,type_name,msg", _samples(), ids=lambda x: x if isinstance(x, str) else "")
def test_rclpy_and_rosbags_bytes_agree_except_padding(topic: str, type_name: str, msg: dict[str, Any]) -> None:
    via_rclpy = _rclpy_bytes(type_name, msg)
    via_rosbags = encode(type_name, msg)
    assert via_rclpy[:4] == via_rosbags[:4] == b"\x00\x01\x00\x00"  # CDR little endian, no options
    assert len(via_rclpy) >= len(via_rosbags)
    differing = [i for i in range(len(via_rosbags)) if via_rclpy[i] != via_rosbags[i]]
    assert all(via_rosbags[i] == 0 for i in differing), (topic, differing)


@pytest.mark.parametrize("topic,type_name,msg", _samples(), ids=lambda x: x if isinstance(x, str) else "")
def test_each_side_decodes_the_others_bytes(topic: str, type_name: str, msg: dict[str, Any]) -> None:
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    cls = msgdefs.message_class(type_name)
    via_rclpy = _rclpy_bytes(type_name, msg)
    via_rosbags = encode(type_name, msg)
    _assert_fields_equal(deserialize_message(via_rosbags, cls), msg)
    schema = Schema(id=1, name=type_name, encoding="ros2msg", data=msgdefs.shipped_full_text(type_name).encode())
    decode = DecoderFactory().decoder_for("cdr", schema)
    _assert_fields_equal(decode(via_rclpy), msg)
    _assert_fields_equal(decode(via_rosbags), msg)


@pytest.mark.parametrize("type_name,msg", [
    ("std_msgs/msg/String", {"data": "hybrid"}),
    ("std_msgs/msg/String", {"data": ""}),
    ("rosgraph_msgs/msg/Clock", {"clock": {"sec": 12, "nanosec": 345}}),
    ("geometry_msgs/msg/Vector3Stamped", {"header": {"stamp": {"sec": 1, "nanosec": 2}, "frame_id": "abc"},
                                          "vector": {"x": 1.0, "y": -2.0, "z": 3.5}}),
])
def test_identical_bytes_when_no_padding_is_involved(type_name: str, msg: dict[str, Any]) -> None:
    assert _rclpy_bytes(type_name, msg) == encode(type_name, msg)


def test_types_that_begin_with_a_stamp() -> None:
    for stamped in ("sensor_msgs/msg/JointState", "rosgraph_msgs/msg/Clock", "diagnostic_msgs/msg/DiagnosticArray"):
        assert msgdefs.begins_with_stamp(stamped)
    for unstamped in ("std_msgs/msg/String", "builtin_interfaces/msg/Duration", "std_msgs/msg/Empty"):
        assert not msgdefs.begins_with_stamp(unstamped)


def test_source_stamp_of_a_dict_is_read_from_its_cdr() -> None:
    from hybrid_sim.interface.decoder import source_stamp_ns

    data = encode("sensor_msgs/msg/JointState", {"header": {"stamp": {"sec": 2, "nanosec": 5}, "frame_id": "x"}})
    assert source_stamp_ns(data) == 2_000_000_005
    assert source_stamp_ns(encode("rosgraph_msgs/msg/Clock", {"clock": {"sec": 1, "nanosec": 0}})) == 1_000_000_000


def test_shipped_type_store_gives_the_jazzy_store_hashes_and_fields() -> None:
    from rosbags.typesys import Stores, get_typestore

    from hybrid_sim.interface.topics import TOPIC_TYPES

    jazzy = get_typestore(Stores.ROS2_JAZZY)
    shipped = msgdefs.shipped_typestore()
    for type_name in sorted(set(TOPIC_TYPES.values())):
        assert msgdefs.type_hash(type_name) == shipped.hash_rihs01(type_name) == jazzy.hash_rihs01(type_name)
        assert shipped.fielddefs[type_name] == jazzy.fielddefs[type_name]
    assert msgdefs.type_hash("std_msgs/msg/Empty") == jazzy.hash_rihs01("std_msgs/msg/Empty")


def test_the_shipped_type_hashes_are_kept_in_the_cache_folder_and_a_bad_file_is_rewritten(tmp_path, monkeypatch) -> None:
    from hybrid_sim.interface.topics import TOPIC_TYPES

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    msgdefs.shipped_type_hashes.cache_clear()
    try:
        hashes = msgdefs.shipped_type_hashes()
        shipped = msgdefs.shipped_typestore()
        assert hashes == {name: shipped.hash_rihs01(name) for name in sorted(set(TOPIC_TYPES.values()))}
        (kept,) = tmp_path.glob("type-hashes-*.json")
        msgdefs.shipped_type_hashes.cache_clear()
        monkeypatch.setattr(msgdefs, "shipped_typestore", lambda: pytest.fail("parsed again"))
        assert msgdefs.shipped_type_hashes() == hashes  # read from the file
        kept.write_text('{"sensor_msgs/msg/JointState": 1}')
        msgdefs.shipped_type_hashes.cache_clear()
        monkeypatch.undo()
        monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
        assert msgdefs.shipped_type_hashes() == hashes  # computed again, and the file rewritten
        assert kept.read_text() != '{"sensor_msgs/msg/JointState": 1}'
    finally:
        msgdefs.shipped_type_hashes.cache_clear()

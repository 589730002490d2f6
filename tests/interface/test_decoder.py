"""hybrid_sim.interface.decoder reads the fields of serialized JointState and BatteryState messages
as rclpy's own deserialization does: the encoder's bytes, rclpy-serialized messages of any layout,
big-endian CDR; truncated bytes and other encapsulations are refused. The source time of any
message that begins with a stamp, in CDR or CDR2 of either byte order."""

from __future__ import annotations

import random
import struct

import pytest

from hybrid_sim.interface.decoder import JointStateReader, MalformedMessage, UnsupportedEncoding, battery_state, source_stamp_ns
from hybrid_sim.interface.encoder import Encoder
from hybrid_sim.interface.messages import battery_message, joint_state_message
from hybrid_sim.model import Command, Powertrain, load_params

PARAMS = load_params("prius_gen2")


@pytest.fixture(scope="module")
def state():
    pt = Powertrain(PARAMS, dt_s=1e-3)
    pt.reset(speed_mps=3.0, soc=0.55)
    return pt.advance(Command(engine_nm=0.0, mg1_nm=-20.0, mg2_nm=80.0), 200)


def test_the_encoders_state_bytes_read_back_as_the_message_dicts(state) -> None:
    enc = Encoder(PARAMS)
    stamp_ns = 12_345_678_901
    got = JointStateReader()(enc.joint_states(state, stamp_ns))
    want = joint_state_message(state, stamp_ns)
    assert got["header"]["stamp"] == want["header"]["stamp"]
    assert list(got["name"]) == list(want["name"])
    for field in ("position", "velocity", "effort"):
        assert got[field] == want[field], field
    bat = battery_state(enc.battery(state, stamp_ns))
    want_bat = battery_message(state, PARAMS, stamp_ns)
    assert bat["header"]["stamp"] == want_bat["header"]["stamp"]
    for field in ("voltage", "current", "percentage", "charge", "capacity"):
        assert bat[field] == struct.unpack("<f", struct.pack("<f", want_bat[field]))[0], field  # float32 fields


def test_rclpy_serialized_messages_of_any_layout_read_as_rclpy_reads_them() -> None:
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import BatteryState, JointState

    rng = random.Random(14)
    reader = JointStateReader()  # one reader across layouts: its memo must notice every change
    for _ in range(400):
        msg = JointState()
        msg.header.frame_id = "f" * rng.randint(0, 9)
        msg.header.stamp.sec = rng.randint(-5, 10**6)
        msg.header.stamp.nanosec = rng.randint(0, 999_999_999)
        msg.name = ["j" * rng.randint(0, 7) + str(k) for k in range(rng.randint(0, 6))]
        for field in ("position", "velocity", "effort"):
            setattr(msg, field, [rng.uniform(-1e3, 1e3) for _ in range(rng.choice([0, 0, 1, 2, 5]))])
        data = serialize_message(msg)
        got, ref = reader(data), deserialize_message(data, JointState)
        assert got["header"] == {"stamp": {"sec": ref.header.stamp.sec, "nanosec": ref.header.stamp.nanosec},
                                 "frame_id": ref.header.frame_id}
        assert list(got["name"]) == list(ref.name)
        for field in ("position", "velocity", "effort"):
            assert got[field] == list(getattr(ref, field)), field
    for _ in range(100):
        bat = BatteryState()
        bat.header.frame_id = "b" * rng.randint(0, 9)
        bat.voltage, bat.current, bat.percentage = rng.uniform(0, 300), rng.uniform(-100, 100), rng.random()
        bat.cell_voltage = [1.0] * rng.randint(0, 3)
        data = serialize_message(bat)
        got, ref = battery_state(data), deserialize_message(data, BatteryState)
        assert (got["voltage"], got["current"], got["percentage"]) == (ref.voltage, ref.current, ref.percentage)
        assert got["header"]["frame_id"] == ref.header.frame_id


def _big_endian_joint_state(sec: int, nanosec: int, frame: str, names: list[str], effort: list[float]) -> bytes:
    """Plain CDR big-endian (encapsulation 0000), laid out by hand."""
    body = bytearray(struct.pack(">iI", sec, nanosec))

    def string(text: str) -> None:
        body.extend(bytes(-len(body) % 4))
        data = text.encode() + b"\0"
        body.extend(struct.pack(">I", len(data)) + data)

    string(frame)
    body.extend(bytes(-len(body) % 4) + struct.pack(">I", len(names)))
    for name in names:
        string(name)
    for values in ([], [], effort):
        body.extend(bytes(-len(body) % 4) + struct.pack(">I", len(values)))
        if values:
            body.extend(bytes(-len(body) % 8) + struct.pack(f">{len(values)}d", *values))
    return b"\x00\x00\x00\x00" + bytes(body)


def test_big_endian_cdr_is_read() -> None:
    data = _big_endian_joint_state(7, 250_000_000, "base", ["engine", "mg1"], [1.5, -2.25])
    got = JointStateReader()(data)
    assert got["header"]["stamp"] == {"sec": 7, "nanosec": 250_000_000}
    assert got["name"] == ("engine", "mg1") and got["effort"] == [1.5, -2.25] and got["velocity"] == []


def test_truncated_bytes_and_other_encodings_are_refused(state) -> None:
    data = Encoder(PARAMS).joint_states(state, 1_000_000)
    last_field_end = len(data.rstrip(b"\0"))  # the bytes past the last double are padding only
    for n in range(0, last_field_end - 7, 3):
        with pytest.raises(MalformedMessage):
            JointStateReader()(data[:n])
    with pytest.raises(UnsupportedEncoding):
        JointStateReader()(b"\x00\x07" + data[2:])  # XCDR2 little-endian
    with pytest.raises(MalformedMessage):
        battery_state(Encoder(PARAMS).battery(state, 0)[:20])


def test_a_sender_using_every_array_length_does_not_grow_the_reader() -> None:
    """Untrusted input at a bounded cost: 3 000 messages, each with a position array of another
    length, leave no per-length state behind (a compiled format kept per length would: ~250 B each)."""
    import gc
    import tracemalloc

    def message(n: int) -> bytes:
        head = b"\x00\x01\x00\x00" + struct.pack("<iII", 0, 0, 1) + b"\x00\x00\x00\x00" + struct.pack("<II", 0, n)
        return head + struct.pack(f"<{n}d", *([1.0] * n)) + struct.pack("<II", 0, 0)  # no velocity, no effort

    reader = JointStateReader()
    for n in range(1, 200):  # warm: struct's own bounded cache filled
        reader(message(n))
    gc.collect()
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        for n in range(200, 3200):
            assert len(reader(message(n))["position"]) == n
        gc.collect()
        grown = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert grown < 100_000, f"the reader kept {grown} bytes after 3 000 array lengths"


def test_source_stamp_in_cdr_and_cdr2_of_either_byte_order(state) -> None:
    ns = 1234 * 1_000_000_000 + 567_000_001
    be, le = struct.pack(">iI", 1234, 567_000_001) + bytes(16), struct.pack("<iI", 1234, 567_000_001) + bytes(16)
    assert source_stamp_ns(b"\x00\x00\x00\x00" + be) == ns  # CDR_BE
    assert source_stamp_ns(b"\x00\x06\x00\x00" + be) == ns  # CDR2_BE
    assert source_stamp_ns(b"\x00\x01\x00\x00" + le) == ns  # CDR_LE
    assert source_stamp_ns(b"\x00\x07\x00\x00" + le) == ns  # CDR2_LE
    assert source_stamp_ns(Encoder(PARAMS).joint_states(state, 5_000_000_007)) == 5_000_000_007


def test_source_stamp_of_a_short_or_negative_message_is_none_and_another_encoding_is_refused() -> None:
    assert source_stamp_ns(b"") is None
    assert source_stamp_ns(b"\x00") is None
    assert source_stamp_ns(b"\x00\x01\x00\x00\x01\x02") is None  # header + 2 bytes: no complete Time
    assert source_stamp_ns(b"\x00\x01\x00\x00" + struct.pack("<iI", -5, 0)) is None  # before the epoch
    for representation in (b"\xff\xff", b"\x00\x02", b"\x00\x0b", b"\x01\x01"):
        with pytest.raises(UnsupportedEncoding):
            source_stamp_ns(representation + bytes(10))

"""Our bags open in readers that share no code with this project: rosbags' AnyReader (reads
metadata.yaml + the MCAP, decodes with its own CDR deserializer from the stored definitions) and
mcap_ros2's DecoderFactory (decodes from the schema text)."""

from __future__ import annotations

import math
from pathlib import Path

from bag_samples import message_stream, write_stream

from hybrid_sim.interface import topics as T
from hybrid_sim.bag.writer import BagWriter

PERIODS = 120


def _write(bag: Path) -> list[tuple[str, dict, int]]:
    stream = list(message_stream(PERIODS))
    with BagWriter(bag) as writer:
        write_stream(writer, stream)
    return stream


def _check(decoded, expected, path=""):
    if isinstance(expected, dict):
        for key, value in expected.items():
            _check(getattr(decoded, key), value, f"{path}.{key}")
    elif isinstance(expected, list):
        assert len(decoded) == len(expected), path
        for i, (d, e) in enumerate(zip(decoded, expected)):
            _check(d, e, f"{path}[{i}]")
    elif isinstance(expected, float):
        d = float(decoded)
        assert (math.isnan(d) and math.isnan(expected)) or math.isclose(d, expected, rel_tol=1e-6, abs_tol=1e-30), path
    else:
        assert decoded == expected, (path, decoded, expected)


def test_rosbags_anyreader_decodes_every_message(tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader

    bag = tmp_path / "anyreader"
    stream = _write(bag)
    with AnyReader([bag]) as reader:
        # bag_samples writes every topic of the contract but the numeric ledger and the run's record
        assert {c.topic: c.msgtype for c in reader.connections} == {
            t: v for t, v in T.TOPIC_TYPES.items() if t != T.LEDGER and t not in T.RECORD_TOPICS}
        assert reader.message_count == len(stream)
        assert reader.start_time == 0 and reader.end_time == (PERIODS - 1) * 10_000_000 + 1
        seen = []
        for connection, timestamp, raw in reader.messages():
            seen.append((connection.topic, timestamp, reader.deserialize(raw, connection.msgtype)))
    assert [(t, ts) for t, ts, _ in seen] == [(t, s) for t, _, s in stream]
    for (_, _, decoded), (_, expected, _) in zip(seen, stream):
        _check(decoded, expected)


def test_mcap_ros2_decoderfactory_decodes_every_message(tmp_path: Path) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag = tmp_path / "mcapros2"
    stream = _write(bag)
    with open(bag / "mcapros2_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        seen = [(channel.topic, message.log_time, message.publish_time, decoded)
                for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False)]
    assert [(t, lt, pt) for t, lt, pt, _ in seen] == [(t, s, s) for t, _, s in stream]
    for (_, _, _, decoded), (_, expected, _) in zip(seen, stream):
        _check(decoded, expected)

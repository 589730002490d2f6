"""`hybrid-sim demo` end to end on the shortest shipped cycle: the three node processes in lockstep,
the bag complete (one state per control period, none lost), the summary printed, no process left."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros


def test_demo_runs_the_graph_and_prints_the_summary(ros_isolated, find_executable, tmp_path: Path) -> None:
    proc = subprocess.run([find_executable("hybrid-sim"), "demo", "--cycle", "reverse", "--out", str(tmp_path),
                           "--name", "run", "--timeout-s", "150"],
                          capture_output=True, text=True, timeout=180, start_new_session=True)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "demo: 17.0 s of reverse simulated" in proc.stdout
    assert (tmp_path / "run" / "metadata.yaml").is_file()

    # the bag spans the whole run: the t = 0 state to the state after the last command (17.01 s);
    # stamps strictly increasing; complete: the start handshake (lockstep_start_recorders,
    # start_subscribers) lets the recorder match every publisher before t = 0, and the QoS depth of
    # 1000 covers its lag.
    stamps = _joint_state_stamps(tmp_path / "run")
    assert stamps[0] == 0 and stamps[-1] == 17_010_000_000, (stamps[:3], stamps[-3:])
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert all((s - stamps[0]) % 10_000_000 == 0 for s in stamps)  # on the 100 Hz control grid
    counts = _message_counts(tmp_path / "run")
    assert counts["/powertrain/joint_states"] == len(stamps) == 1702
    for topic in ("/clock", "/powertrain/battery", "/powertrain/odometry", "/powertrain/fuel", "/powertrain/ledger"):
        assert counts[topic] == 1702, (topic, counts)
    assert counts["/diagnostics"] == 18, counts  # 1 Hz of sim time: t = 0, 1, ..., 17 s
    for topic in ("/powertrain/torque_cmd", "/controller/target_speed", "/controller/demand"):
        assert counts[topic] == 1701, (topic, counts)  # one answer per state but the last
    # the summary table of the analysis was printed
    assert "ledger closure" in proc.stdout and "/powertrain/joint_states" in proc.stdout
    assert "100.0 %" in proc.stderr  # progress (non-tty: a line per 10 %)


def _joint_state_stamps(bag: Path) -> list[int]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    stamps = []
    for path in sorted(bag.glob("*.mcap")):
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, _, _, msg in reader.iter_decoded_messages(topics=["/powertrain/joint_states"]):
                stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
    return stamps


def _message_counts(bag: Path) -> dict[str, int]:
    from mcap.reader import make_reader

    counts: dict[str, int] = {}
    for path in bag.glob("*.mcap"):
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
            for cid, n in summary.statistics.channel_message_counts.items():
                topic = summary.channels[cid].topic
                counts[topic] = counts.get(topic, 0) + n
    return counts

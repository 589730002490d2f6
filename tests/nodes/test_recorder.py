"""The recorder as a separate process (its console script), fed by an isolated in-test publisher:
SIGTERM finishes a complete bag with exactly the published payloads; SIGKILL leaves a bag readable
up to the last chunk that repair completes; a full disk is logged, the node keeps running and
keeps what it wrote. Run isolated: ``python -m hybrid_sim.isolation python -m pytest tests/nodes``."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from hybrid_sim.interface import topics as T
from hybrid_sim.bag.metadata import INFINITE_NS, read_metadata_yaml
from hybrid_sim.bag.reader import iter_messages, read_bag_info
from hybrid_sim.bag.repair import repair_bag
from hybrid_sim.bag.msgdefs import shipped_type_hash

pytestmark = pytest.mark.ros

NS = 1_000_000_000
PERIOD_NS = 10_000_000


class Publisher:
    """In-test node publishing serialized JointState/Battery/Clock/regime like the simulator."""

    def __init__(self, context) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import BatteryState, JointState
        from std_msgs.msg import String

        from hybrid_sim.nodes import qos

        self.node = rclpy.create_node("recorder_test_publisher", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.JointState, self.BatteryState, self.Clock, self.String = JointState, BatteryState, Clock, String
        self.pubs = {
            T.JOINT_STATES: self.node.create_publisher(JointState, T.JOINT_STATES, qos.STATE),
            T.BATTERY: self.node.create_publisher(BatteryState, T.BATTERY, qos.STATE),
            T.CLOCK: self.node.create_publisher(Clock, T.CLOCK, qos.CLOCK),
            T.REGIME: self.node.create_publisher(String, T.REGIME, qos.LATCHED),
        }
        self.sent: list[tuple[str, bytes, int | None]] = []  # (topic, payload, stamp ns or None)

    def publish(self, topic: str, msg, stamp_ns: int | None) -> None:
        from rclpy.serialization import serialize_message

        data = serialize_message(msg)
        self.pubs[topic].publish(data)  # raw: the payload the recorder must store unchanged
        self.sent.append((topic, data, stamp_ns))

    def period(self, k: int) -> None:
        t = k * PERIOD_NS
        sec, nsec = divmod(t, NS)
        clock = self.Clock()
        clock.clock.sec, clock.clock.nanosec = sec, nsec
        self.publish(T.CLOCK, clock, t)
        battery = self.BatteryState()
        battery.header.stamp.sec, battery.header.stamp.nanosec = sec, nsec
        battery.voltage, battery.percentage, battery.current = 201.0 - 0.01 * k, 0.6, -5.0 + 0.1 * k
        self.publish(T.BATTERY, battery, t)
        js = self.JointState()
        js.header.stamp.sec, js.header.stamp.nanosec = sec, nsec
        js.name = list(T.JOINT_NAMES)
        js.position = [0.01 * k * i for i in range(5)]
        js.velocity = [float(k + i) for i in range(5)]
        js.effort = [1.0, 0.0, -2.0, 3.0, -4.0]
        self.publish(T.JOINT_STATES, js, t)

    def wait_for_subscribers(self, topics, timeout_s: float = 15.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if all(self.node.count_subscribers(t) >= 1 for t in topics):
                return
            self.executor.spin_once(timeout_sec=0.05)
        raise AssertionError(f"recorder did not subscribe to {topics} within {timeout_s} s")

    def run_periods(self, first: int, count: int, period_s: float = 0.01) -> None:
        for k in range(first, first + count):
            self.period(k)
            self.executor.spin_once(timeout_sec=0.0)
            time.sleep(period_s)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def publisher(rclpy_context):
    pub = Publisher(rclpy_context)
    yield pub
    pub.close()


def _recorder(start_process, bag_dir: Path, name: str, *extra: str, argv_prefix: list[str] | None = None):
    # the recorder's own module as a process (the console script `recorder` runs the same main())
    argv = [sys.executable, "-m", "hybrid_sim.nodes.recorder_node", "--ros-args", "-p", f"bag_dir:={bag_dir}", "-p", f"name:={name}",
            "-p", "chunk_duration_s:=0.2", "-p", "discovery_period_s:=0.1", *extra]
    return start_process((argv_prefix or []) + argv, name="recorder")


def _on_the_wire(data: bytes) -> bytes:
    """Fast DDS pads a serialized payload to a multiple of 4 bytes (zeros) between processes;
    rosbag2 records those bytes too. Everything else is stored unchanged."""
    return data + b"\x00" * (-len(data) % 4)


def _expected(sent, topics=None):
    return [(t, _on_the_wire(d)) for t, d, _ in sent if topics is None or t in topics]


def test_sigterm_finishes_a_complete_bag_with_the_published_payloads(start_process, publisher, tmp_path: Path) -> None:
    regime = publisher.String(data="ev")
    publisher.publish(T.REGIME, regime, None)  # latched: published before the recorder exists
    rec = _recorder(start_process, tmp_path, "term", "-p", "use_sim_time:=true")
    publisher.wait_for_subscribers([T.JOINT_STATES, T.BATTERY, T.CLOCK, T.REGIME])
    time.sleep(0.5)  # let the subscriptions match the publishers
    publisher.run_periods(0, 200)
    time.sleep(0.5)
    assert rec.stop(signal.SIGTERM, timeout_s=15) == 0, rec.log_path.read_text()
    bag = tmp_path / "term"
    assert (bag / "metadata.yaml").is_file(), rec.log_path.read_text()
    info = read_bag_info(bag)
    assert info.complete and info.profile == "ros2"
    read = list(iter_messages(bag))
    # exactly the published payloads, per topic in publication order (incl. the latched regime)
    for topic in (T.JOINT_STATES, T.BATTERY, T.CLOCK, T.REGIME):
        got = [(m.topic, m.data) for m in read if m.topic == topic]
        assert got == _expected(publisher.sent, {topic}), topic
    assert len(read) == len(publisher.sent) == 601
    # publish time = header stamp (clock field for /clock); log time = sim time (use_sim_time)
    stamps = {(t, _on_the_wire(d)): s for t, d, s in publisher.sent}
    for m in read:
        if m.topic != T.REGIME:
            assert m.publish_time_ns == stamps[(m.topic, m.data)]
        assert 0 <= m.log_time_ns <= 200 * PERIOD_NS  # sim time, not wall time (~1.8e18 ns)
    joint_logs = [m.log_time_ns for m in read if m.topic == T.JOINT_STATES]
    assert joint_logs == sorted(joint_logs) and joint_logs[-1] >= 150 * PERIOD_NS
    # metadata.yaml: counts, QoS as offered (transient-local regime), type hashes from the graph
    meta = read_metadata_yaml(bag)
    counts = {t.name: t.message_count for t in meta.topics}
    assert counts == {T.REGIME: 1, T.CLOCK: 200, T.BATTERY: 200, T.JOINT_STATES: 200}
    for topic in meta.topics:
        assert topic.type_description_hash == shipped_type_hash(topic.type)
        assert len(topic.offered_qos_profiles) == 1
        profile = topic.offered_qos_profiles[0]
        # as the graph reports it (and `ros2 bag record` stores it): history unknown, depth 0
        assert (profile.history, profile.depth) == ("unknown", 0)
        assert profile.deadline_ns == INFINITE_NS and profile.liveliness == "automatic"
        assert profile.reliability == "reliable"
        assert profile.durability == ("transient_local" if topic.name == T.REGIME else "volatile")
    assert meta.message_count == 601
    node = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert node["version"] == 9 and node["files"][0]["path"] == "term_0.mcap"
    log = rec.log_path.read_text()  # (NodeProcess.output() fails once the process is stopped)
    assert "bag closed: 601 messages" in log and "Traceback" not in log


def test_sigkill_leaves_a_bag_readable_to_the_last_chunk_and_repair_completes_it(start_process, publisher, tmp_path: Path) -> None:
    rec = _recorder(start_process, tmp_path, "killed")
    publisher.wait_for_subscribers([T.JOINT_STATES, T.BATTERY, T.CLOCK])
    time.sleep(0.5)
    publisher.run_periods(0, 150)
    phase_a = len(publisher.sent)
    time.sleep(2.0)  # idle: the recorder's wall-clock bound flushes the open chunk (≤ 0.3 s)
    publisher.run_periods(150, 30, period_s=0.002)
    rec.signal_group(signal.SIGKILL)
    rec.proc.wait(timeout=10)
    bag = tmp_path / "killed"
    assert not (bag / "metadata.yaml").exists()
    assert not read_bag_info(bag).complete
    kept = list(iter_messages(bag, allow_truncated=True))
    # everything up to the idle pause survived, and what survived is in publication order
    assert len(kept) >= phase_a
    for topic in (T.JOINT_STATES, T.BATTERY, T.CLOCK):
        got = [m.data for m in kept if m.topic == topic]
        sent = [d for t, d in _expected(publisher.sent, {topic})]
        assert got == sent[: len(got)]
        assert len(got) >= 150
    result = repair_bag(bag)
    assert result.messages == len(kept) and not result.was_complete
    info = read_bag_info(bag)
    assert info.complete and info.message_count == len(kept)
    assert read_metadata_yaml(bag).message_count == len(kept)
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        assert reader.message_count == len(kept)


def test_disk_full_is_logged_node_keeps_running_written_data_kept(start_process, publisher, tmp_path: Path) -> None:
    """The recorder writes into a 96 KiB tmpfs (own mount namespace); the files are read through
    /proc/<pid>/root while it runs."""
    if subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode != 0:
        pytest.fail("unshare -m is not available here (needs root): cannot build a small file system")
    mnt = tmp_path / "small"
    mnt.mkdir()
    prefix = ["unshare", "-m", "sh", "-c", f'mount -t tmpfs -o size=96k tmpfs "{mnt}" && exec "$@"', "sh"]
    rec = _recorder(start_process, mnt, "full", "-p", "compression:=none", argv_prefix=prefix)
    publisher.wait_for_subscribers([T.JOINT_STATES, T.BATTERY, T.CLOCK])
    time.sleep(0.5)
    publisher.run_periods(0, 400, period_s=0.003)  # ~200 kB uncompressed: more than fits
    time.sleep(0.5)
    out = rec.output()
    assert "disk full writing" in out and "the node keeps running" in out, out
    assert rec.returncode is None  # still alive
    assert publisher.node.count_subscribers(T.JOINT_STATES) >= 1
    seen_bag = Path(f"/proc/{rec.proc.pid}/root") / str(mnt).lstrip("/") / "full"
    kept = list(iter_messages(seen_bag, allow_truncated=True))
    assert 50 <= len(kept) < len(publisher.sent)
    got = [m.data for m in kept if m.topic == T.JOINT_STATES]
    assert got == [d for t, d in _expected(publisher.sent, {T.JOINT_STATES})][: len(got)]
    assert rec.stop(signal.SIGTERM, timeout_s=15) == 0
    assert "bag could not be finished" in rec.log_path.read_text()


def test_topics_regex_records_only_matching_topics_and_sigint_finishes(start_process, publisher, tmp_path: Path) -> None:
    rec = _recorder(start_process, tmp_path, "regex", "-p", "topics_regex:=/powertrain/.*")
    publisher.wait_for_subscribers([T.JOINT_STATES, T.BATTERY])  # found on the graph by regex
    time.sleep(0.5)
    publisher.run_periods(0, 50)
    time.sleep(0.3)
    assert publisher.node.count_subscribers(T.CLOCK) == 0
    assert rec.stop(signal.SIGINT, timeout_s=15) == 0  # SIGINT finishes the bag like SIGTERM
    assert (tmp_path / "regex" / "metadata.yaml").is_file() and read_bag_info(tmp_path / "regex").complete
    read = list(iter_messages(tmp_path / "regex"))
    assert {m.topic for m in read} == {T.JOINT_STATES, T.BATTERY}
    for topic in (T.JOINT_STATES, T.BATTERY):
        assert [m.data for m in read if m.topic == topic] == [d for _, d in _expected(publisher.sent, {topic})]


def test_bad_parameters_exit_2_with_a_clear_message(start_process, tmp_path: Path) -> None:
    (tmp_path / "taken").mkdir()
    rec = _recorder(start_process, tmp_path, "taken")
    assert rec.wait(timeout_s=20) == 2
    assert "already exists" in rec.log_path.read_text()
    rec = _recorder(start_process, tmp_path, "x", "-p", "chunk_duration_s:=3.0")
    assert rec.wait(timeout_s=20) == 2
    assert "chunk_duration_s must be in" in rec.log_path.read_text()
    rec = _recorder(start_process, tmp_path, "qd", "-p", "queue_depth:=0")
    assert rec.wait(timeout_s=20) == 2
    assert "queue_depth must be an integer >= 1, got 0" in rec.log_path.read_text()


def test_a_late_recorder_gets_the_run_record_and_writes_it_into_custom_data(start_process, rclpy_context,
                                                                          tmp_path: Path) -> None:
    """The run's record (vehicle, controller settings) is published once, latched, before the recorder
    exists: the recorder still records it, once per topic, and copies it into custom_data at the stop."""
    import rclpy
    from rclpy.duration import Duration
    from std_msgs.msg import String

    from hybrid_sim.bag.record import CONTROLLER_KEY, VEHICLE_KEY, VEHICLE_YAML_KEY
    from hybrid_sim.control.controller import ControllerSettings
    from hybrid_sim.control.energy import EnergyParams
    from hybrid_sim.interface.encoder import Encoder
    from hybrid_sim.interface.messages import controller_record, vehicle_record
    from hybrid_sim.model import load_params
    from hybrid_sim.model.params import params_from_mapping
    from hybrid_sim.nodes import qos
    from hybrid_sim.safe_yaml import load_yaml

    params = load_params("prius_gen4", overrides={"vehicle.mass_kg": 1600.0})
    settings = ControllerSettings(energy=EnergyParams(strategy="ecms"))
    enc = Encoder(params)
    node = rclpy.create_node("record_test_publisher", context=rclpy_context)
    try:
        pubs = {topic: node.create_publisher(String, topic, qos.RECORD) for topic in T.RECORD_TOPICS}
        for topic, data in enc.record_payloads(settings):
            pubs[topic].publish(data)
        rec = _recorder(start_process, tmp_path, "late")
        deadline = time.monotonic() + 30.0
        while "recording to" not in rec.output():  # set up (a stop before would leave no bag to finish)
            assert time.monotonic() < deadline, rec.output()
            time.sleep(0.05)
        for pub in pubs.values():  # the late reader acknowledged the sample it was given on joining
            while not (pub.get_subscription_count() >= 1 and pub.wait_for_all_acked(Duration(seconds=1))):
                assert time.monotonic() < deadline, rec.output()
        assert rec.stop(signal.SIGTERM, timeout_s=15) == 0, rec.log_path.read_text()
    finally:
        node.destroy_node()
    bag = tmp_path / "late"
    counts = {t.name: t.message_count for t in read_metadata_yaml(bag).topics}
    assert {topic: counts.get(topic) for topic in T.RECORD_TOPICS} == {T.VEHICLE: 1, T.CONTROLLER_CONFIG: 1}
    custom = read_metadata_yaml(bag).custom_data
    assert custom[VEHICLE_KEY] == "prius_gen4"
    assert custom[VEHICLE_YAML_KEY] == vehicle_record(params)
    assert custom[CONTROLLER_KEY] == controller_record(settings)
    rebuilt = params_from_mapping(load_yaml(custom[VEHICLE_YAML_KEY]), source_path=params.source_path)
    assert rebuilt == params and rebuilt.vehicle.mass_kg == 1600.0  # the overridden set, not the file's

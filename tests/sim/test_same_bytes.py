"""Headless is the lockstep graph, byte for byte: a headless run and the lockstep ROS graph
(powertrain, controller, recorder as separate isolated processes), on the same cycle, vehicle and
start, give identical message payloads on every powertrain and controller topic, the run's record
(vehicle and controller settings, once) included. The recorder is matched on every topic before
t = 0 (the start handshake), so the bag holds every message; its metadata.yaml records the run, and
``analyze`` takes the vehicle and the strategy from that record."""

from __future__ import annotations

import signal
import sys
from collections import defaultdict
from pathlib import Path

import pytest

from hybrid_sim.analysis import analyze_bag
from hybrid_sim.bag.metadata import read_metadata_yaml
from hybrid_sim.bag.record import CONTROLLER_KEY, VEHICLE_KEY, VEHICLE_YAML_KEY
from hybrid_sim.bag.watch import wait_until_quiet
from hybrid_sim.bag.reader import iter_messages
from hybrid_sim.interface.decoder import string_data
from hybrid_sim.interface import topics
from hybrid_sim.sim.headless import RECORDED_TOPICS, run_headless

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
CYCLE = REPO / "tests" / "analysis" / "data" / "sample_cycle.csv"  # 10.3 s: launch, power split, braking
VEHICLE = "prius_gen4"
SOC0 = 0.6


def _main(module: str) -> list[str]:
    return [sys.executable, "-c", f"import sys; from {module} import main; sys.exit(main())"]


def test_headless_and_lockstep_graph_write_the_same_payloads(tmp_path, start_process, ros_isolated):
    headless: dict[str, list[bytes]] = defaultdict(list)
    result = run_headless(VEHICLE, CYCLE, soc0=SOC0, sink=lambda topic, _stamp, data: headless[topic].append(data))
    assert {"EV_LAUNCH", "POWER_SPLIT"} <= set(result.regimes)

    common = ["--ros-args", "-p", f"vehicle:={VEHICLE}"]
    rec = start_process([*_main("hybrid_sim.nodes.recorder_node"), "--ros-args", "-p", f"bag_dir:={tmp_path}",
                         "-p", "name:=graph", "-p", "use_sim_time:=true", "-p", "discovery_period_s:=0.1"],
                        name="recorder")
    pt = start_process([*_main("hybrid_sim.nodes.powertrain_node"), *common, "-p", "mode:=lockstep",
                        "-p", f"initial_soc:={SOC0}", "-p", "lockstep_start_subscribers:=2",
                        "-p", "lockstep_start_recorders:=1", "-p", "lockstep_timeout_s:=60.0"], name="powertrain")
    ctl = start_process([*_main("hybrid_sim.nodes.controller_node"), *common, "-p", f"cycle:={CYCLE}",
                         "-p", f"soc_target:={SOC0}", "-p", "exit_when_done:=true", "-p", "start_subscribers:=1"],
                        name="controller")  # wall-clock timers: its start handshake runs before sim time does
    assert ctl.wait(300.0) == 0, ctl.output()
    wait_until_quiet(tmp_path / "graph", quiet_s=1.5, limit_s=120.0)
    assert pt.stop(signal.SIGINT, timeout_s=20) == 0, pt.output()
    assert rec.stop(signal.SIGINT, timeout_s=20) == 0, rec.output()

    graph: dict[str, list[bytes]] = defaultdict(list)
    for m in iter_messages(tmp_path / "graph", decode=False):
        graph[m.topic].append(m.data)
    assert set(RECORDED_TOPICS) == set(topics.TOPIC_TYPES)
    for topic in RECORDED_TOPICS:
        want, got = headless[topic], graph[topic]
        assert want, topic
        # the powertrain publishes one more state, the answer to the controller's last command
        state_topic = topic.startswith("/powertrain/") and topic not in (topics.TORQUE_CMD, *topics.RECORD_TOPICS)
        extra = 1 if state_topic or topic == topics.CLOCK else 0
        assert len(got) == len(want) + extra, (topic, len(got), len(want))
        first_difference = next((i for i, (a, b) in enumerate(zip(got, want)) if a != b), None)
        assert first_difference is None, f"{topic}: message {first_difference} differs"
    for topic in topics.RECORD_TOPICS:
        assert len(graph[topic]) == 1, topic

    custom = read_metadata_yaml(tmp_path / "graph").custom_data
    assert custom[VEHICLE_KEY] == VEHICLE
    assert custom[VEHICLE_YAML_KEY] == string_data(headless[topics.VEHICLE][0])
    assert custom[CONTROLLER_KEY] == string_data(headless[topics.CONTROLLER_CONFIG][0])
    res = analyze_bag(tmp_path / "graph")
    assert (res.vehicle, res.vehicle_source, res.gear_ratio_source) == (VEHICLE, "bag record", "bag record")
    assert (res.strategy, res.soc_target) == ("rule", SOC0)

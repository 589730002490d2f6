"""The composed deployment (``python -m hybrid_sim.nodes.composed``: powertrain + controller in one
process, one EventsExecutor), isolated: a lockstep run over a short UDDS window gives exactly the
headless command sequence with either transport between the two nodes and exits 0 when the cycle
is done; with the direct transport the topics are still published, the powertrain's services work
and SIGINT ends it cleanly; bad parameters exit 2 with one line."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from hybrid_sim.cycles import load_cycle

pytestmark = pytest.mark.ros

WINDOW_S = 15.0  # UDDS 0-15 s: EV launch with the engine held, the first acceleration


def composed_argv(transport: str = "direct", **params) -> list[str]:
    argv = [sys.executable, "-m", "hybrid_sim.nodes.composed", "--transport", transport, "--ros-args"]
    for key, value in params.items():
        node, name = key.split("__", 1)
        argv += ["-p", f"{node}:{name}:={value}"]
    return argv


@pytest.mark.parametrize("transport", ["direct", "dds"])
def test_composed_lockstep_equals_headless(start_process, tmp_path: Path, transport: str) -> None:
    from hybrid_sim.sim.headless import run_headless

    c = load_cycle("udds").window(0.0, WINDOW_S)
    cycle = tmp_path / "window.csv"
    cycle.write_text("time_s,speed_mps\n" + "".join(f"{float(t)!r},{float(v)!r}\n" for t, v in zip(c.time_s, c.speed_mps)))
    log = tmp_path / "commands.csv"
    proc = start_process(composed_argv(transport, powertrain__mode="lockstep", powertrain__vehicle="prius_gen2",
                                       powertrain__lockstep_start_subscribers=1, powertrain__lockstep_timeout_s=10.0,
                                       controller__vehicle="prius_gen2", controller__cycle=str(cycle),
                                       controller__command_log=str(log), controller__progress_period_s=0.0),
                         name="composed")
    rc = proc.wait(timeout_s=180.0)
    assert rc == 0, proc.output()[-3000:]
    ros = []
    for line in log.read_text().splitlines():
        stamp, *eff = line.split(",")
        ros.append((int(stamp), tuple(float(e) for e in eff)))
    headless = run_headless("prius_gen2", load_cycle(cycle))
    assert len(ros) == len(headless.commands) == int(WINDOW_S * 100) + 1
    first_diff = next((k for k, (a, b) in enumerate(zip(ros, headless.commands)) if a != b), None)
    assert first_diff is None, f"first difference at period {first_diff}: {ros[first_diff]} vs {headless.commands[first_diff]}"


def test_composed_bad_parameter_exits_2(start_process, tmp_path: Path) -> None:
    proc = start_process(composed_argv(powertrain__mode="sideways"), name="composed_bad")
    rc = proc.wait(timeout_s=60.0)
    out = proc.output()
    assert rc == 2, out[-2000:]
    assert "invalid parameters" in out and "mode" in out


def test_direct_transport_publishes_the_graph_and_serves_pause_step_and_sigint(start_process, rclpy_context) -> None:
    import signal
    import time

    import rclpy
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import JointState
    from std_srvs.srv import SetBool, Trigger

    from hybrid_sim.interface import topics
    from hybrid_sim.nodes import qos

    node = rclpy.create_node("composed_test_client", context=rclpy_context)
    executor = EventsExecutor(context=rclpy_context)
    executor.add_node(node)
    stamps: list[int] = []
    commands: list[int] = []
    ns = lambda m: m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec  # noqa: E731
    node.create_subscription(JointState, topics.JOINT_STATES, lambda m: stamps.append(ns(m)), qos.STATE)
    node.create_subscription(JointState, topics.TORQUE_CMD, lambda m: commands.append(ns(m)), qos.COMMAND)
    from hybrid_sim.bag.msgdefs import message_class

    for topic in (topics.CLOCK, topics.BATTERY, topics.ODOMETRY, topics.FUEL, topics.LEDGER, topics.DIAGNOSTICS,
                  topics.REGIME, topics.TARGET_SPEED, topics.DEMAND):
        # like a recorder: the handshake (lockstep_start_recorders, the controller's start_subscribers)
        # waits for a reader on every topic
        node.create_subscription(message_class(topics.TOPIC_TYPES[topic]), topic, lambda m: None,
                                 {topics.CLOCK: qos.CLOCK, topics.REGIME: qos.LATCHED}.get(topic, qos.STATE), raw=True)
    pause = node.create_client(SetBool, "/powertrain/pause")
    step = node.create_client(Trigger, "/powertrain/step")

    def spin_until(predicate, timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and not predicate():
            executor.spin_once(timeout_sec=0.01)
        return predicate()

    def call(client, request):
        assert client.wait_for_service(timeout_sec=30.0)
        future = client.call_async(request)
        assert spin_until(future.done, 10.0)
        return future.result()

    try:
        # the whole UDDS: it cannot finish during the test; the handshake waits for this client
        proc = start_process(composed_argv("direct", powertrain__mode="lockstep", powertrain__lockstep_start_recorders=1,
                                           controller__cycle="udds", controller__progress_period_s=0.0,
                                           controller__start_subscribers=1),
                             name="composed_direct")
        assert spin_until(lambda: len(stamps) > 50 or proc.returncode is not None, 60.0), proc.output()[-3000:]
        assert stamps[0] == 0 and commands[0] == 0  # the handshake waited for this client: nothing missed
        assert call(pause, SetBool.Request(data=True)).success
        spin_until(lambda: False, 0.3)
        frozen = stamps[-1]
        spin_until(lambda: False, 0.3)
        assert stamps[-1] == frozen  # paused: sim time stands still
        assert call(step, Trigger.Request()).success
        assert spin_until(lambda: stamps[-1] == frozen + 10_000_000, 5.0)
        assert call(pause, SetBool.Request(data=False)).success
        assert spin_until(lambda: stamps[-1] > frozen + 50 * 10_000_000, 10.0)
        # every state was published once, in order, and every command answers a state
        assert all(b - a == 10_000_000 for a, b in zip(stamps, stamps[1:])), "a state was skipped or repeated"
        assert commands == stamps[:len(commands)] and len(commands) >= len(stamps) - 1  # one answer per state
        proc.proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout_s=30.0) == 0, proc.output()[-3000:]
        assert "Traceback" not in proc.output()
    finally:
        executor.shutdown()
        node.destroy_node()


def test_composed_record_writes_the_headless_bytes_and_a_complete_bag(start_process, tmp_path: Path) -> None:
    """``--record``: the recorder in the process writes the encoder's bytes (no DDS hop, nobody
    else reads the topics so none goes over DDS): every payload equals the headless run's, period
    for period, and the loss accounting finds the bag complete."""
    from collections import defaultdict

    from hybrid_sim.bag.loss import missing_messages
    from hybrid_sim.bag.reader import iter_messages
    from hybrid_sim.interface import topics
    from hybrid_sim.sim.headless import run_headless

    c = load_cycle("udds").window(0.0, WINDOW_S)
    cycle = tmp_path / "window.csv"
    cycle.write_text("time_s,speed_mps\n" + "".join(f"{float(t)!r},{float(v)!r}\n" for t, v in zip(c.time_s, c.speed_mps)))
    argv = composed_argv("direct", powertrain__mode="lockstep", powertrain__vehicle="prius_gen2",
                         powertrain__lockstep_start_subscribers=0, powertrain__lockstep_timeout_s=10.0,
                         controller__vehicle="prius_gen2", controller__cycle=str(cycle),
                         controller__progress_period_s=0.0, recorder__bag_dir=str(tmp_path), recorder__name="bag")
    argv.insert(argv.index("--ros-args"), "--record")
    proc = start_process(argv, name="composed_record")
    assert proc.wait(timeout_s=180.0) == 0, proc.output()[-3000:]
    assert "Traceback" not in proc.output()
    bag = tmp_path / "bag"
    assert missing_messages(bag) == {}, "the loss accounting found the in-process bag incomplete"

    recorded: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
    for m in iter_messages(bag, decode=False):
        recorded[m.topic].append((m.publish_time_ns, bytes(m.data)))
    headless: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
    run_headless("prius_gen2", load_cycle(cycle), sink=lambda topic, stamp, data: headless[topic].append((stamp, bytes(data))))
    last_ns = recorded[topics.TORQUE_CMD][-1][0]  # the run ends with the command of the cycle's last state
    periods = int(WINDOW_S * 100) + 1
    assert len(recorded[topics.JOINT_STATES]) >= periods
    # /diagnostics carries each runner's own loop statistics (docs/topics.md); everything else is the same bytes
    unstamped = (topics.REGIME, *topics.RECORD_TOPICS)  # Strings: their publish time is the receive time
    for topic in sorted(set(headless) | set(recorded)):
        if topic == topics.DIAGNOSTICS:
            continue
        mine = [x for x in recorded[topic] if topic in unstamped or x[0] <= last_ns]
        theirs = [x for x in headless[topic] if topic in unstamped or x[0] <= last_ns]
        if topic in unstamped:
            mine, theirs = [d for _, d in mine], [d for _, d in theirs]
        assert len(mine) == len(theirs), f"{topic}: {len(mine)} recorded vs {len(theirs)} headless"
        first = next((k for k, (a, b) in enumerate(zip(mine, theirs)) if a != b), None)
        assert first is None, f"{topic}: message {first} differs from the headless run's"
    assert len(recorded[topics.DIAGNOSTICS]) == len(headless[topics.DIAGNOSTICS]) > 0
    assert [len(recorded[topic]) for topic in topics.RECORD_TOPICS] == [1, 1]
    from hybrid_sim.analysis import analyze_bag

    res = analyze_bag(bag)
    assert (res.vehicle, res.vehicle_source, res.strategy) == ("prius_gen2", "bag record", "rule")

"""The powertrain node as a separate process (its console script), talked to over topics from an
isolated in-test rclpy node: lockstep equals the offline model, realtime rate, bad commands,
command timeout, services, parameter validation, clean shutdown on SIGINT/SIGTERM."""

from __future__ import annotations

import math
import signal
import statistics
import time
from pathlib import Path

import pytest

from hybrid_sim.interface import topics
from hybrid_sim.interface.messages import stamp
from hybrid_sim.model import Command, Powertrain, load_params

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
NS = 1_000_000_000
PERIOD_NS = 10_000_000  # 100 Hz default publish rate


class Client:
    """An in-test node: publishes torque commands, records joint_states and loop diagnostics."""

    def __init__(self, context) -> None:
        import rclpy
        from rclpy.experimental import EventsExecutor
        from sensor_msgs.msg import JointState
        from diagnostic_msgs.msg import DiagnosticArray

        from hybrid_sim.nodes import qos

        self.JointState = JointState
        self.node = rclpy.create_node("powertrain_test_client", context=context)
        self.executor = EventsExecutor(context=context)
        self.executor.add_node(self.node)
        self.pub = self.node.create_publisher(JointState, topics.TORQUE_CMD, qos.COMMAND)
        self.states: list[dict] = []
        self.diags: dict[int, dict[str, str]] = {}
        self.node.create_subscription(JointState, topics.JOINT_STATES, self._on_state, qos.STATE)
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag, qos.STATE)
        from sensor_msgs.msg import BatteryState

        self.batteries: list[int] = []  # stamps; a lockstep powertrain waits for a battery subscriber too
        self.node.create_subscription(BatteryState, topics.BATTERY, lambda m: self.batteries.append(
            m.header.stamp.sec * NS + m.header.stamp.nanosec), qos.STATE)

    def _on_state(self, msg) -> None:
        self.states.append({
            "stamp_ns": msg.header.stamp.sec * NS + msg.header.stamp.nanosec,
            "name": list(msg.name), "position": list(msg.position), "velocity": list(msg.velocity),
            "effort": list(msg.effort), "wall": time.monotonic(),
        })

    def _on_diag(self, msg) -> None:
        t = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
        for status in msg.status:
            if status.name == "powertrain/loop":
                self.diags[t] = {kv.key: kv.value for kv in status.values}
            elif status.name == "powertrain/limits":
                self.diags.setdefault(t, {}).update({"limits." + kv.key: kv.value for kv in status.values})

    def spin_until(self, predicate, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return bool(predicate())

    def command(self, names, efforts, stamp_ns: int) -> None:
        msg = self.JointState()
        s = stamp(stamp_ns)
        msg.header.stamp.sec, msg.header.stamp.nanosec = s["sec"], s["nanosec"]
        msg.name = list(names)
        msg.effort = [float(e) for e in efforts]
        self.pub.publish(msg)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def client(rclpy_context):
    c = Client(rclpy_context)
    yield c
    c.close()


POWERTRAIN: list[str] = []  # path of the console script, set by the autouse fixture below


@pytest.fixture(autouse=True)
def _powertrain_executable(find_executable) -> None:
    if not POWERTRAIN:
        POWERTRAIN.append(find_executable("powertrain"))


def powertrain_argv(**params) -> list[str]:
    """The powertrain with ``params``; /diagnostics at every period unless given (these tests read the
    loop statistics of each period)."""
    argv = [POWERTRAIN[0], "--ros-args"]
    params.setdefault("diagnostics_rate_hz", 100.0)
    for key, value in params.items():
        argv += ["-p", f"{key}:={value}"]
    return argv


def _wait_state(client: Client, stamp_ns: int, proc, timeout_s: float = 10.0) -> dict:
    ok = client.spin_until(lambda: any(s["stamp_ns"] == stamp_ns for s in client.states) or proc.returncode is not None,
                           timeout_s)
    assert proc.returncode is None, f"powertrain exited {proc.returncode}:\n{proc.output()[-3000:]}"
    assert ok, f"no joint_states at {stamp_ns / NS} s within {timeout_s} s; got {[s['stamp_ns'] for s in client.states[-5:]]}"
    return next(s for s in client.states if s["stamp_ns"] == stamp_ns)


def _wait_command_path(client: Client, proc) -> None:
    """Wait until the node's torque_cmd subscription has matched this client's publisher.

    A lockstep node with a short lockstep_timeout_s would otherwise time out on the first
    command, sent while discovery of the command topic is still going on, and count it stale."""
    ok = client.spin_until(lambda: client.pub.get_subscription_count() >= 1 or proc.returncode is not None, 20.0)
    assert proc.returncode is None and ok, f"torque_cmd never matched:\n{proc.output()[-3000:]}"


def mg2_profile(k: int) -> float:
    return 120.0 + 80.0 * math.sin(0.15 * k)


def test_lockstep_joint_velocities_match_offline_model(client, start_process) -> None:
    periods = 60
    argv = powertrain_argv(lockstep_timeout_s=10.0, lockstep_start_subscribers=1)
    argv[2:2] = ["--params-file", str(REPO / "config" / "prius_gen2.yaml")]  # -p after it overrides
    proc = start_process(argv, name="powertrain")
    received = []
    for k in range(periods):
        state = _wait_state(client, k * PERIOD_NS, proc, timeout_s=20.0 if k == 0 else 5.0)
        received.append(state)
        client.command(["mg2", "engine", "mg1"], [mg2_profile(k), 0.0, 0.0], k * PERIOD_NS)
    last = _wait_state(client, periods * PERIOD_NS, proc)
    received.append(last)
    assert received[0]["name"] == list(topics.JOINT_NAMES)
    # battery comes with every state, same stamp, published before joint_states
    assert client.batteries[: periods + 1] == [k * PERIOD_NS for k in range(periods + 1)]

    pt = Powertrain(load_params("prius_gen2"), dt_s=1e-3)
    offline = [pt.reset(speed_mps=0.0, soc=0.6)]
    for k in range(periods):
        cmd = Command(engine_nm=0.0, mg1_nm=0.0, mg2_nm=mg2_profile(k), brake_nm=0.0, mg1_lock=False)
        for _ in range(10):
            s = pt.step(cmd)
        offline.append(s)
    worst = 0.0
    for live, ref in zip(received, offline):
        ref_v = [ref.omega_engine, ref.omega_planet, ref.omega_mg1, ref.omega_mg2, ref.omega_wheel]
        worst = max(worst, max(abs(a - b) for a, b in zip(live["velocity"], ref_v)))
    assert worst <= 1e-9, f"largest velocity difference {worst} rad/s"
    assert received[-1]["velocity"][3] > 5.0  # MG2 really accelerated the car
    assert received[-1]["effort"][3] == pytest.approx(mg2_profile(periods - 1))
    diag = client.diags[periods * PERIOD_NS]
    assert diag["lockstep_timeouts"] == "0" and diag["rejected_commands"] == "0"
    assert diag["steps"] == str(periods * 10)


def test_realtime_publishes_at_publish_rate_without_overruns(client, start_process) -> None:
    proc = start_process(powertrain_argv(mode="realtime", cmd_timeout_s=0.0), name="powertrain")
    assert client.spin_until(lambda: len(client.states) > 5 or proc.returncode is not None, 20.0), proc.output()
    client.states.clear()
    t0 = time.monotonic()
    client.spin_until(lambda: False, 2.0)
    states = [s for s in client.states if s["wall"] >= t0]
    assert proc.returncode is None, proc.output()
    n = len(states)
    sim = (states[-1]["stamp_ns"] - states[0]["stamp_ns"]) / NS
    # simulated s per wall s: the least-squares slope over every state of the window, which one late
    # receipt (a loaded host's scheduling) moves little, unlike the first and last receipts' ratio
    pace = statistics.linear_regression([s["wall"] for s in states], [s["stamp_ns"] / NS for s in states]).slope
    rate = (n - 1) / sim * pace
    assert 80.0 <= rate <= 120.0, f"{rate:.1f} Hz"
    assert pace == pytest.approx(1.0, rel=0.1)
    stamps = [s["stamp_ns"] for s in states]
    assert all(b - a == PERIOD_NS for a, b in zip(stamps, stamps[1:])), "a period was skipped"
    last = client.diags[max(client.diags)]
    assert last["mode"] == "realtime"
    overruns = int(last["overruns"])
    lines = [line for line in proc.output().splitlines() if "overrun" in line]
    # whether the node overruns depends on the machine's load (benchmarks/bench_realtime.py measures
    # it); what it must do is report every overrun (warning and diagnostics agree) and catch up
    # (checked above: rate, sim/wall ratio, no period skipped)
    assert bool(overruns) == bool(lines), (last, lines)
    if lines:
        warned = max(int(line.rsplit("(", 1)[1].split()[0]) for line in lines)
        assert warned <= overruns, (warned, overruns)


BAD_COMMANDS = [
    ("nan", ["mg2"], [float("nan")], "not finite"),
    ("inf", ["mg2", "mg1"], [float("inf"), 0.0], "not finite"),
    ("unknown name", ["mg3"], [10.0], "unknown name 'mg3'"),
    ("length mismatch", ["mg2", "mg1"], [10.0], "length mismatch"),
    ("duplicate", ["mg2", "mg2"], [10.0, 20.0], "twice"),
    ("negative brake", ["brake"], [-5.0], "brake must be >= 0"),
]


def test_bad_commands_are_rejected_and_last_good_command_kept(client, start_process) -> None:
    proc = start_process(powertrain_argv(mode="lockstep", lockstep_timeout_s=0.3, cmd_timeout_s=5.0), name="powertrain")
    good_mg2 = 90.0
    _wait_state(client, 0, proc, timeout_s=20.0)
    _wait_command_path(client, proc)
    client.command(["mg2"], [good_mg2], 0)
    t = PERIOD_NS
    first = _wait_state(client, t, proc)
    assert first["effort"][3] == pytest.approx(good_mg2), (first, client.diags.get(t))  # the good command landed
    rejected = 0
    for label, names, efforts, words in BAD_COMMANDS:
        client.command(names, efforts, t)
        state = _wait_state(client, t + PERIOD_NS, proc)  # comes after lockstep_timeout_s
        rejected += 1
        diag = client.diags[t + PERIOD_NS]
        assert diag["rejected_commands"] == str(rejected), (label, diag)
        assert words in diag["last_problem"], (label, diag["last_problem"])
        assert "last good command kept" in diag["last_problem"]
        assert state["effort"][3] == pytest.approx(good_mg2), label  # held command applied
        assert all(math.isfinite(v) for v in state["velocity"] + state["position"] + state["effort"]), label
        t += PERIOD_NS
    # stale and zero stamps do not answer the state: ignored, counted, the node waits / times out
    for label, stale_stamp in (("stale", t - PERIOD_NS), ("zero", 0)):
        client.command(["mg2"], [500.0], stale_stamp)
        state = _wait_state(client, t + PERIOD_NS, proc)
        diag = client.diags[t + PERIOD_NS]
        assert "stale stamp" in diag["last_problem"], (label, diag)
        assert state["effort"][3] == pytest.approx(good_mg2), label
        t += PERIOD_NS
    assert client.diags[t]["stale_commands"] == "2"
    assert int(client.diags[t]["lockstep_timeouts"]) == len(BAD_COMMANDS) + 2
    assert "torque command rejected" in proc.output()  # the throttled warning names the problem


def test_silence_beyond_cmd_timeout_enters_safe_state(client, start_process) -> None:
    proc = start_process(powertrain_argv(mode="lockstep", lockstep_timeout_s=0.05, cmd_timeout_s=0.1), name="powertrain")
    _wait_state(client, 0, proc, timeout_s=20.0)
    _wait_command_path(client, proc)
    for k in range(20):  # drive off with MG2 and a fuelled-engine request
        client.command(["mg2", "engine"], [150.0, 50.0], k * PERIOD_NS)
        _wait_state(client, (k + 1) * PERIOD_NS, proc)
    assert client.diags[20 * PERIOD_NS]["safe_state"] == "false"
    # a command that arrived after the 0.05 s lockstep timeout on a loaded machine is stale and not
    # applied: measure the silence from the state that answered the last accepted command
    accepted = int(client.diags[20 * PERIOD_NS]["accepted_commands"])
    assert accepted >= 15, client.diags[20 * PERIOD_NS]
    t_last = min(t for t, d in client.diags.items() if d.get("accepted_commands") == str(accepted))
    # silence: the node advances on lockstep timeouts; after 0.1 s of sim time -> safe state
    end = t_last + 15 * PERIOD_NS
    state = _wait_state(client, end, proc, timeout_s=10.0)
    diag = client.diags[end]
    assert diag["safe_state"] == "true" and diag["cmd_timeouts"] == "1", diag
    assert state["effort"][0] == 0.0 or float(diag["limits.engine_nm"]) <= 0.0  # fuel cut: no positive engine torque
    assert float(diag["limits.mg1_nm"]) == 0.0 and float(diag["limits.mg2_nm"]) == 0.0
    assert float(diag["limits.brake_nm"]) == 0.0  # rolling: no brake
    assert all(math.isfinite(v) for v in state["velocity"])
    # the safe state starts in the first period after cmd_timeout_s of silence, not before
    safe_since = min(t for t, d in client.diags.items() if d.get("safe_state") == "true")
    assert safe_since - t_last == 11 * PERIOD_NS
    assert "safe state" in proc.output()


def test_safe_state_holds_a_stopped_car_with_the_brake(client, start_process) -> None:
    proc = start_process(powertrain_argv(mode="realtime", cmd_timeout_s=0.05), name="powertrain")
    assert client.spin_until(lambda: any(d.get("safe_state") == "true" for d in client.diags.values())
                             or proc.returncode is not None, 20.0), proc.output()
    # the period that starts more than 0.05 s after the last command (none: t = 0) is integrated in
    # the safe state: it starts at 0.06 s, the first state showing it is stamped 0.07 s (in realtime
    # the node does not wait for this client, which may miss the first states: check what it got)
    assert all((d.get("safe_state") == "true") == (t >= 7 * PERIOD_NS) for t, d in client.diags.items() if "safe_state" in d)
    t = min(t for t, d in client.diags.items() if d.get("safe_state") == "true")
    assert float(client.diags[t]["limits.brake_nm"]) > 0.0
    assert client.diags[t]["limits.wheel_held"] == "true"


def test_realtime_zero_stamp_is_taken_as_now_and_stale_stamp_rejected(client, start_process) -> None:
    proc = start_process(powertrain_argv(mode="realtime", cmd_timeout_s=0.5), name="powertrain")
    assert client.spin_until(lambda: len(client.states) > 60 or proc.returncode is not None, 20.0), proc.output()
    client.command(["mg2"], [100.0], 0)  # zero stamp: accepted as now, warned once
    assert client.spin_until(lambda: client.states[-1]["effort"][3] == pytest.approx(100.0), 5.0)
    now = client.states[-1]["stamp_ns"]
    client.command(["mg2"], [300.0], max(now - 2 * NS, 1))  # older than cmd_timeout_s: stale
    n = len(client.states)
    client.spin_until(lambda: len(client.states) > n + 20, 5.0)
    assert all(s["effort"][3] == pytest.approx(100.0) for s in client.states[n:])
    last = client.diags[max(client.diags)]
    assert last["stale_commands"] == "1" and last["accepted_commands"] == "1", last
    assert proc.output().count("zero stamp") == 1


def test_services_pause_step_reset(client, start_process, rclpy_context) -> None:
    from std_srvs.srv import SetBool, Trigger

    proc = start_process(powertrain_argv(mode="realtime", cmd_timeout_s=0.0, initial_speed_mps=5.0), name="powertrain")
    pause = client.node.create_client(SetBool, "/powertrain/pause")
    step = client.node.create_client(Trigger, "/powertrain/step")
    reset = client.node.create_client(Trigger, "/powertrain/reset")

    def call(cli, request):
        assert cli.wait_for_service(timeout_sec=20.0), proc.output()
        future = cli.call_async(request)
        assert client.spin_until(future.done, 10.0)
        return future.result()

    assert client.spin_until(lambda: len(client.states) > 10, 20.0), proc.output()
    assert not call(step, Trigger.Request()).success  # not paused
    assert call(pause, SetBool.Request(data=True)).success
    client.spin_until(lambda: False, 0.2)
    frozen = client.states[-1]["stamp_ns"]
    client.spin_until(lambda: False, 0.3)
    assert client.states[-1]["stamp_ns"] == frozen  # paused: sim time stands still
    assert call(step, Trigger.Request()).success
    assert client.spin_until(lambda: client.states[-1]["stamp_ns"] == frozen + PERIOD_NS, 5.0)
    wheel_before = client.states[-1]["velocity"][4]
    wheel0 = 5.0 / load_params("prius_gen2").vehicle.wheel_radius_m
    assert wheel_before < wheel0 - 1e-6  # coasting has slowed the car
    assert call(reset, Trigger.Request()).success
    # the reset state gets the next period's stamp (sim time never repeats or runs backwards)
    assert client.spin_until(lambda: client.states[-1]["stamp_ns"] == frozen + 2 * PERIOD_NS, 5.0)
    assert client.states[-1]["velocity"][4] == pytest.approx(wheel0, abs=1e-9)
    assert call(pause, SetBool.Request(data=False)).success
    assert client.spin_until(lambda: client.states[-1]["stamp_ns"] > frozen + 6 * PERIOD_NS, 5.0)
    stamps = [s["stamp_ns"] for s in client.states]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert client.diags[max(client.diags)]["resets"] == "1"


@pytest.mark.parametrize("params, words", [
    ({"publish_rate_hz": 300}, "publish_rate_hz = 300 must divide rate_hz = 1000"),
    ({"mode": "fast"}, "mode = 'fast' must be one of"),
    ({"vehicle": "prius_gen9"}, "vehicle = 'prius_gen9'"),
    ({"rate_hz": "1000.5"}, "rate_hz"),
    ({"realtime_cpu": 4000}, "realtime_cpu = '4000': CPU [4000] not available to this process"),
    ({"realtime_priority": 120}, "realtime_priority"),
])
def test_invalid_parameters_stop_the_node_with_a_clear_error(start_process, params, words) -> None:
    proc = start_process(powertrain_argv(**params), name="powertrain")
    assert proc.wait(timeout_s=30.0) == 2, proc.output()
    assert words in proc.output()


def test_realtime_parameters_schedule_the_loop_thread(client, start_process) -> None:
    """realtime_priority / realtime_cpu reach the loop thread (seen from outside the process), or,
    where the OS refuses them, the node exits 2 naming the parameter."""
    import os

    cpu = min(os.sched_getaffinity(0))
    proc = start_process(powertrain_argv(mode="realtime", realtime_priority=10, realtime_cpu=cpu),
                         name="powertrain")
    started = client.spin_until(lambda: len(client.states) > 3 or proc.returncode is not None, 20.0)
    if proc.returncode is not None:  # an unprivileged user: refused by name
        assert proc.returncode == 2 and "realtime_priority 10: SCHED_FIFO refused" in proc.output(), proc.output()
        return
    assert started, proc.output()
    assert f"loop thread: CPU affinity [{cpu}], SCHED_FIFO priority 10" in proc.output()
    pid = proc.proc.pid  # the loop runs in the main thread, whose thread id is the pid
    assert os.sched_getscheduler(pid) == os.SCHED_FIFO and os.sched_getparam(pid).sched_priority == 10
    assert os.sched_getaffinity(pid) == {cpu}


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_ends_the_node_cleanly(client, start_process, sig) -> None:
    proc = start_process(powertrain_argv(mode="realtime"), name="powertrain")
    assert client.spin_until(lambda: len(client.states) > 3 or proc.returncode is not None, 20.0), proc.output()
    proc.signal_group(sig)
    assert proc.wait(timeout_s=10.0) == 0, proc.output()
    assert "Traceback" not in proc.output()


def test_diagnostics_rate_hz_publishes_every_nth_period(client, start_process) -> None:
    proc = start_process(powertrain_argv(mode="lockstep", diagnostics_rate_hz=20.0), name="powertrain")
    for k in range(12):
        _wait_state(client, k * PERIOD_NS, proc, timeout_s=20.0 if k == 0 else 5.0)
        client.command(["mg2"], [40.0], k * PERIOD_NS)
    _wait_state(client, 12 * PERIOD_NS, proc)
    client.spin_until(lambda: False, 0.2)
    assert sorted(client.diags) == [0, 5 * PERIOD_NS, 10 * PERIOD_NS]
    assert [s["stamp_ns"] for s in client.states] == [k * PERIOD_NS for k in range(13)]


LOOP_KEYS = {"mode", "steps", "overruns", "rate_hz", "publish_rate_hz", "accepted_commands", "rejected_commands",
             "stale_commands", "cmd_timeouts", "safe_state", "lockstep_timeouts", "clamped_periods", "resets",
             "last_problem"}  # docs/topics.md, powertrain/loop
LIMITS_KEYS = {"clamped", "engine_nm", "mg1_nm", "mg2_nm", "brake_nm", "engine_fuelled", "engine_held", "mg1_locked",
               "wheel_held", "engine_hold_reaction_nm", "mg1_lock_reaction_nm", "brake_reaction_nm",
               "overspeed", "engine_speed_ratio_peak", "mg1_speed_ratio_peak", "mg2_speed_ratio_peak"}


def test_diagnostics_at_1_hz_and_the_ledger_at_every_period(client, start_process) -> None:
    """The defaults: /diagnostics at t = 0, 1 s, 2 s with the documented statuses and keys;
    /powertrain/ledger at every period, numeric, the same entries as the diagnostics' ledger."""
    ledgers: dict[int, dict[str, float]] = {}
    statuses: dict[int, set[str]] = {}
    from diagnostic_msgs.msg import DiagnosticArray

    from hybrid_sim.nodes import qos

    def on_ledger(m) -> None:
        ledgers[m.header.stamp.sec * NS + m.header.stamp.nanosec] = dict(zip(m.name, m.position))

    def on_diag(m) -> None:
        statuses[m.header.stamp.sec * NS + m.header.stamp.nanosec] = {s.name for s in m.status}
        for s in m.status:
            if s.name == "powertrain/ledger":
                text = {kv.key: float(kv.value) for kv in s.values}
                diag_ledgers[m.header.stamp.sec * NS + m.header.stamp.nanosec] = text

    diag_ledgers: dict[int, dict[str, float]] = {}
    client.node.create_subscription(client.JointState, topics.LEDGER, on_ledger, qos.STATE)
    client.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, on_diag, qos.STATE)
    proc = start_process(powertrain_argv(mode="lockstep", diagnostics_rate_hz=1.0), name="powertrain")
    periods = 210
    for k in range(periods):
        _wait_state(client, k * PERIOD_NS, proc, timeout_s=20.0 if k == 0 else 5.0)
        client.command(["mg2"], [40.0], k * PERIOD_NS)
    _wait_state(client, periods * PERIOD_NS, proc)
    client.spin_until(lambda: len(ledgers) > periods and len(statuses) >= 3, 5.0)
    assert sorted(client.diags) == sorted(statuses) == [0, NS, 2 * NS]
    for t in statuses:
        assert statuses[t] == {"powertrain/ledger", "powertrain/loop", "powertrain/limits"}
        assert set(client.diags[t]) == LOOP_KEYS | {"limits." + k for k in LIMITS_KEYS}
        assert diag_ledgers[t] == ledgers[t]  # the same values, as text and as float64
    assert sorted(ledgers) == [k * PERIOD_NS for k in range(periods + 1)]
    assert ledgers[periods * PERIOD_NS]["mg2_electric_j"] != 0.0 and "residual_j" in ledgers[0]

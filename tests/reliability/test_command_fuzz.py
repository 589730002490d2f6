"""Fault injection: torque command fuzzing (hypothesis).

* pure: ``hybrid_sim.interface.messages.parse_torque_command`` + the model, > 10,000 adversarial commands
  against an independent oracle of the documented rules; accepted commands keep the state finite
  and the applied torques within the machine limits (clamps reported);
* node: >= 10,000 adversarial JointState messages (NaN, ±inf, huge, empty and mismatched arrays,
  duplicate and unknown names, zero/past/future stamps, bursts) published to a running powertrain
  node (realtime mode): it never dies, every published state stays finite, the rejections are
  counted and named in its diagnostics and log, and a valid command afterwards acts normally.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hybrid_sim.interface import topics
from hybrid_sim.interface.messages import parse_torque_command, stamp
from hybrid_sim.model import Command, Powertrain, load_params
from hybrid_sim.model.errors import CommandError
from reliability_helpers import NS, ros_argv, ros_env

pytestmark = pytest.mark.filterwarnings("ignore::hybrid_sim.model.params.ParameterWarning")

NAMES = list(topics.COMMAND_NAMES)
BAD_NAMES = ["", "wheel", "planet", "MG2", "engine ", "brake\x00", "mg1-lock", "ém2", "x" * 300]
NASTY = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1.7976931348623157e308, 5e-324, -0.0, 0.0, 1.0,
         1e6, -1e6, 1e-300, 0.5, 2.0, -1.0]
PURE_EXAMPLES = 450  # x 20..30 commands each
NODE_MESSAGES_MIN = 10_000  # counted by the node itself (accepted + rejected + stale)


def efforts_strategy():
    return st.one_of(st.sampled_from(NASTY), st.floats(allow_nan=True, allow_infinity=True),
                     st.floats(min_value=-500.0, max_value=500.0))


# strategies built once (building them inside the composite dominates the generation time)
S_KIND = st.sampled_from(["valid", "valid", "valid", "nonfinite", "unknown", "duplicate", "mismatch",
                          "empty", "neg_brake", "bad_lock", "random"])
S_NAMES = st.lists(st.sampled_from(NAMES), min_size=1, max_size=5, unique=True)
S_EFFORT = st.floats(min_value=-400.0, max_value=400.0)
S_LOCK = st.sampled_from([0.0, 1.0])
S_NONFINITE = st.sampled_from([math.nan, math.inf, -math.inf])
S_BAD_NAME = st.sampled_from(BAD_NAMES)
S_BOOL = st.booleans()
S_EXTRA = st.lists(efforts_strategy(), min_size=1, max_size=3)
S_FEW = st.lists(efforts_strategy(), max_size=2)
S_NEG_BRAKE = st.floats(min_value=1e-9, max_value=1e308)
S_BAD_LOCK = st.sampled_from([0.5, 2.0, -1.0, 1e308, 1.0000001])
S_RANDOM_NAMES = st.lists(st.sampled_from(NAMES + BAD_NAMES), max_size=7)
S_RANDOM_EFFORTS = st.lists(efforts_strategy(), max_size=7)
S_HUGE_TORQUE = st.sampled_from([1e308, -1e308, 1e9, -1e9])
S_HUGE_BRAKE = st.sampled_from([1e308, 1e9])
S_INDEX = {n: st.integers(0, n) for n in range(0, 12)}


@st.composite
def command_arrays(draw):
    """(names, efforts): mostly plausible, often broken in one documented way."""
    kind = draw(S_KIND)
    names = draw(S_NAMES)
    efforts = [draw(S_EFFORT) for _ in names]
    if "brake" in names:
        efforts[names.index("brake")] = abs(efforts[names.index("brake")])
    if "mg1_lock" in names:
        efforts[names.index("mg1_lock")] = draw(S_LOCK)
    if kind == "nonfinite":
        efforts[draw(S_INDEX[len(efforts) - 1])] = draw(S_NONFINITE)
    elif kind == "unknown":
        names.insert(draw(S_INDEX[len(names)]), draw(S_BAD_NAME))
        efforts.append(1.0)
    elif kind == "duplicate":
        k = draw(S_INDEX[len(names) - 1])
        names.append(names[k])
        efforts.append(efforts[k])
    elif kind == "mismatch":
        if draw(S_BOOL) or len(efforts) == 1:
            efforts = efforts + draw(S_EXTRA)
        else:
            efforts = efforts[: draw(S_INDEX[len(efforts) - 1])]
    elif kind == "empty":
        names, efforts = [], draw(S_FEW)
    elif kind == "neg_brake":
        if "brake" not in names:
            names.append("brake")
            efforts.append(0.0)
        efforts[names.index("brake")] = -draw(S_NEG_BRAKE)
    elif kind == "bad_lock":
        if "mg1_lock" not in names:
            names.append("mg1_lock")
            efforts.append(0.0)
        efforts[names.index("mg1_lock")] = draw(S_BAD_LOCK)
    elif kind == "random":
        names = draw(S_RANDOM_NAMES)
        efforts = draw(S_RANDOM_EFFORTS)
    if kind == "valid" and draw(S_BOOL):  # huge but finite: clamped by the model
        k = draw(S_INDEX[len(names) - 1])
        if names[k] in ("engine", "mg1", "mg2"):
            efforts[k] = draw(S_HUGE_TORQUE)
        elif names[k] == "brake":
            efforts[k] = draw(S_HUGE_BRAKE)
    return names, efforts


def oracle(names: list[str], efforts: list[float]) -> str | None:
    """The documented rejection rules, written independently: None = accept, else the problem kind."""
    if not names:
        return "empty"
    if len(names) != len(efforts):
        return "mismatch"
    for i, n in enumerate(names):
        if n not in NAMES:
            return "unknown"
        if n in names[:i]:
            return "duplicate"
        if not math.isfinite(efforts[i]):
            return "nonfinite"
    values = dict(zip(names, efforts))
    if values.get("brake", 0.0) < 0.0:
        return "brake"
    if "mg1_lock" in values and values["mg1_lock"] not in (0.0, 1.0):
        return "mg1_lock"
    return None


PROBLEM_WORDS = {"empty": "empty name array", "mismatch": "length mismatch", "unknown": "unknown name",
                 "duplicate": "twice", "nonfinite": "not finite", "brake": "brake must be >= 0",
                 "mg1_lock": "mg1_lock must be 1.0"}

STATE_FLOATS = ("omega_engine", "omega_planet", "omega_mg1", "omega_mg2", "omega_ring", "omega_wheel", "theta_engine",
                "theta_mg1", "theta_wheel", "engine_nm", "mg1_nm", "mg2_nm", "brake_nm", "speed_mps", "distance_m",
                "soc", "fuel_g", "fuel_rate_g_per_s", "battery_voltage_v", "battery_current_a", "mg1_electric_w",
                "mg2_electric_w")


class _Counts:
    messages = 0
    accepted = 0
    rejected: dict[str, int] = {}


STAMP_KINDS = ("now", "now", "zero", "past", "future", "random")
CORPUS_MIN = 10_500


@pytest.fixture(scope="module")
def corpus() -> list[list[tuple[list[str], list[float], str]]]:
    """Bursts of adversarial commands drawn by hypothesis (derandomized: the same corpus every run),
    >= CORPUS_MIN commands in all; shared by the pure and the node fuzz."""
    bursts: list[list[tuple[list[str], list[float], str]]] = []
    total = {"n": 0}

    @settings(max_examples=1500, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(st.lists(st.tuples(command_arrays(), st.sampled_from(STAMP_KINDS)), min_size=6, max_size=10))
    def draw(burst):
        if total["n"] >= CORPUS_MIN:
            return
        bursts.append([(list(n), list(e), k) for (n, e), k in burst])
        total["n"] += len(burst)

    draw()
    assert total["n"] >= CORPUS_MIN, total
    return bursts


def test_pure_parse_and_model_fuzz(corpus) -> None:
    """Every command is accepted or rejected exactly as the oracle says, with the problem named;
    accepted ones drive the model without a non-finite value and within the machine limits."""
    params = load_params("prius_gen2")
    pt = Powertrain(params, dt_s=1e-3)
    s = pt.reset(speed_mps=8.0, soc=0.6)
    counts = _Counts()
    counts.rejected = {}
    last = Command(0.0, 0.0, 0.0)

    for burst in corpus:
        for names, efforts, _ in burst:
            counts.messages += 1
            expected = oracle(names, efforts)
            try:
                cmd = parse_torque_command(names, efforts, default=last)
            except CommandError as exc:
                assert expected is not None, f"rejected a valid command {names} {efforts}: {exc}"
                assert PROBLEM_WORDS[expected] in str(exc), f"{expected}: {exc}"
                counts.rejected[expected] = counts.rejected.get(expected, 0) + 1
                continue
            assert expected is None, f"accepted {names} {efforts} (expected rejection: {expected})"
            for n, e in zip(names, efforts):
                field = {"engine": "engine_nm", "mg1": "mg1_nm", "mg2": "mg2_nm", "brake": "brake_nm"}.get(n)
                if field:
                    assert getattr(cmd, field) == e
            counts.accepted += 1
            last = cmd
            if counts.accepted % 4 == 0 and s.speed_mps > 60.0:  # keep the car in a sane speed range
                pt.reset(speed_mps=8.0, soc=0.6)
            s = pt.advance(cmd, 2)
            for f in STATE_FLOATS:
                assert math.isfinite(getattr(s, f)), f"{f} = {getattr(s, f)} after {cmd}"
            assert all(math.isfinite(v) for v in s.ledger.values())
            lo, hi = params.mg2.torque_limits_nm(s.omega_mg2)
            assert abs(s.mg2_nm) <= max(abs(lo), abs(hi)) * (1 + 1e-9) + 1e-9
            lo, hi = params.mg1.torque_limits_nm(s.omega_mg1)
            assert abs(s.mg1_nm) <= max(abs(lo), abs(hi)) * (1 + 1e-9) + 1e-9
            assert 0.0 <= s.brake_nm <= params.vehicle.max_brake_torque_nm
            assert 0.0 <= s.soc <= 1.0
            if abs(cmd.mg2_nm) >= 1e9:
                assert "mg2_nm" in s.clamped
            if cmd.brake_nm >= 1e9:
                assert "brake_nm" in s.clamped

    print(f"pure command fuzz: {counts.messages} commands, {counts.accepted} accepted, rejected {counts.rejected}")
    assert counts.messages >= 10_000
    assert set(counts.rejected) == set(PROBLEM_WORDS), counts.rejected  # every rule was exercised


# ------------------------------------------------------------------------------- the node
class FuzzClient:
    def __init__(self, context) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.experimental import EventsExecutor
        from sensor_msgs.msg import BatteryState, JointState

        from hybrid_sim.nodes import qos

        self.JointState = JointState
        self.node = rclpy.create_node("fuzz_client", context=context)
        self.executor = EventsExecutor(context=context)
        self.executor.add_node(self.node)
        self.pub = self.node.create_publisher(JointState, topics.TORQUE_CMD, qos.COMMAND)
        self.states = 0
        self.nonfinite: list[str] = []
        self.last_stamp_ns = 0
        self.last_velocity: list[float] = []
        self.loop: dict[str, str] = {}
        self.problems: set[str] = set()
        self.clamped: set[str] = set()
        self.node.create_subscription(JointState, topics.JOINT_STATES, self._on_state, qos.STATE)
        self.node.create_subscription(BatteryState, topics.BATTERY, self._on_battery, qos.STATE)
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag, qos.STATE)

    def _on_state(self, msg) -> None:
        self.states += 1
        self.last_stamp_ns = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
        values = list(msg.position) + list(msg.velocity) + list(msg.effort)
        if not all(math.isfinite(v) for v in values):
            self.nonfinite.append(f"joint_states at {self.last_stamp_ns}: {values}")
        self.last_velocity = list(msg.velocity)

    def _on_battery(self, msg) -> None:
        if not all(math.isfinite(v) for v in (msg.voltage, msg.current, msg.charge, msg.percentage)):
            self.nonfinite.append(f"battery: {msg.voltage} {msg.current} {msg.charge} {msg.percentage}")

    def _on_diag(self, msg) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name == "powertrain/loop":
                self.loop = values
                if values.get("last_problem"):
                    self.problems.add(values["last_problem"])
            elif status.name == "powertrain/limits" and values.get("clamped"):
                self.clamped.update(values["clamped"].split(","))
            elif status.name == "powertrain/ledger":
                bad = [k for k, v in values.items() if not math.isfinite(float(v))]
                if bad:
                    self.nonfinite.append(f"ledger {bad}")

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=max(0.0, min(0.005, end - time.monotonic())))

    def spin_until(self, predicate, timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return bool(predicate())

    def send(self, names, efforts, stamp_ns: int) -> None:
        msg = self.JointState()
        s = stamp(stamp_ns)
        msg.header.stamp.sec, msg.header.stamp.nanosec = s["sec"], s["nanosec"]
        msg.name = list(names)
        msg.effort = [float(e) for e in efforts]
        self.pub.publish(msg)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.mark.ros
def test_node_survives_command_storm(corpus, rclpy_context, start_process, tmp_path: Path) -> None:
    client = FuzzClient(rclpy_context)
    try:
        _storm(client, start_process, corpus)
    finally:
        client.close()


def _storm(client: FuzzClient, start_process, corpus) -> None:
    proc = start_process(ros_argv("powertrain", mode="realtime", cmd_timeout_s=0.5, initial_speed_mps=5.0),
                         name="powertrain", env=ros_env())
    assert client.spin_until(lambda: client.states > 5 or proc.returncode is not None, 30.0), proc.output()[-2000:]
    assert proc.returncode is None, proc.output()[-3000:]
    assert client.spin_until(lambda: client.pub.get_subscription_count() >= 1, 10.0)
    sent = {"n": 0, "big": 0, "small": 0}

    # bursts of 6..10; every 8th burst is sent 4 times back to back (40 messages: with a 10-deep
    # command queue DDS drops the oldest, which is allowed; qos.COMMAND is 100 deep since 2d2eb99)
    def storm() -> None:
        for k, burst in enumerate(corpus):
            big = k % 8 == 0
            now = client.last_stamp_ns
            for names, efforts, kind in burst * (4 if big else 1):
                stamp_ns = {"now": now, "zero": 0, "past": max(0, now - 10 * NS), "future": now + 1000 * NS,
                            "random": (hash((tuple(names), len(efforts))) % (2**31 - 1)) * NS}[kind]
                client.send(names, efforts, stamp_ns)
                sent["n"] += 1
                sent["big" if big else "small"] += 1
            client.spin(0.04 if big else 0.01)  # let the node drain its queue
            if k % 100 == 0:
                assert proc.returncode is None, f"powertrain died during the storm:\n{proc.output()[-3000:]}"

    t0 = time.monotonic()
    storm()
    storm_wall = time.monotonic() - t0
    client.spin(1.0)
    assert proc.returncode is None, proc.output()[-3000:]
    assert not client.nonfinite, client.nonfinite[:5]

    # after the storm: a valid command acts normally (MG2 drives the car forward, torque applied)
    # (for 1.5 s at least, and on until /diagnostics, at 1 Hz, says the safe state is left: on a
    # loaded machine this client lags and its first commands may be stale; 20 s at most)
    v0 = client.last_velocity[4]
    start = time.monotonic()
    while True:
        client.send(["engine", "mg1", "mg2", "brake"], [0.0, 0.0, 150.0, 0.0], client.last_stamp_ns)
        client.spin(0.02)
        effort_ok = bool(client.loop) and client.loop.get("safe_state") == "false"
        if (effort_ok and time.monotonic() - start >= 1.5) or time.monotonic() - start > 20.0:
            break
    v1 = client.last_velocity[4]
    assert effort_ok, client.loop
    assert v1 > v0 + 0.5, f"wheel speed {v0} -> {v1} rad/s under 150 N·m of MG2 after the storm"
    # a NaN afterwards is rejected and the last good command is kept (the car keeps accelerating)
    client.send(["mg2"], [math.nan], client.last_stamp_ns)
    client.spin(0.2)
    assert client.last_velocity[4] > v1

    loop = client.loop
    received = int(loop["accepted_commands"]) + int(loop["rejected_commands"]) + int(loop["stale_commands"])
    problems = " | ".join(sorted(client.problems))
    log = proc.output()
    print(f"node command fuzz: sent {sent['n']} ({sent['big']} in 40-bursts) in {storm_wall:.1f} s; node counted {received} "
          f"(accepted {loop['accepted_commands']}, rejected {loop['rejected_commands']}, stale {loop['stale_commands']}); "
          f"cmd_timeouts {loop['cmd_timeouts']}; clamped seen {sorted(client.clamped)}; "
          f"{log.count('torque command rejected')} throttled rejection warnings; states {client.states}")
    assert sent["n"] >= NODE_MESSAGES_MIN
    # the node takes what its queue holds; on a loaded machine it drains slower (measured with a
    # 10-deep queue: 9.5k of 14.5k quiet, 5.2k under a load average of 9; 100-deep: 12.5k)
    assert received >= 3000, f"node saw only {received} of {sent['n']} commands"
    assert int(loop["rejected_commands"]) > 1000 and int(loop["stale_commands"]) > 100
    for words in ("not finite", "unknown name", "length mismatch", "twice", "stale stamp"):
        assert words in problems, f"{words!r} never reported in diagnostics last_problem: {problems[:2000]}"
    assert "mg2_nm" in client.clamped  # huge finite torques are clamped and reported
    assert "torque command rejected" in log and "zero stamp" in log
    # throttled: at most ~1 rejection warning per second of the storm (plus slack)
    assert log.count("torque command rejected") <= storm_wall / 1.0 + 5


@pytest.mark.ros
def test_lockstep_node_ignores_bad_answers(corpus, rclpy_context, start_process) -> None:
    """Lockstep: for each state the client sends rejected commands (from the corpus) carrying the
    state's own stamp, and valid ones with a wrong stamp, then one valid answer. The node advances
    exactly one period per valid answer (a bad message never counts as the answer, none hangs it),
    stays finite, and counts every rejection."""
    client = FuzzClient(rclpy_context)
    try:
        # names with a NUL are left out: rclpy cuts a string at NUL in transit ("brake\x00" arrives
        # as "brake", a valid name), so such a message legitimately answers the state
        bad = [(n, e) for burst in corpus for n, e, _ in burst if oracle(n, e) is not None
               and not any("\x00" in x for x in n)]
        good = [(n, e) for burst in corpus for n, e, _ in burst if oracle(n, e) is None and "mg1_lock" not in n]
        proc = start_process(ros_argv("powertrain", mode="lockstep", lockstep_timeout_s=30.0,
                                      lockstep_start_subscribers=1), name="powertrain", env=ros_env())
        assert client.spin_until(lambda: client.states >= 1 or proc.returncode is not None, 30.0), proc.output()[-2000:]
        periods, per_state = 150, 6
        sent_bad = sent_stale = 0
        t0 = time.monotonic()
        for k in range(periods):
            stamp_ns = k * 10_000_000
            assert client.spin_until(lambda: client.last_stamp_ns == stamp_ns, 10.0), (k, client.last_stamp_ns)
            for j in range(per_state):
                names, efforts = bad[(k * per_state + j) % len(bad)]
                client.send(names, efforts, stamp_ns)
                sent_bad += 1
            n, e = good[k % len(good)]
            client.send(n, e, stamp_ns + 10_000_000)  # a valid command answering no state
            sent_stale += 1
            if k > 0:  # at k = 0 a "previous period" stamp would be 0: the state's own, a true answer
                client.send(n, e, stamp_ns - 10_000_000)
                sent_stale += 1
            client.spin(0.003)
            assert client.last_stamp_ns == stamp_ns, (f"the node advanced on a bad message at period {k}: "
                                                      f"{[bad[(k * per_state + j) % len(bad)] for j in range(per_state)]} {client.loop}")
            client.send(["mg2", "engine"], [60.0, 0.0], stamp_ns)
        assert client.spin_until(lambda: client.last_stamp_ns == periods * 10_000_000, 10.0)
        client.spin(0.3)
        wall = time.monotonic() - t0
        assert proc.returncode is None
        assert not client.nonfinite, client.nonfinite[:3]
        loop = client.loop
        assert int(loop["accepted_commands"]) == periods, loop
        assert int(loop["rejected_commands"]) + int(loop["stale_commands"]) >= 0.9 * (sent_bad + sent_stale), loop
        assert int(loop["lockstep_timeouts"]) == 0, loop
        assert client.last_velocity[4] > 0.0  # the valid answers drove the car
        print(f"lockstep bad answers: {periods} periods, {sent_bad} rejected-by-rule + {sent_stale} wrong-stamp messages "
              f"(node: rejected {loop['rejected_commands']}, stale {loop['stale_commands']}, accepted "
              f"{loop['accepted_commands']}), no advance on a bad one, {wall:.1f} s")
    finally:
        client.close()

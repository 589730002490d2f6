"""hybrid_sim.interface.messages (pure dicts, command validation) and the tests' fill_message
(rclpy_messages: the same dicts into rosidl messages). No rclpy.init: building messages needs no DDS."""

from __future__ import annotations

import math

import pytest

from hybrid_sim.interface import topics
from hybrid_sim.interface.messages import CommandError, parse_torque_command, stamp, wheel_effort_nm
from hybrid_sim.interface.decoder import stamp_ns_of
from hybrid_sim.model import Command, Powertrain, load_params
from message_dicts import clock_message, state_messages

PARAMS = load_params("prius_gen2")


@pytest.fixture(scope="module")
def driving_state():
    pt = Powertrain(PARAMS, dt_s=1e-3)
    pt.reset(speed_mps=0.0, soc=0.6)
    return pt.advance(Command(engine_nm=0.0, mg1_nm=0.0, mg2_nm=150.0), 500)


def test_state_messages_cover_the_powertrain_topics_joint_states_last(driving_state) -> None:
    msgs = state_messages(driving_state, PARAMS, 1_500_000_000)
    assert list(msgs) == [topics.BATTERY, topics.ODOMETRY, topics.FUEL, topics.LEDGER, topics.DIAGNOSTICS,
                          topics.JOINT_STATES]
    assert msgs[topics.LEDGER]["name"] == list(driving_state.ledger)
    assert msgs[topics.LEDGER]["position"] == [float(v) for v in driving_state.ledger.values()]
    for data in msgs.values():
        assert data["header"]["stamp"] == {"sec": 1, "nanosec": 500_000_000}


def test_joint_state_fields_and_units(driving_state) -> None:
    s = driving_state
    js = state_messages(s, PARAMS, 0)[topics.JOINT_STATES]
    assert js["name"] == list(topics.JOINT_NAMES)
    assert js["velocity"] == [s.omega_engine, s.omega_planet, s.omega_mg1, s.omega_mg2, s.omega_wheel]
    assert js["position"] == [s.theta_engine, s.theta_planet, s.theta_mg1, s.theta_mg2, s.theta_wheel]
    assert js["effort"][:4] == [s.engine_nm, 0.0, s.mg1_nm, s.mg2_nm]
    assert js["effort"][3] == 150.0
    assert s.omega_wheel > 0.0


def test_battery_follows_the_message_sign_convention(driving_state) -> None:
    s = driving_state
    bat = state_messages(s, PARAMS, 0)[topics.BATTERY]
    assert s.battery_current_a > 0.0  # model: discharging to drive MG2
    assert bat["current"] == -s.battery_current_a  # BatteryState: negative while discharging
    assert bat["power_supply_status"] == 2  # DISCHARGING
    assert bat["percentage"] == s.soc
    assert bat["charge"] == pytest.approx(s.soc * PARAMS.battery.capacity_ah)
    assert bat["capacity"] == PARAMS.battery.capacity_ah
    assert bat["voltage"] == s.battery_voltage_v


def test_odometry_fuel_and_diagnostics(driving_state) -> None:
    s = driving_state
    msgs = state_messages(s, PARAMS, 0, diagnostics={"mode": "lockstep", "overruns": 0, "safe_state": False})
    odo = msgs[topics.ODOMETRY]
    assert odo["pose"]["pose"]["position"]["x"] == s.distance_m
    assert odo["twist"]["twist"]["linear"]["x"] == s.speed_mps
    assert len(odo["pose"]["covariance"]) == 36
    fuel = msgs[topics.FUEL]["vector"]
    assert (fuel["x"], fuel["y"]) == (s.fuel_g, s.fuel_rate_g_per_s)
    assert fuel["z"] == pytest.approx(s.fuel_g / (PARAMS.engine.fuel_density_kg_per_l * 1000.0))
    status = {st["name"]: st for st in msgs[topics.DIAGNOSTICS]["status"]}
    assert set(status) == {"powertrain/ledger", "powertrain/loop", "powertrain/limits"}
    ledger = {kv["key"]: float(kv["value"]) for kv in status["powertrain/ledger"]["values"]}
    assert ledger == dict(s.ledger)  # repr(float) round-trips exactly
    loop = {kv["key"]: kv["value"] for kv in status["powertrain/loop"]["values"]}
    assert loop == {"mode": "lockstep", "overruns": "0", "safe_state": "false"}
    assert status["powertrain/loop"]["level"] == 0
    warn = state_messages(s, PARAMS, 0, diagnostics={"overruns": 3})[topics.DIAGNOSTICS]["status"][1]
    assert warn["level"] == 1


def test_wheel_effort_opposes_motion() -> None:
    class S:  # only the fields wheel_effort_nm reads
        wheel_held = False
        brake_reaction_nm = 0.0

    s = S()
    s.brake_nm, s.omega_wheel = 200.0, 5.0
    assert wheel_effort_nm(s) == -200.0
    s.omega_wheel = -5.0
    assert wheel_effort_nm(s) == 200.0
    s.wheel_held, s.brake_reaction_nm, s.omega_wheel = True, -35.0, 0.0
    assert wheel_effort_nm(s) == -35.0


def test_stamps_and_clock() -> None:
    assert stamp(0) == {"sec": 0, "nanosec": 0}
    assert stamp(12_345_678_901) == {"sec": 12, "nanosec": 345_678_901}
    assert stamp_ns_of(stamp(12_345_678_901)) == 12_345_678_901
    assert clock_message(2_000_000_001) == {"clock": {"sec": 2, "nanosec": 1}}
    with pytest.raises(ValueError, match="stamp_ns must be >= 0"):
        stamp(-1)


def test_parse_torque_command_builds_a_command_with_defaults() -> None:
    c = parse_torque_command(["mg2", "brake"], [120.0, 30.0])
    assert c == Command(engine_nm=0.0, mg1_nm=0.0, mg2_nm=120.0, brake_nm=30.0, mg1_lock=False)
    c = parse_torque_command(["engine", "mg1", "mg2", "brake", "mg1_lock"], [60.0, -20.0, 5.0, 0.0, 1.0])
    assert c == Command(engine_nm=60.0, mg1_nm=-20.0, mg2_nm=5.0, brake_nm=0.0, mg1_lock=True)
    base = Command(engine_nm=1.0, mg1_nm=2.0, mg2_nm=3.0, brake_nm=4.0, mg1_lock=True)
    assert parse_torque_command(["mg2"], [9.0], default=base) == Command(1.0, 2.0, 9.0, 4.0, True)


@pytest.mark.parametrize("names, efforts, words", [
    ([], [], "empty"),
    (["mg2", "mg1"], [1.0], "length mismatch: 2 names but 1 efforts"),
    (["mg2"], [1.0, 2.0], "length mismatch"),
    (["wheel"], [1.0], "unknown name 'wheel'"),
    (["mg2", "mg2"], [1.0, 2.0], "'mg2' twice"),
    (["mg1"], [float("nan")], "'mg1' is not finite"),
    (["engine"], [float("-inf")], "'engine' is not finite"),
    (["brake"], [-1.0], "brake must be >= 0"),
    (["mg1_lock"], [0.5], "mg1_lock must be 1.0"),
    (["mg2"], ["x"], "not a number"),
])
def test_parse_torque_command_names_the_problem(names, efforts, words) -> None:
    with pytest.raises(CommandError, match=words.replace("(", r"\(")):
        parse_torque_command(names, efforts)


def test_command_error_is_the_model_domain_error() -> None:
    from hybrid_sim.model import CommandError as ModelCommandError, ModelError

    assert CommandError is ModelCommandError and issubclass(CommandError, ModelError)


# --------------------------------------------------------------------------- fill_message


def test_fill_message_round_trips_every_state_topic(driving_state) -> None:
    from rclpy_messages import fill_message, to_dict

    from hybrid_sim.bag.msgdefs import message_class

    msgs = state_messages(driving_state, PARAMS, 1_234_000_000, diagnostics={"steps": 12, "mode": "lockstep"})
    msgs[topics.CLOCK] = clock_message(1_234_000_000)
    for topic, data in msgs.items():
        msg = fill_message(message_class(topics.TOPIC_TYPES[topic])(), data)
        back = to_dict(msg)
        _assert_same(back, data, topic)


def _assert_same(a, b, where: str) -> None:
    if isinstance(b, dict):
        assert set(a) >= set(b), where
        for k in b:
            _assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(b, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _assert_same(x, y, f"{where}[{i}]")
    elif isinstance(b, float):
        if math.isnan(b):
            assert math.isnan(a), where
        else:  # float32 fields (BatteryState) round to single precision
            assert a == pytest.approx(b, rel=1e-6), where
    else:
        assert a == b, where


def test_fill_message_names_an_unknown_field() -> None:
    from sensor_msgs.msg import JointState

    from rclpy_messages import MessageFieldError, fill_message

    with pytest.raises(MessageFieldError, match="JointState has no field 'velocities'"):
        fill_message(JointState(), {"velocities": [1.0]})
    with pytest.raises(MessageFieldError, match="Header has no field 'time'"):
        fill_message(JointState(), {"header": {"time": 1}})

"""hybrid_sim.interface.encoder.Encoder: the one CDR encoder of the topic contract. Its bytes are the
messages of the interface dicts, checked two independent ways: rosbags' serde (ROS-free; it writes
zero padding as we do, so its bytes must equal ours exactly) and rclpy's serialization (the same
bytes but for rclpy's uninitialised padding)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from hybrid_sim.control.regimes import Regime
from hybrid_sim.interface import topics
from hybrid_sim.interface.encoder import Encoder, Stamps, clock_payload
from hybrid_sim.model import Command, Powertrain, load_params
from hybrid_sim.sim.loop import LoopConfig, PowertrainLoop
from hybrid_sim.control.controller import ControllerSettings
from hybrid_sim.control.energy import EnergyParams
from hybrid_sim.interface.messages import controller_record, vehicle_record
from message_dicts import (clock_message, command_message, demand_message, regime_message, state_messages,
                           target_speed_message)

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
COMMANDS = (Command(0.0, 0.0, 150.0), Command(80.0, -30.0, 20.0), Command(0.0, 0.0, 0.0, 4000.0),
            Command(0.0, 0.0, -400.0, 0.0, True), Command(200.0, 300.0, 900.0))


def _cases():
    """States of both vehicles across regimes (EV drive, engine + MG1, friction brake to a hold, MG1
    lock with regeneration, clamped commands), each with loop statistics and a controller output."""
    out = []
    regimes = list(Regime)
    for vehicle in ("prius_gen2", "prius_gen4"):
        params = load_params(vehicle)
        loop = PowertrainLoop(Powertrain(params, dt_s=1e-3), LoopConfig(mode="lockstep"))
        for i, cmd in enumerate(COMMANDS):
            for k in range(8):
                loop.command = cmd
                loop.advance_period()
                loop.overruns = k % 3
                loop.last_problem = "torque command effort for 'mg1' is not finite (N·m)"[: 7 * k]
                output = SimpleNamespace(regime=regimes[(i + k) % len(regimes)], target_speed_mps=0.37 * k,
                                         wheel_torque_demand_nm=-123.4 + 51.0 * k, friction_brake_demand_nm=12.5 * i)
                out.append((params, loop.state, loop.stamp_ns + 1_000_000_007 * k, loop.diagnostics(), cmd, output))
    return out


CASES = _cases()



def _encoded_and_dicts(enc, params, state, stamp_ns, diag, cmd, output):
    """{topic: (encoder bytes, interface dict)} for every topic of the contract."""
    dicts = state_messages(state, params, stamp_ns, diag)
    dicts[topics.CLOCK] = clock_message(stamp_ns)
    dicts[topics.TORQUE_CMD] = command_message(cmd, stamp_ns)
    dicts[topics.REGIME] = regime_message(output)
    dicts[topics.TARGET_SPEED] = target_speed_message(output, stamp_ns)
    dicts[topics.DEMAND] = demand_message(output, stamp_ns)
    assert enc.clock(stamp_ns) == clock_payload(stamp_ns)  # replay's /clock, without a parameter set
    settings = ControllerSettings(energy=EnergyParams(strategy="ecms", soc_target=0.5 + 1e-3 * (stamp_ns % 7)))
    dicts[topics.VEHICLE] = {"data": vehicle_record(params)}
    dicts[topics.CONTROLLER_CONFIG] = {"data": controller_record(settings)}
    ours = {topics.CLOCK: clock_payload(stamp_ns), topics.BATTERY: enc.battery(state, stamp_ns),
            topics.ODOMETRY: enc.odometry(state, stamp_ns), topics.FUEL: enc.fuel(state, stamp_ns),
            topics.LEDGER: enc.ledger(state, stamp_ns), topics.DIAGNOSTICS: enc.diagnostics(state, stamp_ns, diag),
            topics.JOINT_STATES: enc.joint_states(state, stamp_ns), topics.TORQUE_CMD: enc.torque_cmd(cmd, stamp_ns),
            topics.REGIME: enc.regime(output), topics.TARGET_SPEED: enc.target_speed(output, stamp_ns),
            topics.DEMAND: enc.demand(output, stamp_ns), topics.VEHICLE: enc.vehicle(),
            topics.CONTROLLER_CONFIG: enc.controller_config(settings)}
    assert set(ours) == set(topics.TOPIC_TYPES)
    return {topic: (ours[topic], dicts[topic]) for topic in ours}


def _plain(value):
    """A rosbags message as the interface's dict shape (arrays as lists of Python numbers)."""
    if hasattr(value, "__msgtype__"):
        return {name: _plain(getattr(value, name)) for name, _ in TYPESTORE.fielddefs[value.__msgtype__][1]}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _same(got, expected, where=""):
    """Equal, with float32 fields compared after rounding and NaN equal to NaN."""
    if isinstance(expected, dict):
        assert set(got) == set(expected), where
        for key in expected:
            _same(got[key], expected[key], f"{where}.{key}")
    elif isinstance(expected, list):
        assert len(got) == len(expected), where
        for i, (a, b) in enumerate(zip(got, expected)):
            _same(a, b, f"{where}[{i}]")
    elif isinstance(expected, float) and math.isnan(expected):
        assert math.isnan(got), where
    elif isinstance(expected, float) and got != expected:
        assert got == float(np.float32(expected)), where  # a float32 field
    else:
        assert got == expected, where


def test_coverage_of_the_cases() -> None:
    assert any(s.clamped for _, s, *_ in CASES) and any(s.wheel_held or s.mg1_locked for _, s, *_ in CASES)
    non_ascii = sum(1 for *_, diag, _, _ in CASES if not diag["last_problem"].isascii())
    assert 0 < non_ascii < len(CASES)  # diagnostics with ASCII and with other UTF-8 text


@pytest.mark.parametrize("diag_kind", ["loop", "none", "safe_state"])
def test_encoder_bytes_are_what_rosbags_writes_for_the_dicts(diag_kind) -> None:
    """ROS-free: rosbags decodes our bytes to the dict's values, and writes back exactly our bytes (but
    for the zero padding to a multiple of 4 bytes that DDS gives every payload)."""
    encoders: dict[str, Encoder] = {}
    for params, state, stamp_ns, loop_diag, cmd, output in CASES:
        enc = encoders.setdefault(params.name, Encoder(params))
        diag = {"loop": loop_diag, "none": None, "safe_state": {"overruns": 3, "safe_state": True}}[diag_kind]
        for topic, (data, values) in _encoded_and_dicts(enc, params, state, stamp_ns, diag, cmd, output).items():
            type_name = topics.TOPIC_TYPES[topic]
            msg = TYPESTORE.deserialize_cdr(data, type_name)
            _same(_plain(msg), values, topic)
            reference = bytes(TYPESTORE.serialize_cdr(msg, type_name))
            assert data == reference + bytes(-len(reference) % 4), topic  # DDS pads payloads to 4 bytes


def test_encoder_bytes_are_rclpy_messages_of_the_dicts() -> None:
    """The nodes publish these bytes instead of rclpy messages: rclpy decodes them to the filled
    dicts' messages; the bytes are rclpy's own but for its uninitialised padding (zero in ours) and,
    on torque_cmd and the ledger, the alignment Fast-CDR adds after empty float64 sequences."""
    from rclpy.serialization import deserialize_message, serialize_message

    from rclpy_messages import fill_message, to_dict

    from hybrid_sim.bag.msgdefs import message_class

    encoders: dict[str, Encoder] = {}
    for params, state, stamp_ns, loop_diag, cmd, output in CASES[::3]:
        enc = encoders.setdefault(params.name, Encoder(params))
        for topic, (got, values) in _encoded_and_dicts(enc, params, state, stamp_ns, loop_diag, cmd, output).items():
            cls = message_class(topics.TOPIC_TYPES[topic])
            reference = serialize_message(fill_message(cls(), values))
            assert isinstance(got, bytes)
            reference += bytes(-len(reference) % 4)  # as DDS delivers it
            if topic not in (topics.TORQUE_CMD, topics.LEDGER):  # Fast-CDR aligns after empty float64 sequences
                assert len(got) == len(reference), topic
                differ = [i for i, (a, b) in enumerate(zip(got, reference)) if a != b]
                assert all(got[i] == 0 for i in differ), (topic, differ)  # only rclpy's padding differs
            assert repr(to_dict(deserialize_message(got, cls))) == repr(to_dict(deserialize_message(reference, cls))), topic


def test_encoder_rejects_a_negative_stamp() -> None:
    params, state, *_ = CASES[0]
    with pytest.raises(ValueError, match="stamp_ns must be >= 0"):
        Encoder(params).joint_states(state, -1)


@pytest.mark.parametrize("vehicle", ["prius_gen2", "prius_gen4"])
def test_rows_are_the_bytes_of_the_per_message_methods(vehicle) -> None:
    """Each ``*_rows`` method (many messages at once, from arrays of the values of
    hybrid_sim.interface.messages) gives, row by row, the bytes of its per-message method."""
    from hybrid_sim.interface.messages import battery_values, command_efforts, fuel_vector, joint_arrays, ledger_arrays

    cases = [case for case in CASES if case[0].name == vehicle]
    params = cases[0][0]
    enc = Encoder(params)
    states = [state for _, state, *_ in cases]
    outputs = [output for *_, output in cases]
    stamps = np.array([stamp_ns for _, _, stamp_ns, *_ in cases], dtype=np.int64)
    joints = np.array([joint_arrays(s) for s in states])
    names = ledger_arrays(states[0])[0]
    efforts = np.array([command_efforts(cmd) for *_, cmd, _ in cases])
    rows = {
        "clock": (enc.clock_rows(stamps), [enc.clock(int(t)) for t in stamps]),
        "joint_states": (enc.joint_states_rows(stamps, joints[:, 0], joints[:, 1], joints[:, 2]),
                         [enc.joint_states(s, int(t)) for s, t in zip(states, stamps)]),
        "battery": (enc.battery_rows(stamps, [battery_values(s, params) for s in states]),
                    [enc.battery(s, int(t)) for s, t in zip(states, stamps)]),
        "odometry": (enc.odometry_rows(stamps, [s.distance_m for s in states], [s.speed_mps for s in states]),
                     [enc.odometry(s, int(t)) for s, t in zip(states, stamps)]),
        "fuel": (enc.fuel_rows(stamps, [fuel_vector(s, params) for s in states]),
                 [enc.fuel(s, int(t)) for s, t in zip(states, stamps)]),
        "ledger": (enc.ledger_rows(names, stamps, [ledger_arrays(s)[1] for s in states]),
                   [enc.ledger(s, int(t)) for s, t in zip(states, stamps)]),
        "torque_cmd": (enc.torque_efforts_rows(stamps, efforts),
                       [enc.torque_cmd(cmd, int(t)) for (*_, cmd, _), t in zip(cases, stamps)]),
        "target_speed": (enc.target_speed_rows(stamps, [o.target_speed_mps for o in outputs]),
                         [enc.target_speed(o, int(t)) for o, t in zip(outputs, stamps)]),
        "demand": (enc.demand_rows(stamps, [o.friction_brake_demand_nm for o in outputs],
                                   [o.wheel_torque_demand_nm for o in outputs]),
                   [enc.demand(o, int(t)) for o, t in zip(outputs, stamps)]),
    }
    for name, (bulk, single) in rows.items():
        assert bulk.dtype == np.uint8 and bulk.shape == (len(cases), len(single[0])), name
        assert [row.tobytes() for row in bulk] == single, name
    assert len(set((stamps // 1_000_000_000).tolist())) > 5 and len(set((stamps % 1_000_000_000).tolist())) > 5
    with pytest.raises(ValueError, match="stamps_ns must be in"):
        enc.clock_rows(np.array([5, -1]))
    header_stamps = Stamps(stamps)  # the stamps' header columns once, for several topics: the same rows
    assert enc.clock_rows(header_stamps).tobytes() == rows["clock"][0].tobytes()
    joint_rows = enc.joint_states_rows(header_stamps, joints[:, 0], joints[:, 1], joints[:, 2])
    assert joint_rows.tobytes() == rows["joint_states"][0].tobytes()
    with pytest.raises(ValueError, match="stamps_ns must be in"):
        Stamps(np.array([5, -1]))

"""Sample data for the bag tests: a deterministic stream of rosidl-shaped dicts on every topic of the
contract, in the lockstep order (battery, odometry, fuel, diagnostics, joint_states, clock, then
the controller's topics and the command), 100 Hz, and their CDR by rosbags' serde (:func:`encode`)."""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

import numpy as np

from hybrid_sim.interface import topics as T

PERIOD_NS = 10_000_000  # 100 Hz


def _stamp(t_ns: int) -> dict[str, int]:
    return {"sec": t_ns // 1_000_000_000, "nanosec": t_ns % 1_000_000_000}


def _header(t_ns: int, frame: str = "") -> dict[str, Any]:
    return {"stamp": _stamp(t_ns), "frame_id": frame}


def period_messages(k: int, t0_ns: int = 0) -> list[tuple[str, dict[str, Any], int]]:
    """The messages of control period ``k``: ``(topic, dict, stamp_ns)``."""
    t = t0_ns + k * PERIOD_NS
    v = 0.1 * k
    w = [10.0 * math.sin(0.01 * k + i) for i in range(5)]
    regime = ["ev", "hybrid", "regen"][(k // 40) % 3]
    out: list[tuple[str, dict[str, Any], int]] = [
        (T.BATTERY, {
            "header": _header(t, "traction_battery"), "voltage": 201.6 - 0.01 * k, "temperature": math.nan,
            "current": -12.5 + 0.2 * k, "charge": 3.9, "capacity": 6.5, "design_capacity": 6.5,
            "percentage": 0.6 - 1e-5 * k, "power_supply_status": 2, "power_supply_health": 1,
            "power_supply_technology": 1, "present": True, "cell_voltage": [], "cell_temperature": [],
            "location": "traction", "serial_number": "",
        }, t),
        (T.ODOMETRY, {
            "header": _header(t, "odom"), "child_frame_id": "base_link",
            "pose": {"pose": {"position": {"x": 0.5 * v * v, "y": 0.0, "z": 0.0},
                              "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}, "covariance": [0.0] * 36},
            "twist": {"twist": {"linear": {"x": v, "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": 0.0}},
                      "covariance": [0.0] * 36},
        }, t),
        (T.FUEL, {"header": _header(t), "vector": {"x": 0.01 * k, "y": 0.5, "z": 0.01 * k / 745.0}}, t),
        (T.DIAGNOSTICS, {
            "header": _header(t),
            "status": [
                {"level": 0, "name": "powertrain/ledger", "message": "", "hardware_id": "",
                 "values": [{"key": "fuel", "value": repr(1234.5 * k)}, {"key": "road_load", "value": repr(-10.0 * k)}]},
                {"level": 1 if k % 7 == 0 else 0, "name": "powertrain/loop", "message": "overrun" if k % 7 == 0 else "",
                 "hardware_id": "", "values": [{"key": "steps", "value": str(10 * k)}]},
            ],
        }, t),
        (T.JOINT_STATES, {
            "header": _header(t), "name": list(T.JOINT_NAMES),
            "position": [x * 0.01 * k for x in w], "velocity": w, "effort": [1.5, 0.0, -20.0, 80.0, -3.0],
        }, t),
        (T.CLOCK, {"clock": _stamp(t)}, t),
        (T.TARGET_SPEED, {"header": _header(t), "twist": {"linear": {"x": v + 0.05, "y": 0.0, "z": 0.0},
                                                         "angular": {"x": 0.0, "y": 0.0, "z": 0.0}}}, t),
        (T.DEMAND, {"header": _header(t), "wrench": {"force": {"x": 0.0, "y": 0.0, "z": 0.0},
                                                    "torque": {"x": 0.0, "y": 250.0 - k, "z": 0.0}}}, t),
        (T.TORQUE_CMD, {"header": _header(t), "name": ["engine", "mg1", "mg2", "brake", "mg1_lock"],
                        "position": [], "velocity": [], "effort": [0.0, -5.0, 120.0, 0.0, 0.0]}, t),
    ]
    if k % 40 == 0:
        out.append((T.REGIME, {"data": regime}, t))
    return out


def message_stream(periods: int, t0_ns: int = 0) -> Iterator[tuple[str, dict[str, Any], int]]:
    for k in range(periods):
        yield from period_messages(k, t0_ns)


@functools.lru_cache(maxsize=1)
def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


_ARRAY_DTYPES = {"bool": "bool", "byte": "uint8", "char": "uint8", "int8": "int8", "uint8": "uint8", "int16": "int16",
                 "uint16": "uint16", "int32": "int32", "uint32": "uint32", "int64": "int64", "uint64": "uint64",
                 "float32": "float32", "float64": "float64"}


def _field_value(node: tuple, value: Any) -> Any:
    """A dict's value (None: left out) as rosbags' message classes take it for a field of kind ``node``."""
    from rosbags.interfaces import Nodetype

    kind, detail = node
    if kind == Nodetype.BASE:
        if value is not None:
            return value
        return "" if detail[0] in ("string", "wstring") else (False if detail[0] == "bool" else 0)
    if kind == Nodetype.NAME:
        return _ros_message(detail, value or {})
    element, size = detail
    if value is None:
        value = [None] * (size if kind == Nodetype.ARRAY else 0)
    items = [_field_value(element, item) for item in value]
    if element[0] == Nodetype.BASE and element[1][0] in _ARRAY_DTYPES:
        return np.array(items, dtype=_ARRAY_DTYPES[element[1][0]])
    return items


def _ros_message(type_name: str, values: Mapping[str, Any]) -> Any:
    store = _typestore()
    fields = store.fielddefs[type_name][1]
    unknown = set(values) - {name for name, _ in fields}
    assert not unknown, f"{type_name} has no field {sorted(unknown)}"
    return store.types[type_name](**{name: _field_value(node, values.get(name)) for name, node in fields})


def encode(type_name: str, msg: Mapping[str, Any]) -> bytes:
    """CDR of a rosidl-shaped dict as ``type_name`` (fields left out: their defaults), by rosbags' serde
    (zero padding: the same bytes in every process)."""
    return bytes(_typestore().serialize_cdr(_ros_message(type_name, msg), type_name))


def write_stream(writer: Any, messages: Iterable[tuple[str, Mapping[str, Any], int]]) -> None:
    """Each ``(topic, dict, stamp_ns)`` of ``messages`` through ``writer.write_serialized`` as
    :func:`encode`'s bytes, log and publish time = the stamp; a contract topic is added when it
    first appears."""
    added: set[str] = set()
    for topic, msg, stamp_ns in messages:
        if topic not in added:
            writer.add_topic(topic)
            added.add(topic)
        writer.write_serialized(topic, encode(T.TOPIC_TYPES[topic], msg), stamp_ns, stamp_ns)


def write_sample_bag(bag: Any, periods: int, t0_ns: int = 0, **writer_kwargs: Any) -> Any:
    """A bag of ``periods`` control periods of :func:`message_stream` (:func:`write_stream`) written by
    ``BagWriter(bag, **writer_kwargs)``; returns ``bag``."""
    from hybrid_sim.bag.writer import BagWriter

    with BagWriter(bag, **writer_kwargs) as writer:
        write_stream(writer, message_stream(periods, t0_ns))
    return bag

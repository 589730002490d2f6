"""The one CDR encoder of the topic contract's fixed-shape messages (docs/topics.md). ROS-free.

Each message type is laid out once as a template (frame ids, names, constant fields); per call only
the varying fields are packed into a copy, with the values of :mod:`hybrid_sim.interface.messages`
(a generic serializer walks the definition per message: several times the CPU). The ``*_rows``
methods encode many messages at once: row ``k`` is the per-message bytes for the values of row ``k``.
"""

from __future__ import annotations

import functools
import re
import struct
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hybrid_sim.interface import topics
from hybrid_sim.interface.messages import (
    BATTERY_FRAME,
    BATTERY_HEALTH,
    BATTERY_LOCATION,
    HARDWARE_ID,
    ODOM_CHILD_FRAME,
    ODOM_FRAME,
    POWERTRAIN_FRAME,
    battery_values,
    command_efforts,
    controller_record,
    diagnostic_columns,
    fuel_vector,
    joint_arrays,
    ledger_arrays,
    sec_nanosec,
    state_diagnostic_fields,
    vehicle_record,
)

__all__ = ["Encoder", "Stamps", "clock_payload"]


# XCDR1 (plain CDR), little endian, as rmw_fastrtps serializes: the encapsulation header, then the
# fields in order, each aligned to its size from the end of the header; zero padding, and every
# message zero-padded to a multiple of 4 bytes as Fast DDS delivers it (docs/bags.md, "CDR").
_ENCAPSULATION = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I").pack
_ZEROS = tuple(bytes(n) for n in range(8))
_NS_PER_S = 1_000_000_000
_INT32_MAX = 2**31 - 1


class _Template:
    """A fixed-layout message: the constant bytes, and the offsets of the variable fields."""

    def __init__(self) -> None:
        self.body = bytearray()

    def _align(self, n: int) -> None:
        self.body += bytes(-len(self.body) % n)

    def pack(self, fmt: str, align: int, *values: Any) -> None:
        self._align(align)
        self.body += struct.pack("<" + fmt, *values)

    def string(self, text: str) -> None:
        data = text.encode() + b"\0"
        self.pack("I", 4, len(data))
        self.body += data

    def header(self, frame_id: str) -> tuple[int, Any]:
        """A std_msgs/Header with this frame: returns the slot of its stamp."""
        stamp = self.slot("iI", 4)
        self.string(frame_id)
        return stamp

    def slot(self, fmt: str, align: int) -> tuple[int, Any]:
        """Reserve a variable field; returns (offset in the serialized bytes, bound pack_into)."""
        self._align(align)
        offset = len(self.body) + len(_ENCAPSULATION)
        packer = struct.Struct("<" + fmt)
        self.body += bytes(packer.size)
        return offset, packer.pack_into

    def done(self) -> bytes:
        return _pad4(_ENCAPSULATION + bytes(self.body))


# a slot's struct codes as numpy scalar types (little endian, unaligned: packed into the rows)
_NUMPY_CODES = {"i": "<i4", "I": "<u4", "Q": "<u8", "d": "<f8", "f": "<f4", "B": "u1", "?": "?"}
_FIELD = re.compile(r"(\d*)([a-zA-Z?])")


def _rows(template: bytes, n: int) -> np.ndarray:
    """``n`` copies of a message template: a C-contiguous ``(n, len(template))`` uint8 array."""
    return np.repeat(np.frombuffer(template, dtype=np.uint8)[None, :], n, axis=0)


@functools.cache
def _fields(fmt: str) -> tuple[tuple[int, np.dtype, int], ...]:
    """A struct format's fields: (count, numpy type, offset from the slot's) of each, in order."""
    fields, at = [], 0
    for count_text, code in _FIELD.findall(fmt.lstrip("<")):
        count, dtype = int(count_text or 1), np.dtype(_NUMPY_CODES[code])
        fields.append((count, dtype, at))
        at += dtype.itemsize * count
    return tuple(fields)


def _put(rows: np.ndarray, slot: tuple[int, Any], *columns: Any) -> None:
    """Write a slot's fields into every row: one column per field of its struct format, in order
    (``(n,)`` for a single value, ``(n, count)`` for ``"<count>code"``, a scalar for the same value
    in every row), converted as struct packs them (float32 fields rounded to nearest)."""
    offset, pack = slot
    n, size = rows.shape
    for (count, dtype, at), column in zip(_fields(pack.__self__.format), columns, strict=True):
        view = np.ndarray((n, count), dtype=dtype, buffer=rows, offset=offset + at, strides=(size, dtype.itemsize))
        values = np.asarray(column)
        view[...] = values[:, None] if values.ndim == 1 and count == 1 else values  # a scalar: every row


def _stamp_columns(stamps_ns: Any) -> tuple[np.ndarray, np.ndarray]:
    """(sec, nanosec) columns of integer-ns stamps; ValueError as :func:`sec_nanosec` (and for a
    stamp whose seconds do not fit the int32 field, which struct refuses)."""
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    if stamps.size and (stamps.min() < 0 or stamps.max() // _NS_PER_S > _INT32_MAX):
        raise ValueError(f"stamps_ns must be in [0, {(_INT32_MAX + 1) * _NS_PER_S}), got {stamps.min()}..{stamps.max()}")
    return np.divmod(stamps, _NS_PER_S)


class Stamps:
    """Integer-ns message stamps as their headers' stamp slots (``iI``: sec, nanosec), computed once
    for the ``*_rows`` of several topics at the same stamps (ValueError as :func:`sec_nanosec`):
    ``slots``, one uint64 per stamp whose little-endian bytes are the slot's."""

    __slots__ = ("slots",)

    def __init__(self, stamps_ns: Any) -> None:
        sec, nanosec = _stamp_columns(stamps_ns)  # 0 <= sec < 2**31: its int32 bytes are its uint32's
        self.slots = (nanosec.astype(np.uint64) << np.uint64(32)) | sec.astype(np.uint64)


_STAMP_AS_U64 = struct.Struct("<Q").pack_into  # the 8 bytes of a stamp slot (iI) as one field


def _stamped_rows(template: bytes, stamp_slot: tuple[int, Any], stamps_ns: Any,
                  *fields: tuple[tuple[int, Any], tuple[Any, ...]]) -> np.ndarray:
    """One row of ``template`` per stamp (int ns, or their :class:`Stamps`), its header stamp
    written, and each ``(slot, columns)`` of ``fields`` (:func:`_put`)."""
    stamps = stamps_ns if isinstance(stamps_ns, Stamps) else Stamps(stamps_ns)
    rows = _rows(template, len(stamps.slots))
    offset, pack = stamp_slot
    if pack.__self__.format != "<iI":
        raise ValueError(f"a header stamp slot is '<iI', not {pack.__self__.format!r}")
    _put(rows, (offset, _STAMP_AS_U64), stamps.slots)
    for slot, columns in fields:
        _put(rows, slot, *columns)
    return rows


def _pad4(data: bytes) -> bytes:
    """``data`` zero-padded to a multiple of 4 bytes (the length of a DDS serialized payload)."""
    return data + _ZEROS[-len(data) & 3]


def _filled(template: bytes, stamp: tuple[int, Any], stamp_ns: int, *fields: tuple[tuple[int, Any], Sequence[Any]]) -> bytes:
    """A copy of ``template`` with the stamp ``stamp_ns`` packed into the slot ``stamp`` and each
    ``(slot, values)`` of ``fields`` into its slot."""
    buf = bytearray(template)
    offset, pack = stamp
    pack(buf, offset, *sec_nanosec(stamp_ns))
    for (offset, pack), values in fields:
        pack(buf, offset, *values)
    return bytes(buf)


def _joint_state_template(names: tuple[str, ...], filled: tuple[int, ...]
                          ) -> tuple[bytes, tuple[int, Any], list[tuple[int, Any]]]:
    """sensor_msgs/JointState with these names; of position, velocity and effort (0, 1, 2), those in
    ``filled`` hold a value per name, the others are empty. Returns (template, stamp slot, the
    filled arrays' slots)."""
    t = _Template()
    stamp = t.header(POWERTRAIN_FRAME)
    t.pack("I", 4, len(names))
    for name in names:
        t.string(name)
    slots = []
    for k in range(3):
        t.pack("I", 4, len(names) if k in filled else 0)
        if k in filled:
            slots.append(t.slot(f"{len(names)}d", 8))
    return t.done(), stamp, slots


def _string(data: bytes) -> bytes:
    """A CDR string (starting 4-aligned), without trailing padding."""
    return _U32(len(data) + 1) + data + b"\0"


def _text(text: str) -> bytes:
    """A std_msgs/String message of ``text``."""
    return _pad4(_ENCAPSULATION + _string(text.encode()))


def _padded_string(data: bytes) -> bytes:
    """A CDR string (starting 4-aligned) followed by the padding that aligns the next uint32."""
    return _U32(len(data) + 1) + data + _ZEROS[4 - (len(data) & 3)]


class _Memo(dict):
    """A dict that computes a missing value with ``function(key)`` and keeps it (unless it raises)."""

    def __init__(self, function: Any) -> None:
        super().__init__()
        self._function = function

    def __missing__(self, key: Any) -> Any:
        value = self[key] = self._function(key)
        return value


def _clock_template() -> tuple[bytes, tuple[int, Any]]:
    """rosgraph_msgs/Clock: the template and the slot of its stamp."""
    t = _Template()
    stamp = t.slot("iI", 4)
    return t.done(), stamp


_CLOCK, _CLOCK_STAMP = _clock_template()


def clock_payload(stamp_ns: int) -> bytes:
    """``/clock`` (rosgraph_msgs/Clock) at ``stamp_ns`` (int, ns): its CDR; needs no parameter set."""
    return _filled(_CLOCK, _CLOCK_STAMP, stamp_ns)


class Encoder:
    """Serialized CDR of the topic contract's messages (``params``: the vehicle parameter set): each
    method gives the CDR of the corresponding :mod:`hybrid_sim.interface.messages` dict."""

    def __init__(self, params: Any) -> None:
        self.params = params
        self._js, self._js_stamp, self._js_arrays = _joint_state_template(topics.JOINT_NAMES, (0, 1, 2))
        # sensor_msgs/BatteryState
        t = _Template()
        self._bat_stamp = t.header(BATTERY_FRAME)
        # voltage, temperature (NaN), current, charge, capacity, design_capacity, percentage
        self._bat_floats = t.slot("7f", 4)
        # power_supply_status, power_supply_health, power_supply_technology, present
        self._bat_bytes = t.slot("BBB?", 1)
        t.pack("I", 4, 0)  # cell_voltage
        t.pack("I", 4, 0)  # cell_temperature
        t.string(BATTERY_LOCATION)
        t.string("")  # serial_number
        self._bat = t.done()
        # nav_msgs/Odometry
        t = _Template()
        self._odo_stamp = t.header(ODOM_FRAME)
        t.string(ODOM_CHILD_FRAME)
        self._odo_x = t.slot("d", 8)  # pose.pose.position.x (distance)
        t.pack("2d", 8, 0.0, 0.0)
        t.pack("4d", 8, 0.0, 0.0, 0.0, 1.0)  # orientation
        t.pack("36d", 8, *([0.0] * 36))  # pose covariance
        self._odo_v = t.slot("d", 8)  # twist.twist.linear.x (speed)
        t.pack("5d", 8, *([0.0] * 5))  # linear y, z, angular
        t.pack("36d", 8, *([0.0] * 36))  # twist covariance
        self._odo = t.done()
        # geometry_msgs/Vector3Stamped
        t = _Template()
        self._fuel_stamp = t.header(POWERTRAIN_FRAME)
        self._fuel_vec = t.slot("3d", 8)
        self._fuel = t.done()
        # diagnostic_msgs/DiagnosticArray: variable-length strings, encoded per call; the header
        # and the status count are constant but for the stamp
        t = _Template()
        self._diag_stamp = t.header(POWERTRAIN_FRAME)
        self._diag_head = t
        self._diag_heads: dict[int, bytes] = {}
        self._hardware_id = _padded_string(HARDWARE_ID.encode())
        self._keys = _Memo(lambda key: _padded_string(key.encode()))  # a status name, KeyValue.key -> CDR string
        # ledger entry names -> (template, stamp slot, values slot): JointState, position = the energies
        self._ledgers = _Memo(lambda names: _joint_state_template(names, (0,)))
        # sensor_msgs/JointState on torque_cmd: the command names, their efforts
        self._cmd, self._cmd_stamp, (self._cmd_effort,) = _joint_state_template(topics.COMMAND_NAMES, (2,))
        # geometry_msgs/TwistStamped: twist.linear.x = target speed
        t = _Template()
        self._target_stamp = t.header(POWERTRAIN_FRAME)
        self._target_x = t.slot("d", 8)
        t.pack("5d", 8, *([0.0] * 5))
        self._target = t.done()
        # geometry_msgs/WrenchStamped: force.x = friction brake demand, torque.y = wheel torque demand
        t = _Template()
        self._demand_stamp = t.header(POWERTRAIN_FRAME)
        self._demand_vecs = t.slot("6d", 8)
        self._demand = t.done()

    # ------------------------------------------------------------------ fixed layouts
    def clock(self, stamp_ns: int) -> bytes:
        return clock_payload(stamp_ns)

    def joint_states(self, state: Any, stamp_ns: int) -> bytes:
        return _filled(self._js, self._js_stamp, stamp_ns, *zip(self._js_arrays, joint_arrays(state)))

    def battery(self, state: Any, stamp_ns: int) -> bytes:
        voltage, current, charge, capacity, percentage, status, technology = battery_values(state, self.params)
        return _filled(self._bat, self._bat_stamp, stamp_ns,
                       (self._bat_floats, (voltage, _NAN, current, charge, capacity, capacity, percentage)),
                       (self._bat_bytes, (status, BATTERY_HEALTH, technology, True)))

    def odometry(self, state: Any, stamp_ns: int) -> bytes:
        return _filled(self._odo, self._odo_stamp, stamp_ns,
                       (self._odo_x, (float(state.distance_m),)), (self._odo_v, (float(state.speed_mps),)))

    def ledger(self, state: Any, stamp_ns: int) -> bytes:
        names, values = ledger_arrays(state)
        template, stamp, (values_slot,) = self._ledgers[tuple(names)]
        return _filled(template, stamp, stamp_ns, (values_slot, values))

    def fuel(self, state: Any, stamp_ns: int) -> bytes:
        return _filled(self._fuel, self._fuel_stamp, stamp_ns, (self._fuel_vec, fuel_vector(state, self.params)))

    def state_payloads(self, state: Any, stamp_ns: int, diagnostics: Mapping[str, Any] | None = None,
                       clock: bool = True) -> list[tuple[str, bytes]]:
        """The powertrain's publication of ``state``, ``(topic, bytes)`` in the graph's order: /clock
        (with ``clock``), battery, odometry, fuel, ledger, /diagnostics (when ``diagnostics``, the
        loop's counters, is given) and joint_states last."""
        payloads = [(topics.CLOCK, self.clock(stamp_ns))] if clock else []
        payloads += [(topics.BATTERY, self.battery(state, stamp_ns)), (topics.ODOMETRY, self.odometry(state, stamp_ns)),
                     (topics.FUEL, self.fuel(state, stamp_ns)), (topics.LEDGER, self.ledger(state, stamp_ns))]
        if diagnostics is not None:
            payloads.append((topics.DIAGNOSTICS, self.diagnostics(state, stamp_ns, diagnostics)))
        payloads.append((topics.JOINT_STATES, self.joint_states(state, stamp_ns)))
        return payloads

    # ------------------------------------------------------------------ controller topics
    def torque_cmd(self, cmd: Any, stamp_ns: int) -> bytes:
        """``/powertrain/torque_cmd`` for a Command, stamped with the state it answers."""
        return self.torque_efforts(command_efforts(cmd), stamp_ns)

    def torque_efforts(self, efforts: Sequence[float], stamp_ns: int) -> bytes:
        """``/powertrain/torque_cmd`` of a command's efforts (``command_efforts``: N·m in the order
        of ``topics.COMMAND_NAMES``, mg1_lock 1.0 / 0.0)."""
        return _filled(self._cmd, self._cmd_stamp, stamp_ns, (self._cmd_effort, efforts))

    def target_speed(self, out: Any, stamp_ns: int) -> bytes:
        return _filled(self._target, self._target_stamp, stamp_ns, (self._target_x, (float(out.target_speed_mps),)))

    def demand(self, out: Any, stamp_ns: int) -> bytes:
        forces = (float(out.friction_brake_demand_nm), 0.0, 0.0, 0.0, float(out.wheel_torque_demand_nm), 0.0)
        return _filled(self._demand, self._demand_stamp, stamp_ns, (self._demand_vecs, forces))

    @staticmethod
    def regime(out: Any) -> bytes:
        """``/controller/regime`` (std_msgs/String): the regime's name."""
        return _text(out.regime.value)

    # ------------------------------------------------------------------ the run's record
    def vehicle(self) -> bytes:
        """``/powertrain/vehicle`` (std_msgs/String): :func:`vehicle_record` of the parameter set."""
        return _text(vehicle_record(self.params))

    @staticmethod
    def controller_config(settings: Any) -> bytes:
        """``/controller/config`` (std_msgs/String): :func:`controller_record` of ``settings``."""
        return _text(controller_record(settings))

    def record_payloads(self, settings: Any) -> list[tuple[str, bytes]]:
        """The run's record, ``(topic, bytes)`` in ``topics.RECORD_TOPICS`` order: the vehicle (the
        powertrain's) and the controller ``settings`` (the controller's)."""
        return [(topics.VEHICLE, self.vehicle()), (topics.CONTROLLER_CONFIG, self.controller_config(settings))]

    # ------------------------------------------------------------------ many messages at once
    # Row k of each method's (n, size) uint8 result is the bytes of the per-message method above for
    # the values of row k (``stamps_ns``: int ns, one per message, or their :class:`Stamps`).
    def clock_rows(self, stamps_ns: Any) -> np.ndarray:
        return _stamped_rows(_CLOCK, _CLOCK_STAMP, stamps_ns)

    def joint_states_rows(self, stamps_ns: Any, position: Any, velocity: Any, effort: Any) -> np.ndarray:
        """``position``, ``velocity``, ``effort``: ``(n, 5)``, the columns of :func:`joint_arrays`."""
        positions, velocities, efforts = self._js_arrays
        return _stamped_rows(self._js, self._js_stamp, stamps_ns,
                             (positions, (position,)), (velocities, (velocity,)), (efforts, (effort,)))

    def battery_rows(self, stamps_ns: Any, values: Any) -> np.ndarray:
        """``values``: ``(n, 7)``, the tuples of :func:`battery_values`."""
        v = np.asarray(values, dtype=float)
        voltage, current, charge, capacity, percentage, status, technology = v.T
        floats = np.column_stack((voltage, np.full(len(v), _NAN), current, charge, capacity, capacity, percentage))
        return _stamped_rows(self._bat, self._bat_stamp, stamps_ns, (self._bat_floats, (floats,)),
                             (self._bat_bytes, (status.astype(np.uint8), BATTERY_HEALTH, technology.astype(np.uint8), True)))

    def odometry_rows(self, stamps_ns: Any, distance_m: Any, speed_mps: Any) -> np.ndarray:
        return _stamped_rows(self._odo, self._odo_stamp, stamps_ns, (self._odo_x, (distance_m,)), (self._odo_v, (speed_mps,)))

    def fuel_rows(self, stamps_ns: Any, vectors: Any) -> np.ndarray:
        """``vectors``: ``(n, 3)``, the tuples of :func:`fuel_vector`."""
        return _stamped_rows(self._fuel, self._fuel_stamp, stamps_ns, (self._fuel_vec, (vectors,)))

    def ledger_rows(self, names: Sequence[str], stamps_ns: Any, values: Any) -> np.ndarray:
        """``names``: the ledger's entries (:func:`ledger_arrays`), the same in every message;
        ``values``: ``(n, len(names))``."""
        template, stamp, (values_slot,) = self._ledgers[tuple(names)]
        return _stamped_rows(template, stamp, stamps_ns, (values_slot, (values,)))

    def torque_efforts_rows(self, stamps_ns: Any, efforts: Any) -> np.ndarray:
        """``efforts``: ``(n, 5)``, rows of :func:`command_efforts`."""
        return _stamped_rows(self._cmd, self._cmd_stamp, stamps_ns, (self._cmd_effort, (efforts,)))

    def target_speed_rows(self, stamps_ns: Any, target_speed_mps: Any) -> np.ndarray:
        return _stamped_rows(self._target, self._target_stamp, stamps_ns, (self._target_x, (target_speed_mps,)))

    def demand_rows(self, stamps_ns: Any, friction_brake_demand_nm: Any, wheel_torque_demand_nm: Any) -> np.ndarray:
        brake = np.asarray(friction_brake_demand_nm, dtype=float)
        zeros = np.zeros_like(brake)
        forces = np.column_stack((brake, zeros, zeros, zeros, wheel_torque_demand_nm, zeros))
        return _stamped_rows(self._demand, self._demand_stamp, stamps_ns, (self._demand_vecs, (forces,)))

    # ------------------------------------------------------------------ diagnostics
    def diagnostics(self, state: Any, stamp_ns: int, diagnostics: Mapping[str, Any] | None = None) -> bytes:
        """``/diagnostics`` of ``state`` (``diagnostics``: the loop's counters): the one message of
        :meth:`diagnostics_rows`."""
        return self.diagnostics_rows([stamp_ns], diagnostic_columns(*state_diagnostic_fields(state, diagnostics)))[0]

    def diagnostics_rows(self, stamps_ns: Any, statuses: list) -> list[bytes]:
        """DiagnosticArray messages of :func:`~hybrid_sim.interface.messages.diagnostic_columns`'
        ``statuses`` (their value texts as UTF-8 strings), one per stamp: the strings of a column
        serialized column by column, each message joined from them."""
        stamp, count = self._diag_stamp, len(statuses)
        head = self._diag_heads.get(count)
        if head is None:
            body = bytearray(self._diag_head.body)
            body += bytes(-len(body) % 4) + _U32(count)
            head = self._diag_heads[count] = _ENCAPSULATION + bytes(body)
        rows = [[_filled(head, stamp, stamp_ns)] for stamp_ns in np.asarray(stamps_ns, dtype=np.int64).tolist()]
        sizes = [len(head) - len(_ENCAPSULATION)] * len(rows)  # offsets in the CDR body
        for levels, name, messages, values in statuses:
            # name, message, hardware_id, the count and the KeyValues, each 4-aligned: every string is
            # followed by its NUL and the padding to the next uint32 ...
            columns: list[Any] = [[self._keys[name]] * len(rows), [_padded_string(m.encode()) for m in messages],
                                  [self._hardware_id + _U32(len(values))] * len(rows)]
            for key, texts in values:
                columns += ([self._keys[key]] * len(rows), [_padded_string(text.encode()) for text in texts])
            if values:  # ... but the last: the next status starts with its level byte, unaligned
                columns[-1] = [_string(text.encode()) for text in values[-1][1]]
            for j, (level, parts) in enumerate(zip(levels, zip(*columns))):
                status = _LEVELS[level] + _ZEROS[-(sizes[j] + 1) & 3] + b"".join(parts)
                rows[j].append(status)
                sizes[j] += len(status)
        return [_pad4(b"".join(row)) for row in rows]


_NAN = float("nan")
_LEVELS = tuple(bytes([level]) for level in range(256))

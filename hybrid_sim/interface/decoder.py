"""The fields a node needs from a serialized JointState or BatteryState (into the dicts of
:mod:`hybrid_sim.interface.messages`, without rclpy's message object), a String's text, and source
times. ROS-free.

Any sender's layout is read: plain CDR (XCDR1) of either byte order. Other encapsulations raise
:class:`UnsupportedEncoding` (the caller falls back to rclpy); a truncated or inconsistent message
raises :class:`MalformedMessage`.
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Mapping
from typing import Any


class MalformedMessage(ValueError):
    """The bytes are not a valid plain-CDR message of the expected type."""


class UnsupportedEncoding(ValueError):
    """An encapsulation other than plain CDR (XCDR1) little- or big-endian."""


_HEADER = 4  # encapsulation: 2 bytes of representation id, 2 bytes of options
_ORDER = {b"\x00\x01": "<", b"\x00\x00": ">"}  # CDR_LE, CDR_BE
_struct = functools.lru_cache(maxsize=None)(struct.Struct)  # a handful of fixed formats
_TIME_LE = struct.Struct("<iI").unpack_from  # builtin_interfaces/Time: int32 sec, uint32 nanosec
_TIME_BE = struct.Struct(">iI").unpack_from


def _order(data: bytes) -> str:
    if len(data) < _HEADER:
        raise MalformedMessage(f"{len(data)} bytes: shorter than a CDR encapsulation header")
    order = _ORDER.get(bytes(data[:2]))
    if order is None:
        raise UnsupportedEncoding(f"CDR encapsulation {bytes(data[:2]).hex()} is not plain CDR (0000 or 0001)")
    return order


class _Reader:
    """Sequential reads, each primitive aligned to its size relative to the end of the header."""

    __slots__ = ("data", "pos", "order")

    def __init__(self, data: bytes, order: str) -> None:
        self.data, self.pos, self.order = data, _HEADER, order

    def take(self, fmt: str, size: int, align: int) -> tuple:
        """The fixed-format fields ``fmt``."""
        pos = self._advance(size, align)
        return _struct(self.order + fmt).unpack_from(self.data, pos)

    def _advance(self, size: int, align: int) -> int:
        pos = self.pos + (-(self.pos - _HEADER) % align)
        end = pos + size
        if end > len(self.data):
            raise MalformedMessage(f"message ends at byte {len(self.data)}, a field needs bytes {pos}..{end}")
        self.pos = end
        return pos

    def count(self) -> int:
        return self.take("I", 4, 4)[0]

    def string(self) -> str:
        n = self.count()
        pos = self.pos
        if n == 0 or pos + n > len(self.data):
            raise MalformedMessage(f"string of {n} bytes at byte {pos} does not fit a message of {len(self.data)}")
        self.pos = pos + n
        return bytes(self.data[pos:pos + n - 1]).decode("utf-8", errors="replace")

    def stamp(self) -> dict[str, int]:
        sec, nanosec = (_TIME_LE if self.order == "<" else _TIME_BE)(self.data, self._advance(8, 4))
        return {"sec": sec, "nanosec": nanosec}

    def doubles(self) -> list[float]:
        n = self.count()
        if n == 0:
            return []
        if n > len(self.data):
            raise MalformedMessage(f"sequence of {n} doubles in a message of {len(self.data)} bytes")
        pos = self._advance(8 * n, 8)
        # struct's own bounded format cache: a Struct kept per length would grow with every length a sender uses
        return list(struct.unpack_from(f"{self.order}{n}d", self.data, pos))


class JointStateReader:
    """Reads ``sensor_msgs/JointState`` bytes as ``{"header": {"stamp": {"sec", "nanosec"},
    "frame_id"}, "name", "position", "velocity", "effort"}`` (names a tuple of str, the arrays lists
    of float). A sender repeats its frame id and names in every message: when the bytes of that
    part equal the previous message's, they are not parsed again (a byte comparison)."""

    __slots__ = ("_layout",)

    def __init__(self) -> None:
        self._layout: tuple[str, bytes, str, tuple[str, ...], int] | None = None

    def __call__(self, data: bytes) -> dict[str, Any]:
        order = _order(data)
        r = _Reader(data, order)
        stamp = r.stamp()  # bytes 4..12
        layout = self._layout
        if layout is not None and layout[0] == order and data[12:layout[4]] == layout[1]:
            frame_id, names, r.pos = layout[2], layout[3], layout[4]
        else:
            frame_id = r.string()
            n = r.count()
            if n > len(data):
                raise MalformedMessage(f"{n} names in a message of {len(data)} bytes")
            names = tuple(r.string() for _ in range(n))
            self._layout = (order, bytes(data[12:r.pos]), frame_id, names, r.pos)
        position = r.doubles()
        velocity = r.doubles()
        effort = r.doubles()
        return {"header": {"stamp": stamp, "frame_id": frame_id}, "name": names, "position": position,
                "velocity": velocity, "effort": effort}


def battery_state(data: bytes) -> dict[str, Any]:
    """``sensor_msgs/BatteryState`` bytes as ``{"header": {"stamp", "frame_id"}, "voltage",
    "temperature", "current", "charge", "capacity", "design_capacity", "percentage"}`` (V, °C, A
    negative when discharging, A·h, A·h, A·h, 0..1: the float32 values as Python floats); the
    fields after them (status bytes, cell arrays, strings) are not read."""
    r = _Reader(data, _order(data))
    stamp = r.stamp()
    frame_id = r.string()
    voltage, temperature, current, charge, capacity, design_capacity, percentage = r.take("7f", 28, 4)
    return {"header": {"stamp": stamp, "frame_id": frame_id}, "voltage": voltage, "temperature": temperature,
            "current": current, "charge": charge, "capacity": capacity, "design_capacity": design_capacity,
            "percentage": percentage}


def string_data(data: bytes) -> str:
    """``std_msgs/String`` bytes as its ``data`` text (invalid UTF-8 replaced)."""
    return _Reader(data, _order(data)).string()


def source_stamp_ns(data: bytes) -> int | None:
    """Source time, ns, of the serialized message ``data`` of a type whose first field is a Header or
    a Time: the ``int32 sec, uint32 nanosec`` right after the encapsulation header, in plain CDR or
    CDR2 of either byte order (their leading fields lie alike). None for a buffer shorter than that
    or a negative time; another encapsulation raises :class:`UnsupportedEncoding`."""
    try:
        kind = data[1] if data[0] == 0 else -1
        if kind == 1 or kind == 7:  # CDR_LE, CDR2_LE
            sec, nanosec = _TIME_LE(data, 4)
        elif kind == 0 or kind == 6:  # CDR_BE, CDR2_BE
            sec, nanosec = _TIME_BE(data, 4)
        else:
            raise UnsupportedEncoding(f"CDR encapsulation {bytes(data[:2]).hex()} is not plain CDR or CDR2")
    except (IndexError, struct.error):  # shorter than the encapsulation header and a Time
        return None
    ns = sec * 1_000_000_000 + nanosec
    return ns if ns >= 0 else None


def stamp_ns_of(time: Mapping[str, int] | Any) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time`` dict or message."""
    if isinstance(time, Mapping):
        return int(time["sec"]) * 1_000_000_000 + int(time["nanosec"])
    return int(time.sec) * 1_000_000_000 + int(time.nanosec)

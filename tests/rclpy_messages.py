"""Test helper: rclpy messages from and to the plain dicts of :mod:`hybrid_sim.interface.messages`.

``fill_message(msg, data)`` sets every field named in ``data`` (recursively; nested messages as
dicts, sequences of messages as lists of dicts, ``byte`` fields from ``int``) and raises
``MessageFieldError`` naming the field when a key is not a field of the message; ``to_dict`` is its
inverse. rclpy's serialization of the filled message is the reference that the interface encoder's
and the bag's CDR are checked against.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from functools import lru_cache
from typing import Any

from rosidl_parser.definition import AbstractNestedType, NamespacedType

__all__ = ["MessageFieldError", "fill_message", "to_dict"]


class MessageFieldError(KeyError):
    """A dict names a field the message type does not have (or gives a bad value for one)."""

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0])


@lru_cache(maxsize=None)
def _plan(cls: Any) -> dict[str, tuple[str, Any]]:
    """field -> (kind, element class or None) of the rclpy message class ``cls``: kind in
    {'plain', 'octet', 'msg', 'msg_seq'}."""
    plan: dict[str, tuple[str, Any]] = {}
    for (field, type_text), slot in zip(cls.get_fields_and_field_types().items(), cls.SLOT_TYPES):
        if isinstance(slot, NamespacedType):
            plan[field] = ("msg", None)
        elif isinstance(slot, AbstractNestedType) and isinstance(slot.value_type, NamespacedType):
            vt = slot.value_type
            element = getattr(importlib.import_module(".".join(vt.namespaces)), vt.name)
            plan[field] = ("msg_seq", element)
        elif type_text == "octet":
            plan[field] = ("octet", None)
        else:
            plan[field] = ("plain", None)
    return plan


def fill_message(msg: Any, data: Mapping[str, Any]) -> Any:
    """Set the fields of the rclpy message ``msg`` from ``data``; returns ``msg``."""
    plan = _plan(type(msg))  # type: ignore[arg-type]  # mypy: type[Any] is not Hashable
    for field, value in data.items():
        try:
            kind, element = plan[field]
        except KeyError:
            raise MessageFieldError(f"{type(msg).__name__} has no field {field!r}") from None
        try:
            if kind == "msg":
                fill_message(getattr(msg, field), value)
            elif kind == "msg_seq":
                setattr(msg, field, [fill_message(element(), item) for item in value])
            elif kind == "octet":
                setattr(msg, field, bytes([int(value)]) if isinstance(value, int) else value)
            else:
                setattr(msg, field, value)
        except MessageFieldError:
            raise
        except (AssertionError, TypeError, ValueError) as exc:
            raise MessageFieldError(f"{type(msg).__name__}.{field}: bad value {value!r} ({exc})") from None
    return msg


def to_dict(msg: Any) -> dict[str, Any]:
    """The plain-dict form of an rclpy message (inverse of ``fill_message``; arrays as lists)."""
    out: dict[str, Any] = {}
    for field, (kind, _) in _plan(type(msg)).items():  # type: ignore[arg-type]  # as in fill_message
        value = getattr(msg, field)
        if kind == "msg":
            out[field] = to_dict(value)
        elif kind == "msg_seq":
            out[field] = [to_dict(v) for v in value]
        elif kind == "octet":
            out[field] = value[0] if isinstance(value, (bytes, bytearray)) else int(value)
        elif hasattr(value, "tolist"):
            out[field] = value.tolist()
        elif not isinstance(value, (str, bytes)) and hasattr(value, "__len__"):
            out[field] = list(value)
        else:
            out[field] = value
    return out

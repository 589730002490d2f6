"""CDR encoding of messages for the bag writer (docs/bags.md, "CDR"): bytes, rclpy messages, rosidl
dicts checked field by field. rclpy is imported lazily, so this module works without ROS.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Mapping
from typing import Any

from hybrid_sim.interface import topics as topic_contract
from hybrid_sim.bag import msgdefs
from hybrid_sim.bag.errors import DefinitionNotFoundError, MessageEncodeError

__all__ = [
    "rclpy_available",
    "message_class",
    "encode",
    "begins_with_stamp",
    "typestore",
    "shipped_typestore",
    "typestore_for",
]

@functools.lru_cache(maxsize=1)
def rclpy_available() -> bool:
    try:
        importlib.import_module("rclpy.serialization")
    except ImportError:
        return False
    return True


@functools.lru_cache(maxsize=None)
def message_class(type_name: str) -> type:
    """The rclpy message class of ``pkg/msg/Type`` (needs the ROS message packages)."""
    pkg, namespace, name = msgdefs.split_type_name(type_name)
    try:
        module = importlib.import_module(f"{pkg}.{namespace}")
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise MessageEncodeError(f"no Python message class for {type_name!r}: {exc}") from None


_INT_TYPES = frozenset({"byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64"})
_NUMPY_TYPES = {"bool": "bool", "byte": "uint8", "char": "uint8", "int8": "int8", "uint8": "uint8", "int16": "int16",
                "uint16": "uint16", "int32": "int32", "uint32": "uint32", "int64": "int64", "uint64": "uint64",
                "float32": "float32", "float64": "float64"}


@functools.lru_cache(maxsize=None)
def begins_with_stamp(type_name: str) -> bool:
    """True if the first field of ``type_name`` is a ``std_msgs/Header`` or a
    ``builtin_interfaces/Time``: its CDR then begins with the source time
    (:func:`hybrid_sim.interface.decoder.source_stamp_ns`). From rosbags' Jazzy type store, else
    from the rclpy message class (:class:`MessageEncodeError` if neither knows the type)."""
    definition = typestore().fielddefs.get(type_name)
    if definition is not None:
        fields = definition[1]
        return bool(fields) and fields[0][1][1] in ("std_msgs/msg/Header", "builtin_interfaces/msg/Time")
    rclpy_class: Any = message_class(type_name)
    types = list(rclpy_class.get_fields_and_field_types().values())
    return bool(types) and types[0] in ("std_msgs/Header", "builtin_interfaces/Time")


@functools.lru_cache(maxsize=1)
def typestore() -> Any:
    """rosbags' type store of ROS 2 Jazzy: the definitions of every standard message type."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


@functools.lru_cache(maxsize=1)
def shipped_typestore() -> Any:
    """rosbags' type store of the topic contract's types (and their fields' types) only, parsed
    from the shipped ``msg_defs/`` definitions: their hashes without loading :func:`typestore`."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    texts: dict[str, str] = {}
    for type_name in sorted(set(topic_contract.TOPIC_TYPES.values())):
        for name, text in msgdefs.split_full_text(msgdefs.shipped_full_text(type_name), type_name).items():
            texts.setdefault(name, text)
    types: dict[str, Any] = {}
    for name, text in texts.items():  # each type parsed once, not once per definition that holds it
        types.update(get_types_from_msg(text, name))
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    return store


def typestore_for(type_name: str) -> Any:
    """:func:`shipped_typestore` for a topic contract's type (if ``msg_defs/`` is found), else :func:`typestore`."""
    if type_name in topic_contract.TOPIC_TYPES.values():
        try:
            return shipped_typestore()
        except DefinitionNotFoundError:
            pass
    return typestore()


def _primitive(base: str, value: Any, where: str) -> Any:
    if base in ("string", "wstring"):
        ok = isinstance(value, str)
    elif base == "bool":
        ok = isinstance(value, (bool, int))
    elif base in _INT_TYPES:
        ok = (isinstance(value, int) and not isinstance(value, bool)) or hasattr(value, "__index__")
    else:
        ok = (isinstance(value, (int, float)) and not isinstance(value, bool)) or hasattr(value, "__float__")
    if not ok:
        raise MessageEncodeError(f"{where}: {type(value).__name__} {value!r} is not a valid {base}")
    return value


def _field(node: tuple, value: Any, where: str) -> Any:
    """A dict value as rosbags expects it for a field of kind ``node`` (rosbags' Nodetype tuples)."""
    import numpy as np
    from rosbags.interfaces import Nodetype

    kind, detail = node
    if kind == Nodetype.BASE:
        return _primitive(detail[0], value, where)
    if kind == Nodetype.NAME:
        if not isinstance(value, Mapping):
            raise MessageEncodeError(f"{where}: expected a dict for {detail}, got {type(value).__name__}")
        return _message(detail, value, where)
    element, size = detail
    if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__len__"):
        raise MessageEncodeError(f"{where}: expected a list, got {type(value).__name__}")
    if kind == Nodetype.ARRAY and len(value) != size:
        raise MessageEncodeError(f"{where}: expected {size} elements, got {len(value)}")
    items = [_field(element, item, f"{where}[{i}]") for i, item in enumerate(value)]
    if element[0] == Nodetype.BASE and element[1][0] in _NUMPY_TYPES:
        return np.array(items, dtype=_NUMPY_TYPES[element[1][0]])
    return items


def _default(node: tuple) -> Any:
    import numpy as np
    from rosbags.interfaces import Nodetype

    kind, detail = node
    if kind == Nodetype.BASE:
        return "" if detail[0] in ("string", "wstring") else (False if detail[0] == "bool" else 0)
    if kind == Nodetype.NAME:
        return _message(detail, {}, "")
    element, size = detail
    count = size if kind == Nodetype.ARRAY else 0
    if element[0] == Nodetype.BASE and element[1][0] in _NUMPY_TYPES:
        return np.zeros(count, dtype=_NUMPY_TYPES[element[1][0]])
    return [_default(element) for _ in range(count)]


def _message(type_name: str, values: Mapping[str, Any], where: str) -> Any:
    """The rosbags message of ``type_name`` from a rosidl-shaped dict (missing fields: defaults)."""
    store = typestore()
    try:
        fields = store.fielddefs[type_name][1]
    except KeyError:
        raise MessageEncodeError(f"{type_name}: not a ROS 2 Jazzy message type known to rosbags") from None
    names = {name for name, _ in fields}
    for key in values:
        if key not in names:
            raise MessageEncodeError(f"{where or type_name}: unknown field {key!r} (fields: {sorted(names)})")
    args = {name: (_field(node, values[name], f"{where}.{name}" if where else name) if name in values else _default(node))
            for name, node in fields}
    return store.types[type_name](**args)


def encode(type_name: str, message: Any) -> bytes:
    """CDR bytes of ``message`` (bytes, rclpy object or dict) as type ``type_name``."""
    if isinstance(message, (bytes, bytearray, memoryview)):
        data = bytes(message)
        if len(data) < 4:
            raise MessageEncodeError(f"{type_name}: serialized message of {len(data)} bytes is shorter than a CDR header")
        return data
    if isinstance(message, Mapping):
        msg = _message(type_name, message, "")
        try:
            return bytes(typestore().serialize_cdr(msg, type_name))
        except (TypeError, ValueError, OverflowError, AttributeError) as exc:  # e.g. an int out of range
            raise MessageEncodeError(f"cannot encode a dict as {type_name}: {type(exc).__name__}: {exc}") from None
    if hasattr(type(message), "get_fields_and_field_types"):
        if not rclpy_available():
            raise MessageEncodeError(f"an rclpy message ({type(message).__name__}) needs rclpy to serialize")
        from rclpy.serialization import serialize_message

        try:
            return serialize_message(message)
        except Exception as exc:
            raise MessageEncodeError(f"rclpy could not serialize {type(message).__name__}: {exc}") from None
    raise MessageEncodeError(
        f"cannot encode a {type(message).__name__} as {type_name}: pass bytes, an rclpy message or a dict"
    )

"""Message types by name: rclpy's classes (imported lazily, so this module works without ROS) and
rosbags' type stores (field definitions, RIHS01 hashes; docs/bags.md, "Message definitions").
"""

from __future__ import annotations

import functools
import importlib
from typing import Any

from hybrid_sim.interface import topics as topic_contract
from hybrid_sim.bag import msgdefs
from hybrid_sim.bag.errors import DefinitionNotFoundError, MessageEncodeError


@functools.lru_cache(maxsize=None)
def message_class(type_name: str) -> type:
    """The rclpy message class of ``pkg/msg/Type`` (needs the ROS message packages)."""
    pkg, namespace, name = msgdefs.split_type_name(type_name)
    try:
        module = importlib.import_module(f"{pkg}.{namespace}")
        return getattr(module, name)
    except (ImportError, AttributeError) as exc:
        raise MessageEncodeError(f"no Python message class for {type_name!r}: {exc}") from None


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

"""CDR encoding of messages for the bag writer, without hand-written CDR.

Three kinds of input are accepted:

* ``bytes``/``bytearray``/``memoryview``: already serialized CDR (what a raw subscription gets),
  stored unchanged;
* rclpy message objects: serialized with ``rclpy.serialization.serialize_message``;
* plain nested dicts in the rosidl shape (``{"header": {"stamp": {"sec", "nanosec"}, "frame_id"}}``):
  encoded with ``mcap_ros2``'s encoder built from the type's shipped message definition
  (``backend="auto"``/``"mcap_ros2"``), or converted to the rclpy class and serialized by rclpy
  (``backend="rclpy"``).

Why dicts default to ``mcap_ros2``: rclpy/Fast-CDR leaves alignment padding bytes uninitialized and
may append alignment bytes after a trailing empty sequence of 8-byte elements, so its output is not
reproducible byte for byte between runs; ``mcap_ros2`` writes zero padding. Both are valid XCDR1 and
decode to the same message (``tests/bag/test_cdr.py`` checks this both ways). rclpy is imported
lazily, so this module works without ROS.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Mapping
from typing import Any

from hybrid_sim.bag import msgdefs
from hybrid_sim.bag.errors import MessageEncodeError

__all__ = [
    "BACKENDS",
    "rclpy_available",
    "message_class",
    "dict_to_rclpy",
    "encode",
    "validate_dict",
    "source_stamp_ns",
]

BACKENDS = ("auto", "mcap_ros2", "rclpy")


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


def _set_fields(msg: Any, values: Mapping[str, Any], path: str) -> None:
    fields = msg.get_fields_and_field_types()
    for key, value in values.items():
        if key not in fields:
            raise MessageEncodeError(f"{path or type(msg).__name__}: unknown field {key!r} (fields: {sorted(fields)})")
        current = getattr(msg, key)
        if isinstance(value, Mapping):
            _set_fields(current, value, f"{path}.{key}" if path else key)
        elif isinstance(value, (list, tuple)) and value and isinstance(value[0], Mapping):
            field_type = fields[key]
            elem_type = field_type.split("<", 1)[1].rstrip(">").split(",")[0] if "<" in field_type else field_type.split("[")[0]
            elem_cls = message_class(elem_type if "/msg/" in elem_type else elem_type.replace("/", "/msg/", 1))
            items = []
            for i, item in enumerate(value):
                element = elem_cls()
                _set_fields(element, item, f"{path}.{key}[{i}]" if path else f"{key}[{i}]")
                items.append(element)
            setattr(msg, key, items)
        else:
            if fields[key] == "octet" and isinstance(value, int):
                value = bytes([value])  # rosidl `byte` is bytes of length 1 in rclpy, an int in dicts
            elif fields[key].startswith("sequence<octet") and isinstance(value, (list, tuple)):
                value = [bytes([v]) if isinstance(v, int) else v for v in value]
            try:
                setattr(msg, key, value)
            except (TypeError, ValueError, AssertionError) as exc:
                raise MessageEncodeError(f"field {path + '.' if path else ''}{key} = {value!r}: {exc}") from None


def dict_to_rclpy(type_name: str, values: Mapping[str, Any]) -> Any:
    """Build an rclpy message of ``type_name`` from a rosidl-shaped nested dict."""
    msg = message_class(type_name)()
    _set_fields(msg, values, "")
    return msg


_INT_TYPES = {"byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64"}
_FLOAT_TYPES = {"float32", "float64"}
_FLOATISH = frozenset({float, int})
_INTISH = frozenset({int})


@functools.lru_cache(maxsize=None)
def _msgdefs(type_name: str) -> dict[str, Any]:
    """``pkg/Type`` -> parsed MessageSpecification of every type in the definition (mcap_ros2's parser)."""
    from mcap_ros2._dynamic import _for_each_msgdef

    specs: dict[str, Any] = {}
    _for_each_msgdef(type_name, msgdefs.full_text(type_name), lambda _full, short, spec: specs.setdefault(short, spec))
    return specs


def _check_value(field_type: Any, value: Any, where: str, specs: dict[str, Any]) -> None:
    base = field_type.type
    if field_type.is_primitive_type():
        if base == "string" or base == "wstring":
            ok = isinstance(value, str)
        elif base == "bool":
            ok = isinstance(value, (bool, int))
        elif base in _INT_TYPES:
            ok = isinstance(value, (int, bytes)) and not isinstance(value, bool) or hasattr(value, "__index__")
        elif base in _FLOAT_TYPES:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) or hasattr(value, "__float__")
        else:
            ok = True
        if not ok:
            raise MessageEncodeError(f"{where}: {type(value).__name__} {value!r} is not a valid {base}")
        return
    spec = specs.get(f"{field_type.pkg_name}/{base}")
    if spec is None or not isinstance(value, Mapping):
        raise MessageEncodeError(f"{where}: expected a dict for {field_type.pkg_name}/{base}, got {type(value).__name__}")
    _check_dict(spec, value, where, specs)


def _check_dict(spec: Any, values: Mapping[str, Any], where: str, specs: dict[str, Any]) -> None:
    fields = {f.name: f.type for f in spec.fields}
    for key, value in values.items():
        if key not in fields:
            raise MessageEncodeError(f"{where or spec.msg_name}: unknown field {key!r} (fields: {sorted(fields)})")
        field_type = fields[key]
        path = f"{where}.{key}" if where else key
        if field_type.is_array:
            if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__len__"):
                raise MessageEncodeError(f"{path}: expected a list for {field_type}, got {type(value).__name__}")
            if field_type.array_size is not None and not field_type.is_upper_bound and len(value) != field_type.array_size:
                raise MessageEncodeError(f"{path}: expected {field_type.array_size} elements, got {len(value)}")
            base = field_type.type
            if field_type.is_primitive_type() and (base in _FLOAT_TYPES or base in _INT_TYPES):
                # fast path for numeric arrays (covariances, joint vectors): one pass over the types
                number_types = _FLOATISH if base in _FLOAT_TYPES else _INTISH
                if all(type(item) in number_types for item in value):
                    continue
            for i, item in enumerate(value):
                _check_value(field_type, item, f"{path}[{i}]", specs)
        else:
            _check_value(field_type, value, path, specs)


def _allowed_types(base: str) -> frozenset:
    if base in ("string", "wstring"):
        return frozenset({str})
    if base == "bool":
        return frozenset({bool})
    if base in ("byte", "char"):
        return frozenset({int, bytes})
    if base in _INT_TYPES:
        return frozenset({int})
    return frozenset({float, int})


def _compile(spec: Any, specs: dict[str, Any]) -> Any:
    """A fast yes/no check of a dict against ``spec`` (plain Python types only)."""
    checkers: dict[str, Any] = {}
    for f in spec.fields:
        t = f.type
        if t.is_primitive_type():
            allowed = _allowed_types(t.type)

            def elem(v, a=allowed):
                return type(v) in a
        else:
            sub = _compile(specs[f"{t.pkg_name}/{t.type}"], specs)

            def elem(v, s=sub):
                return type(v) is dict and s(v)
        if t.is_array:
            size = t.array_size if (t.array_size is not None and not t.is_upper_bound) else None

            def check_array(v, e=elem, n=size):
                return type(v) in (list, tuple) and (n is None or len(v) == n) and all(map(e, v))

            checkers[f.name] = check_array
        else:
            checkers[f.name] = elem

    def check(values: Mapping[str, Any]) -> bool:
        for key, value in values.items():
            checker = checkers.get(key)
            if checker is None or not checker(value):
                return False
        return True

    return check


@functools.lru_cache(maxsize=None)
def _fast_validator(type_name: str) -> Any:
    pkg, _, name = msgdefs.split_type_name(type_name)
    specs = _msgdefs(type_name)
    return _compile(specs[f"{pkg}/{name}"], specs)


def validate_dict(type_name: str, values: Mapping[str, Any]) -> None:
    """Raise :class:`MessageEncodeError` naming the field if ``values`` does not fit ``type_name``
    (unknown field, wrong kind of value, wrong fixed array length). Missing fields take defaults.

    A compiled check accepts the plain-Python case quickly; anything it does not accept (an error,
    or e.g. numpy scalars) goes through the detailed check, which names the offending field."""
    if _fast_validator(type_name)(values):
        return
    pkg, _, name = msgdefs.split_type_name(type_name)
    specs = _msgdefs(type_name)
    _check_dict(specs[f"{pkg}/{name}"], values, "", specs)


@functools.lru_cache(maxsize=None)
def _mcap_ros2_encoder(type_name: str):
    from mcap_ros2._dynamic import serialize_dynamic

    return serialize_dynamic(type_name, msgdefs.full_text(type_name))[type_name]


def encode(type_name: str, message: Any, backend: str = "auto") -> bytes:
    """CDR bytes of ``message`` (bytes, rclpy object or dict) as type ``type_name``."""
    if backend not in BACKENDS:
        raise ValueError(f"CDR backend must be one of {BACKENDS}, got {backend!r}")
    if isinstance(message, (bytes, bytearray, memoryview)):
        data = bytes(message)
        if len(data) < 4:
            raise MessageEncodeError(f"{type_name}: serialized message of {len(data)} bytes is shorter than a CDR header")
        return data
    if isinstance(message, Mapping):
        if backend == "rclpy":
            if not rclpy_available():
                raise MessageEncodeError("CDR backend 'rclpy' requested but rclpy is not importable")
            message = dict_to_rclpy(type_name, message)
        else:
            validate_dict(type_name, message)
            try:
                return bytes(_mcap_ros2_encoder(type_name)(message))
            except MessageEncodeError:
                raise
            except Exception as exc:  # mcap_ros2 raises plain exceptions on bad field values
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


def _get(obj: Any, key: str) -> Any:
    if isinstance(obj, Mapping):
        return obj.get(key)
    return getattr(obj, key, None)


def _time_ns(stamp: Any) -> int | None:
    if stamp is None:
        return None
    sec, nanosec = _get(stamp, "sec"), _get(stamp, "nanosec")
    if sec is None or nanosec is None:
        return None
    return int(sec) * 1_000_000_000 + int(nanosec)


def source_stamp_ns(message: Any) -> int | None:
    """The source time of a dict or rclpy message: ``header.stamp``, or ``clock`` of a Clock."""
    if isinstance(message, (bytes, bytearray, memoryview)):
        return None
    header = _get(message, "header")
    if header is not None:
        return _time_ns(_get(header, "stamp"))
    return _time_ns(_get(message, "clock"))

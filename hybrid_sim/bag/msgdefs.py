"""Message types by name (docs/bags.md, "Message definitions"): their definitions as rosbag2 (Jazzy)
stores them in a bag's schemas (rosbag2's ``get_full_text``, built from installed ``.msg`` files or
loaded from the shipped ``msg_defs/``), their RIHS01 hashes and fields from rosbags' type stores,
and rclpy's classes (imported lazily: this module works without ROS).
"""

from __future__ import annotations

import functools
import importlib
import json
import os
import re
import sys
import sysconfig
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from hybrid_sim.interface import topics as topic_contract
from hybrid_sim.bag.errors import DefinitionNotFoundError, MessageEncodeError

SEPARATOR = "=" * 80

# rosbag2_cpp local_message_definition_source.cpp: MSG_FIELD_TYPE_REGEX and PRIMITIVE_TYPES.
_MSG_FIELD_TYPE_RE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
PRIMITIVE_TYPES = frozenset(
    {
        "bool", "byte", "char", "float32", "float64", "int8", "uint8",
        "int16", "uint16", "int32", "uint32", "int64", "uint64", "string",
    }
)
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_RE = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")

# Where the shipped definitions are installed (pyproject data-files) below a prefix.
_SHARE_SUBDIR = Path("share") / "hybrid_sim" / "msg_defs"


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``'pkg/msg/Type'`` or ``'pkg/Type'`` -> ``(pkg, 'msg', Type)``; ValueError names the input."""
    match = _TYPE_RE.match(type_name)
    if not match:
        raise ValueError(f"not a ROS message type name (pkg/msg/Type): {type_name!r}")
    pkg, namespace, name = match.groups()
    return pkg, namespace or "msg", name


def parse_msg_dependencies(text: str, package_context: str) -> list[str]:
    """The non-primitive field types of a ``.msg`` text, as rosbag2 finds them, sorted."""
    deps: set[str] = set()
    for match in _MSG_FIELD_TYPE_RE.finditer(text):
        field_type = match.group(1)
        if field_type in PRIMITIVE_TYPES:
            continue
        deps.add(field_type if "/" in field_type else f"{package_context}/{field_type}")
    return sorted(deps)  # std::set<std::string> order: byte-wise, like Python's str order


def find_msg_file(type_name: str, prefixes: Iterable[Path] | None = None) -> Path:
    """The installed ``share/<pkg>/<ns>/<Type>.msg`` of a type, from the first of ``prefixes`` that has it."""
    pkg, namespace, name = split_type_name(type_name)
    if prefixes is None:  # $AMENT_PREFIX_PATH's entries, then sys.prefix and sys.base_prefix
        prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
        for extra in (sys.prefix, sys.base_prefix):
            if Path(extra) not in prefixes:
                prefixes.append(Path(extra))
    searched = []
    for prefix in prefixes:
        candidate = Path(prefix) / "share" / pkg / namespace / f"{name}.msg"
        if candidate.is_file():
            return candidate
        searched.append(str(candidate))
    raise DefinitionNotFoundError(
        f"no .msg file for {type_name!r}; looked in: {', '.join(searched) or '(no prefixes)'}"
    )


def build_full_text(root_type: str, load_text: Callable[[str], str]) -> str:
    """rosbag2's concatenated ``ros2msg`` definition of ``root_type`` (``load_text``: the verbatim
    ``.msg`` text of ``pkg/Type`` or ``pkg/msg/Type``)."""
    seen: set[str] = set()

    def append_recursive(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise DefinitionNotFoundError(f"recursion too deep resolving the definition of {root_type!r}")
        pkg, _, _ = split_type_name(type_name)
        text = load_text(type_name)
        result = text
        for dep in parse_msg_dependencies(text, pkg):
            if dep not in seen:
                seen.add(dep)
                result += "\n" + SEPARATOR + "\n" + f"MSG: {dep}\n" + append_recursive(dep, depth - 1)
        return result

    return append_recursive(root_type, 50)


def split_full_text(text: str, root_type: str) -> dict[str, str]:
    """The ``.msg`` text of each type of a concatenated definition (:func:`build_full_text`'s):
    ``root_type``'s, then each ``MSG:`` section's, by type name."""
    root, *sections = text.split(f"\n{SEPARATOR}\nMSG: ")
    texts = {root_type: root}
    for section in sections:
        name, _, body = section.partition("\n")
        texts.setdefault(name, body)
    return texts


def _read_verbatim(path: Path) -> str:
    return path.read_bytes().decode("utf-8")


def installed_full_text(type_name: str, prefixes: Iterable[Path] | None = None) -> str:
    """The concatenated definition built from the installed ``.msg`` files (what rosbag2 writes)."""
    prefix_list = None if prefixes is None else list(prefixes)
    return build_full_text(type_name, lambda t: _read_verbatim(find_msg_file(t, prefix_list)))


def installed_type_hash(type_name: str, prefixes: Iterable[Path] | None = None) -> str:
    """The ``RIHS01_…`` hash of a type from its installed ``share/<pkg>/msg/<Type>.json``."""
    pkg, namespace, name = split_type_name(type_name)
    msg_file = find_msg_file(type_name, prefixes)
    json_file = msg_file.with_suffix(".json")
    try:
        data = json.loads(json_file.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise DefinitionNotFoundError(f"cannot read type description {json_file}: {exc}") from None
    wanted = f"{pkg}/{namespace}/{name}"
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == wanted:
            return str(entry["hash_string"])
    raise DefinitionNotFoundError(f"{json_file} has no type hash for {wanted!r}")


def definition_file_name(type_name: str) -> str:
    """File name of a type in ``msg_defs/``: ``sensor_msgs/msg/JointState`` -> ``sensor_msgs__msg__JointState.msg``."""
    pkg, namespace, name = split_type_name(type_name)
    return f"{pkg}__{namespace}__{name}.msg"


def msg_defs_dirs() -> list[Path]:
    """Candidate ``msg_defs`` folders, in the search order of docs/bags.md: the checkout's, then
    ``<prefix>/share/hybrid_sim/msg_defs`` of the install prefix, ``sys.prefix``, the user scheme
    and every ``$AMENT_PREFIX_PATH`` entry."""
    here = Path(__file__).resolve()
    dirs = [here.parents[2] / "msg_defs"]
    prefixes = []
    if len(here.parents) > 5:  # <prefix>/lib/pythonX.Y/site-packages/hybrid_sim/bag/msgdefs.py
        prefixes.append(here.parents[5])
    prefixes.append(Path(sys.prefix))
    try:
        prefixes.append(Path(sysconfig.get_path("data", f"{os.name}_user")))
    except KeyError:  # pragma: no cover - platform without a user scheme
        pass
    prefixes += [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for prefix in prefixes:
        if prefix / _SHARE_SUBDIR not in dirs:
            dirs.append(prefix / _SHARE_SUBDIR)
    return dirs


@functools.lru_cache(maxsize=None)
def shipped_full_text(type_name: str) -> str:
    """The shipped concatenated definition of a type (``msg_defs/<pkg>__msg__<Type>.msg``)."""
    file_name = definition_file_name(type_name)
    for directory in msg_defs_dirs():
        candidate = directory / file_name
        if candidate.is_file():
            return _read_verbatim(candidate)
    raise DefinitionNotFoundError(
        f"no shipped definition {file_name} for {type_name!r}; looked in: "
        + ", ".join(str(d) for d in msg_defs_dirs())
    )


def full_text(type_name: str) -> str:
    """The definition to put in a bag: the shipped one, else one built from installed ``.msg`` files."""
    try:
        return shipped_full_text(type_name)
    except DefinitionNotFoundError:
        return installed_full_text(type_name)


@functools.lru_cache(maxsize=None)
def message_class(type_name: str) -> type:
    """The rclpy message class of ``pkg/msg/Type`` (needs the ROS message packages)."""
    pkg, namespace, name = split_type_name(type_name)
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
        for name, text in split_full_text(shipped_full_text(type_name), type_name).items():
            texts.setdefault(name, text)
    types: dict[str, Any] = {}
    for name, text in texts.items():  # each type parsed once, not once per definition that holds it
        types.update(get_types_from_msg(text, name))
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    return store


@functools.lru_cache(maxsize=1)
def shipped_type_hashes() -> dict[str, str]:
    """The RIHS01 hashes of the topic contract's types (:func:`shipped_typestore`'s). Kept in a file
    of the cache folder (``hybrid_sim.jit.cache_base()``) named by a digest of their shipped
    definitions, and written there when it is missing or unreadable, so that a new process does not
    parse and register the definitions for them (~40 ms of a bag's set-up; benchmarks/README.md).
    The hash is REP 2011's, a function of the definitions alone. DefinitionNotFoundError without
    ``msg_defs/``."""
    import hashlib

    from hybrid_sim import jit

    names = sorted(set(topic_contract.TOPIC_TYPES.values()))
    digest = hashlib.sha1()
    for name in names:
        digest.update(f"{name}\n{shipped_full_text(name)}\n".encode())
    path = jit.cache_base() / f"type-hashes-{digest.hexdigest()[:16]}.json"
    try:
        kept = json.loads(path.read_text(encoding="utf-8"))
        if (isinstance(kept, dict) and sorted(kept) == names
                and all(isinstance(v, str) and v.startswith("RIHS01_") for v in kept.values())):
            return kept
    except (OSError, ValueError):
        pass
    store = shipped_typestore()
    hashes = {name: store.hash_rihs01(name) for name in names}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        partial.write_text(json.dumps(hashes, sort_keys=True), encoding="utf-8")
        os.replace(partial, path)  # whole or absent, for a process that reads it meanwhile
    except OSError:
        pass  # a read-only cache: computed again by the next process
    return hashes


def type_hash(type_name: str) -> str:
    """RIHS01 hash of a type: the shipped one (:func:`shipped_type_hashes`), else rosbags' Jazzy
    store's (:func:`typestore`), else the installed type description's, else ``""``."""
    if type_name in topic_contract.TOPIC_TYPES.values():
        try:
            return shipped_type_hashes()[type_name]
        except DefinitionNotFoundError:
            pass
    store = typestore()
    if type_name in store.types:
        return store.hash_rihs01(type_name)
    try:
        return installed_type_hash(type_name)
    except Exception:  # noqa: BLE001 - no description installed: rosbag2 would record "" as well
        return ""


def shipped_type_hash(type_name: str) -> str | None:
    """:func:`type_hash` of a type whose definition ``msg_defs/`` ships (the topic contract's), else None."""
    return type_hash(type_name) if type_name in topic_contract.TOPIC_TYPES.values() else None

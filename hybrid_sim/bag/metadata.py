"""rosbag2 metadata (version 9, as ROS 2 Jazzy writes it) and QoS profile serialization: the keys
and layout are in docs/bags.md ("Layout"). Pure Python.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from hybrid_sim.bag.errors import BagPathError, BagReadError
from hybrid_sim.safe_yaml import YamlError, bounded_repr, dump_yaml, load_yaml, load_yaml_file

METADATA_VERSION = 9
METADATA_FILE = "metadata.yaml"
# rosbag2's "not set" starting time (std::chrono::nanoseconds::max()) and RMW_DURATION_INFINITE.
INT64_MAX = 2**63 - 1
INFINITE_NS = 9223372036 * 10**9 + 854775807

# The policies' names; by value, the rmw enums (rmw/types.h), as rosbag2 metadata version 8 wrote them.
_RMW_ENUMS = {
    "history": ("system_default", "keep_last", "keep_all", "unknown"),
    "reliability": ("system_default", "reliable", "best_effort", "unknown", "best_available"),
    "durability": ("system_default", "transient_local", "volatile", "unknown", "best_available"),
    "liveliness": ("system_default", "automatic", "unknown", "manual_by_topic", "unknown", "best_available"),
}


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile as rosbag2 v9 records it (strings for the policies; from the graph,
    ``history: unknown`` and ``depth: 0``, as ``ros2 bag record`` writes it). Its YAML mapping has
    the fields in this order, each ``*_ns`` as ``<name>: {sec, nsec}``."""

    history: str = "unknown"
    depth: int = 0
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = "automatic"
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, allowed in _RMW_ENUMS.items():
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(f"QoS {name} {value!r} is not one of {sorted(set(allowed))}")
        if self.depth < 0:
            raise ValueError(f"QoS depth must be >= 0, got {self.depth}")

    def to_node(self) -> dict[str, Any]:
        node: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.endswith("_ns"):
                node[f.name[:-3]] = {"sec": value // 10**9, "nsec": value % 10**9}
            else:
                node[f.name] = value
        return node

    @classmethod
    def from_node(cls, node: Mapping[str, Any]) -> QosProfile:
        """From the v9 mapping; the policies may also be rmw enum numbers, as metadata version 8 wrote them."""
        values: dict[str, Any] = {}
        for f in fields(cls):
            if f.name.endswith("_ns"):
                duration = node.get(f.name[:-3])  # absent: the field's default, INFINITE_NS
                values[f.name] = int(duration["sec"]) * 10**9 + int(duration["nsec"]) if duration else f.default
            elif f.name in _RMW_ENUMS:
                value = node.get(f.name, f.default)
                if isinstance(value, int) or (isinstance(value, str) and value.isdigit()):
                    names = _RMW_ENUMS[f.name]
                    value = names[int(value)] if int(value) < len(names) else "unknown"
                values[f.name] = str(value).lower()
        return cls(depth=int(node.get("depth", 0)),
                   avoid_ros_namespace_conventions=bool(node.get("avoid_ros_namespace_conventions", False)), **values)


def serialize_qos_profiles(profiles: Iterable[QosProfile]) -> str:
    """The ``offered_qos_profiles`` channel metadata string (rosbag2 ``serialize_rclcpp_qos_vector``)."""
    return _serialized_qos_profiles(tuple(profiles))


@functools.lru_cache(maxsize=64)
def _serialized_qos_profiles(profiles: tuple[QosProfile, ...]) -> str:
    """:func:`serialize_qos_profiles`, kept per set of (frozen) profiles: a bag's topics mostly share one."""
    return dump_yaml([p.to_node() for p in profiles])


def parse_qos_profiles(text: str) -> list[QosProfile]:
    """Inverse of :func:`serialize_qos_profiles` (also accepts an empty string)."""
    if not text.strip():
        return []
    try:
        nodes = load_yaml(text, "offered_qos_profiles")
    except YamlError as exc:
        raise BagReadError(str(exc)) from None
    if not isinstance(nodes, list):
        raise BagReadError(f"offered_qos_profiles is not a YAML list: {bounded_repr(text)}")
    return [_qos_profile(n) for n in nodes]


def _qos_profile(node: Any) -> QosProfile:
    if not isinstance(node, Mapping):
        raise BagReadError(f"an offered QoS profile is not a mapping: {bounded_repr(node)}")
    try:
        return QosProfile.from_node(node)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise BagReadError(f"an offered QoS profile has a bad field ({type(exc).__name__})") from None


# --- BagMetadata -------------------------------------------------------------------------------


@dataclass
class TopicInfo:
    name: str
    type: str
    offered_qos_profiles: list[QosProfile] = field(default_factory=list)
    type_description_hash: str = ""
    serialization_format: str = "cdr"
    message_count: int = 0

    def to_node(self) -> dict[str, Any]:
        return {
            "topic_metadata": {
                "name": self.name,
                "type": self.type,
                "serialization_format": self.serialization_format,
                "offered_qos_profiles": [p.to_node() for p in self.offered_qos_profiles],
                "type_description_hash": self.type_description_hash,
            },
            "message_count": self.message_count,
        }


@dataclass
class BagMetadata:
    """The fields of rosbag2's ``BagMetadata`` that Jazzy serializes (version 9)."""

    relative_file_paths: list[str]
    topics: list[TopicInfo] = field(default_factory=list)
    starting_time_ns: int = INT64_MAX
    duration_ns: int = 0
    message_count: int = 0
    storage_identifier: str = "mcap"
    compression_format: str = ""
    compression_mode: str = ""
    custom_data: dict[str, str] = field(default_factory=dict)
    ros_distro: str = field(default_factory=lambda: os.environ.get("ROS_DISTRO") or "jazzy")
    version: int = METADATA_VERSION

    def observe(self, log_time_ns: int) -> None:
        """Account for one message received at ``log_time_ns`` (rosbag2 SequentialWriter logic)."""
        if self.message_count == 0 or log_time_ns < self.starting_time_ns:
            end = self.starting_time_ns + self.duration_ns if self.message_count else log_time_ns
            self.starting_time_ns = log_time_ns
            self.duration_ns = max(end - log_time_ns, 0)
        else:
            self.duration_ns = max(self.duration_ns, log_time_ns - self.starting_time_ns)
        self.message_count += 1

    def to_node(self) -> dict[str, Any]:
        files = [
            {
                "path": path,
                "starting_time": {"nanoseconds_since_epoch": self.starting_time_ns},
                "duration": {"nanoseconds": self.duration_ns},
                "message_count": self.message_count,
            }
            for path in self.relative_file_paths
        ]
        return {
            "version": self.version,
            "storage_identifier": self.storage_identifier,
            "duration": {"nanoseconds": self.duration_ns},
            "starting_time": {"nanoseconds_since_epoch": self.starting_time_ns},
            "message_count": self.message_count,
            "topics_with_message_count": [t.to_node() for t in self.topics],
            "compression_format": self.compression_format,
            "compression_mode": self.compression_mode,
            "relative_file_paths": list(self.relative_file_paths),
            "files": files,
            "custom_data": dict(self.custom_data),
            "ros_distro": self.ros_distro,
        }

    def serialized(self) -> str:
        """``serialized_metadata`` of the MCAP ``rosbag2`` metadata record."""
        return dump_yaml(self.to_node())

    def metadata_yaml(self) -> str:
        """Contents of ``metadata.yaml``."""
        return dump_yaml({"rosbag2_bagfile_information": self.to_node()})

    @classmethod
    def from_node(cls, node: Any) -> BagMetadata:
        """Build from the parsed ``rosbag2_bagfile_information`` mapping; a wrong shape is one
        :class:`BagReadError` naming the field (values are never formatted in full)."""
        node = _mapping(node, "rosbag2_bagfile_information")
        topics = []
        for i, entry in enumerate(_list(node.get("topics_with_message_count"), "topics_with_message_count")):
            where = f"topics_with_message_count[{i}]"
            entry = _mapping(entry, where)
            tm = _mapping(entry.get("topic_metadata"), where + ".topic_metadata")
            topics.append(
                TopicInfo(
                    name=_string(tm.get("name"), where + ".topic_metadata.name"),
                    type=_string(tm.get("type"), where + ".topic_metadata.type"),
                    serialization_format=_string(tm.get("serialization_format", "cdr"), where + ".serialization_format"),
                    offered_qos_profiles=_qos_from_yaml_value(tm.get("offered_qos_profiles")),
                    type_description_hash=_string(tm.get("type_description_hash") or "", where + ".type_description_hash"),
                    message_count=_integer(entry.get("message_count", 0), where + ".message_count"),
                )
            )
        paths = [_string(p, f"relative_file_paths[{i}]") for i, p in enumerate(_list(node.get("relative_file_paths"), "relative_file_paths"))]
        custom = node.get("custom_data")
        custom = {} if custom is None else _mapping(custom, "custom_data")
        return cls(
            relative_file_paths=paths,
            topics=topics,
            starting_time_ns=_integer(_mapping(node.get("starting_time"), "starting_time").get("nanoseconds_since_epoch"), "starting_time.nanoseconds_since_epoch"),
            duration_ns=_integer(_mapping(node.get("duration"), "duration").get("nanoseconds"), "duration.nanoseconds"),
            message_count=_integer(node.get("message_count"), "message_count"),
            storage_identifier=_string(node.get("storage_identifier", ""), "storage_identifier"),
            compression_format=_string(node.get("compression_format") or "", "compression_format"),
            compression_mode=_string(node.get("compression_mode") or "", "compression_mode"),
            custom_data={_string(k, "custom_data key"): _scalar_text(v, f"custom_data[{bounded_repr(k, 40)}]") for k, v in custom.items()},
            ros_distro=_string(node.get("ros_distro") or "", "ros_distro"),
            version=_integer(node.get("version"), "version"),
        )


def _expect(value: Any, where: str, ok: bool, kind: str) -> Any:
    """``value`` if ``ok``, else a BagReadError saying that field ``where`` must be ``kind``."""
    if not ok:
        raise BagReadError(f"rosbag2 metadata field {where} must be {kind}, not {bounded_repr(value, 40)}")
    return value


def _mapping(value: Any, where: str) -> Mapping[str, Any]:
    return _expect(value, where, isinstance(value, Mapping), "a mapping")


def _list(value: Any, where: str) -> list[Any]:
    return [] if value is None else _expect(value, where, isinstance(value, list), "a list")


def _string(value: Any, where: str) -> str:
    return _expect(value, where, isinstance(value, str), "a string")


def _scalar_text(value: Any, where: str) -> str:
    return str(_expect(value, where, not isinstance(value, (Mapping, list)), "a scalar"))


def _integer(value: Any, where: str) -> int:
    return _expect(value, where, isinstance(value, int) and not isinstance(value, bool), "an integer")


def _qos_from_yaml_value(value: Any) -> list[QosProfile]:
    if isinstance(value, str):  # metadata version <= 8 stored the list as a YAML string ("" = none)
        return parse_qos_profiles(value)
    return [_qos_profile(n) for n in _list(value, "offered_qos_profiles")]


def write_metadata_yaml(bag_dir: str | os.PathLike[str], metadata: BagMetadata) -> None:
    """Write ``<bag_dir>/metadata.yaml`` atomically (temporary file, fsync, rename; the temporary
    file is removed when any step fails)."""
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_name(METADATA_FILE + ".tmp")
    try:
        with open(tmp, "w", encoding="utf-8", newline="\n") as handle:
            handle.write(metadata.metadata_yaml())
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def read_metadata_yaml(bag_dir: str | os.PathLike[str]) -> BagMetadata:
    """Parse ``<bag_dir>/metadata.yaml`` (bounded YAML, validated shape; one-line :class:`BagReadError`)."""
    path = Path(bag_dir) / METADATA_FILE
    try:
        node = load_yaml_file(path)
    except YamlError as exc:
        raise BagReadError(str(exc)) from None
    if not isinstance(node, Mapping) or "rosbag2_bagfile_information" not in node:
        raise BagReadError(f"{path} has no rosbag2_bagfile_information")
    try:
        return BagMetadata.from_node(node["rosbag2_bagfile_information"])
    except BagReadError as exc:
        raise BagReadError(f"{path}: {exc}") from None


def resolve_bag_files(bag_dir: str | os.PathLike[str], relative_paths: Sequence[Any]) -> list[Path]:
    """The files a bag's metadata lists, each proven to lie inside ``bag_dir``. Refused
    (:class:`BagPathError`, one line): not a non-empty string, an absolute path, a ``..``
    component, a real location (symlinks followed) outside the real bag folder, a file listed twice."""
    folder = Path(bag_dir)
    real_folder = folder.resolve()
    out: list[Path] = []
    seen: set[Path] = set()
    for entry in relative_paths:
        shown = bounded_repr(entry, 200)
        if not isinstance(entry, str) or not entry or "\0" in entry:
            raise BagPathError(f"{folder / METADATA_FILE}: listed file {shown} is not a file name")
        rel = Path(entry)
        if rel.is_absolute():
            raise BagPathError(f"{folder / METADATA_FILE}: listed file {shown} is an absolute path; a bag's files must be inside the bag folder")
        if ".." in rel.parts:
            raise BagPathError(f"{folder / METADATA_FILE}: listed file {shown} leaves the bag folder (..)")
        real = (folder / rel).resolve()
        if real_folder not in real.parents:
            raise BagPathError(f"{folder / METADATA_FILE}: listed file {shown} resolves outside the bag folder (symlink)")
        if real in seen:
            raise BagPathError(f"{folder / METADATA_FILE}: file {shown} is listed twice")
        seen.add(real)
        out.append(folder / rel)
    return out

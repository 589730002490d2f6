"""rosbag2 metadata (version 9, as ROS 2 Jazzy writes it) and QoS profile serialization.

rosbag2 serializes its ``BagMetadata`` with yaml-cpp (``rosbag2_storage/yaml.hpp``, ``qos.cpp``).
The emitter here reproduces that layout: block style, two-space indentation, sequences indented
under their key, ``""`` for empty strings, ``~`` for an empty ``custom_data``, ``[]`` for empty
lists, keys in rosbag2's order. The same text (without the ``rosbag2_bagfile_information`` wrapper)
goes into the MCAP ``rosbag2`` metadata record as ``serialized_metadata``, and the QoS list into
each channel's ``offered_qos_profiles``. Pure Python.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hybrid_sim.bag.errors import BagReadError

__all__ = [
    "METADATA_VERSION",
    "METADATA_FILE",
    "INFINITE_NS",
    "QosProfile",
    "TopicInfo",
    "BagMetadata",
    "emit_yaml",
    "serialize_qos_profiles",
    "parse_qos_profiles",
    "write_metadata_yaml",
    "read_metadata_yaml",
]

METADATA_VERSION = 9
METADATA_FILE = "metadata.yaml"
# rosbag2's "not set" starting time (std::chrono::nanoseconds::max()) and RMW_DURATION_INFINITE.
INT64_MAX = 2**63 - 1
INFINITE_NS = 9223372036 * 10**9 + 854775807

_HISTORY = {"system_default", "keep_last", "keep_all", "unknown"}
_RELIABILITY = {"system_default", "reliable", "best_effort", "unknown", "best_available"}
_DURABILITY = {"system_default", "transient_local", "volatile", "unknown", "best_available"}
_LIVELINESS = {"system_default", "automatic", "manual_by_topic", "unknown", "best_available"}


def _duration_node(ns: int) -> dict[str, int]:
    return {"sec": ns // 10**9, "nsec": ns % 10**9}


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile as rosbag2 v9 records it (strings for the policies).

    Profiles read from the ROS graph carry ``history: unknown`` and ``depth: 0`` (DDS discovery
    does not tell history), which is what ``ros2 bag record`` writes.
    """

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
        for name, value, allowed in (
            ("history", self.history, _HISTORY),
            ("reliability", self.reliability, _RELIABILITY),
            ("durability", self.durability, _DURABILITY),
            ("liveliness", self.liveliness, _LIVELINESS),
        ):
            if value not in allowed:
                raise ValueError(f"QoS {name} {value!r} is not one of {sorted(allowed)}")
        if self.depth < 0:
            raise ValueError(f"QoS depth must be >= 0, got {self.depth}")

    def to_node(self) -> dict[str, Any]:
        return {
            "history": self.history,
            "depth": int(self.depth),
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration_node(self.deadline_ns),
            "lifespan": _duration_node(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration_node(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }

    @classmethod
    def from_node(cls, node: Mapping[str, Any]) -> QosProfile:
        def ns(key: str) -> int:
            value = node.get(key) or {"sec": 9223372036, "nsec": 854775807}
            return int(value["sec"]) * 10**9 + int(value["nsec"])

        return cls(
            history=str(node.get("history", "unknown")),
            depth=int(node.get("depth", 0)),
            reliability=str(node.get("reliability", "reliable")),
            durability=str(node.get("durability", "volatile")),
            deadline_ns=ns("deadline"),
            lifespan_ns=ns("lifespan"),
            liveliness=str(node.get("liveliness", "automatic")),
            liveliness_lease_duration_ns=ns("liveliness_lease_duration"),
            avoid_ros_namespace_conventions=bool(node.get("avoid_ros_namespace_conventions", False)),
        )


# --- a yaml-cpp-like block emitter -------------------------------------------------------------

_PLAIN_RE = re.compile(r"^[A-Za-z0-9_/][A-Za-z0-9_./ \-]*$")


def _reads_back_as_string(text: str) -> bool:
    """True if ``text`` written plain parses back as the same string (not a number, bool, null)."""
    try:
        return yaml.safe_load(text) == text
    except yaml.YAMLError:
        return False


def _scalar(value: Any) -> str:
    if value is None:
        return "~"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    if text == "":
        return '""'
    if _PLAIN_RE.match(text) and not text.endswith(" ") and _reads_back_as_string(text):
        return text
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _is_empty_collection(value: Any) -> bool:
    return isinstance(value, (Mapping, list, tuple)) and len(value) == 0


def _emit(value: Any, indent: int, lines: list[str], prefix: str) -> None:
    """Emit ``value`` whose first line starts with ``prefix`` (already indented)."""
    pad = " " * indent
    if isinstance(value, Mapping) and value:
        first = True
        for key, item in value.items():
            lead = prefix if first else pad
            first = False
            if isinstance(item, (Mapping, list, tuple)) and not _is_empty_collection(item):
                lines.append(f"{lead}{key}:")
                child_indent = indent + 2
                _emit(item, child_indent, lines, " " * child_indent)
            else:
                lines.append(f"{lead}{key}: {_inline(item)}")
    elif isinstance(value, (list, tuple)) and value:
        first = True
        for item in value:
            lead = prefix if first else pad
            first = False
            if isinstance(item, (Mapping, list, tuple)) and not _is_empty_collection(item):
                _emit(item, indent + 2, lines, f"{lead}- ")
            else:
                lines.append(f"{lead}- {_inline(item)}")
    else:
        lines.append(prefix + _inline(value))


def _inline(value: Any) -> str:
    if isinstance(value, Mapping):
        return "~" if not value else "{...}"
    if isinstance(value, (list, tuple)):
        return "[]"
    return _scalar(value)


def emit_yaml(value: Any) -> str:
    """Block YAML in yaml-cpp's ``YAML::Dump`` layout (no trailing newline, like yaml-cpp)."""
    lines: list[str] = []
    _emit(value, 0, lines, "")
    return "\n".join(lines)


def serialize_qos_profiles(profiles: Iterable[QosProfile]) -> str:
    """The ``offered_qos_profiles`` channel metadata string (rosbag2 ``serialize_rclcpp_qos_vector``)."""
    return emit_yaml([p.to_node() for p in profiles])


def parse_qos_profiles(text: str) -> list[QosProfile]:
    """Inverse of :func:`serialize_qos_profiles` (also accepts an empty string)."""
    if not text.strip():
        return []
    nodes = yaml.safe_load(text)
    if not isinstance(nodes, list):
        raise BagReadError(f"offered_qos_profiles is not a YAML list: {text[:80]!r}")
    return [QosProfile.from_node(n) for n in nodes]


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
        # rosbag2 has one FileInformation per file; this project writes a single file per bag.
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
        return emit_yaml(self.to_node())

    def metadata_yaml(self) -> str:
        """Contents of ``metadata.yaml``."""
        return emit_yaml({"rosbag2_bagfile_information": self.to_node()})

    @classmethod
    def from_node(cls, node: Mapping[str, Any]) -> BagMetadata:
        try:
            topics = [
                TopicInfo(
                    name=t["topic_metadata"]["name"],
                    type=t["topic_metadata"]["type"],
                    serialization_format=t["topic_metadata"].get("serialization_format", "cdr"),
                    offered_qos_profiles=_qos_from_yaml_value(t["topic_metadata"].get("offered_qos_profiles")),
                    type_description_hash=t["topic_metadata"].get("type_description_hash") or "",
                    message_count=int(t.get("message_count", 0)),
                )
                for t in node.get("topics_with_message_count") or []
            ]
            return cls(
                relative_file_paths=list(node.get("relative_file_paths") or []),
                topics=topics,
                starting_time_ns=int(node["starting_time"]["nanoseconds_since_epoch"]),
                duration_ns=int(node["duration"]["nanoseconds"]),
                message_count=int(node["message_count"]),
                storage_identifier=str(node.get("storage_identifier", "")),
                compression_format=str(node.get("compression_format") or ""),
                compression_mode=str(node.get("compression_mode") or ""),
                custom_data={str(k): str(v) for k, v in (node.get("custom_data") or {}).items()},
                ros_distro=str(node.get("ros_distro") or ""),
                version=int(node["version"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise BagReadError(f"rosbag2 metadata is missing or has a bad field: {exc!r}") from None


def _qos_from_yaml_value(value: Any) -> list[QosProfile]:
    if value is None or value == "":
        return []
    if isinstance(value, str):  # metadata version <= 8 stored the list as a YAML string
        return parse_qos_profiles(value)
    return [QosProfile.from_node(n) for n in value]


def write_metadata_yaml(bag_dir: str | os.PathLike[str], metadata: BagMetadata) -> Path:
    """Write ``<bag_dir>/metadata.yaml`` atomically (temporary file, fsync, rename)."""
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_name(METADATA_FILE + ".tmp")
    with open(tmp, "w", encoding="utf-8", newline="\n") as handle:
        handle.write(metadata.metadata_yaml())
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)
    return path


def read_metadata_yaml(bag_dir: str | os.PathLike[str]) -> BagMetadata:
    path = Path(bag_dir) / METADATA_FILE
    try:
        node = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise BagReadError(f"cannot read {path}: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise BagReadError(f"{path} is not valid YAML: {exc}") from None
    if not isinstance(node, Mapping) or "rosbag2_bagfile_information" not in node:
        raise BagReadError(f"{path} has no rosbag2_bagfile_information")
    return BagMetadata.from_node(node["rosbag2_bagfile_information"])


def topic_infos_by_name(topics: Sequence[TopicInfo]) -> dict[str, TopicInfo]:
    return {t.name: t for t in topics}

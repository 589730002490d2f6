"""A bag's channels and one topic's raw messages (times, CDR payloads): what :mod:`.bagfile` hands
:mod:`.columns`, in a module of its own so that neither imports the other."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ChannelInfo", "RawTopic", "TopicView"]


@dataclass(frozen=True)
class ChannelInfo:
    """A channel of the bag (merged by topic over channels and files)."""

    topic: str
    type_name: str  # schema name, e.g. "sensor_msgs/msg/JointState"
    schema_encoding: str  # "ros2msg" expected
    schema_data: bytes  # the concatenated message definition
    message_encoding: str  # "cdr" expected
    metadata: dict[str, str]


class TopicView:
    """What a topic's reader hands the loaders besides payloads: its channel and log times."""

    channel: ChannelInfo
    log_time_ns: np.ndarray

    @property
    def topic(self) -> str:
        return self.channel.topic

    @property
    def type_name(self) -> str:
        return self.channel.type_name

    def __len__(self) -> int:
        return int(self.log_time_ns.size)


@dataclass
class RawTopic(TopicView):
    """All messages of one topic in log-time order; payload ``i`` is ``buffer[starts[i] : starts[i] + lengths[i]]``."""

    channel: ChannelInfo
    log_time_ns: np.ndarray  # int64, sorted
    publish_time_ns: np.ndarray  # int64
    buffer: np.ndarray  # uint8, the payloads back to back
    starts: np.ndarray  # int64
    lengths: np.ndarray  # int64
    total_count: int = 0  # messages of the topic in the bag (> len(self) when sampled)

    def message_bytes(self, i: int) -> bytes:
        """The serialized payload of message ``i`` (log-time order)."""
        s = int(self.starts[i])
        return self.buffer[s : s + int(self.lengths[i])].tobytes()

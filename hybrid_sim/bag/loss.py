"""Message-loss accounting of a recording from the publishers' sequence numbers (docs/bags.md, "The
recorder node"), into ``metadata.yaml`` ``custom_data`` and read back by :func:`missing_messages`.
Pure Python, no rclpy.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

COMPLETE_KEY = "hybrid_sim.complete"
MISSING_KEY = "hybrid_sim.missing_messages"
UNVERIFIED_KEY = "hybrid_sim.unverified_topics"


@dataclass
class _Segment:
    first: int
    last: int
    recorded: int = 1


def _missing(segments: list[_Segment]) -> int:
    """Messages published but not recorded in a topic's segments of sequence numbers."""
    total = 0
    for k, seg in enumerate(segments):
        total += seg.last - seg.first + 1 - seg.recorded
        if k == 0:
            total += seg.first - 1  # published before the first one recorded
    return max(total, 0)


class LossLedger:
    """Per-topic accounting of recorded publication sequence numbers: a number that goes backwards
    starts a new segment (a restarted publisher); a topic with several publishers interleaves their
    numbers and is reported as not verifiable (:meth:`shared`)."""

    def __init__(self) -> None:
        self._topics: dict[str, list[_Segment]] = {}  # topic -> its segments
        self._shared: set[str] = set()

    def recorded(self, topic: str, sequence: int | None) -> None:
        """One message of ``topic`` with publication sequence number ``sequence`` was recorded."""
        segs = self._topics.get(topic)
        if segs is None:
            segs = self._topics[topic] = []
        if sequence is None or sequence <= 0:  # the middleware gave no sequence number
            return
        if segs and sequence > segs[-1].last:
            segs[-1].last = sequence
            segs[-1].recorded += 1
        else:
            segs.append(_Segment(sequence, sequence))

    def shared(self, topic: str) -> None:
        """``topic`` has (or had) more than one publisher: its numbers cannot be checked."""
        self._shared.add(topic)

    def missing(self) -> dict[str, int]:
        """Topic -> messages published but not recorded (only topics with a loss)."""
        out = {}
        for topic, segments in self._topics.items():
            if topic in self._shared:
                continue
            n = _missing(segments)
            if n:
                out[topic] = n
        return out

    def unverified(self) -> list[str]:
        return sorted(t for t in self._shared if t in self._topics)

    def custom_data(self) -> dict[str, str]:
        """The ``custom_data`` entries that record the result."""
        missing = self.missing()
        data = {COMPLETE_KEY: "false" if missing else "true"}
        if missing:
            data[MISSING_KEY] = format_missing(missing)
        if self.unverified():
            data[UNVERIFIED_KEY] = ", ".join(self.unverified())
        return data


def format_missing(missing: dict[str, int]) -> str:
    return ", ".join(f"{topic}: {n}" for topic, n in sorted(missing.items()))


def _custom_data(bag: str | os.PathLike[str]) -> dict[str, str] | None:
    from hybrid_sim.bag.metadata import METADATA_FILE, read_metadata_yaml

    folder = Path(bag)
    if folder.is_file():
        folder = folder.parent
    if not (folder / METADATA_FILE).is_file():
        return None
    return read_metadata_yaml(folder).custom_data


def unverified_topics(bag: str | os.PathLike[str]) -> list[str]:
    """The topics the recorder found with more than one publisher (their loss not verifiable)."""
    custom = _custom_data(bag) or {}
    return [t.strip() for t in custom.get(UNVERIFIED_KEY, "").split(",") if t.strip()]


def missing_messages(bag: str | os.PathLike[str]) -> dict[str, int] | None:
    """The missing counts the recorder wrote into ``metadata.yaml`` (``{}`` for a complete bag),
    or None when the bag carries no accounting (another recorder, or no metadata.yaml)."""
    custom = _custom_data(bag)
    if custom is None or COMPLETE_KEY not in custom:
        return None
    out: dict[str, int] = {}
    for part in custom.get(MISSING_KEY, "").split(","):
        topic, _, count = part.strip().rpartition(":")
        if topic and count.strip().isdigit():
            out[topic.strip()] = int(count)
    if custom[COMPLETE_KEY] == "false" and not out:
        out["?"] = 1  # flagged incomplete, counts unreadable: still incomplete
    return out

"""RIHS01 type hashes (``topic_type_hash`` in bags) of the types whose definitions this project
ships (``msg_defs/``, the topic contract's types), as rosbags' type store of ROS 2 Jazzy computes
them (``Typestore.hash_rihs01``); ``tests/bag/test_msg_defs.py`` checks them against the installed
type descriptions."""

from __future__ import annotations

from collections.abc import Iterator, Mapping

from hybrid_sim.bag import cdr
from hybrid_sim.interface.topics import TOPIC_TYPES

__all__ = ["TYPE_HASHES"]


class _ShippedTypeHashes(Mapping[str, str]):
    """``{type name: "RIHS01_..."}`` for the shipped types, computed on first use."""

    def __init__(self) -> None:
        self._names = sorted(set(TOPIC_TYPES.values()))

    def __getitem__(self, type_name: str) -> str:
        if type_name not in self._names:
            raise KeyError(type_name)
        return cdr.typestore().hash_rihs01(type_name)

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


TYPE_HASHES: Mapping[str, str] = _ShippedTypeHashes()

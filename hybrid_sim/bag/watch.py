"""Watching a bag that another process is writing (no ROS, no mcap: file sizes only)."""

from __future__ import annotations

import time
from pathlib import Path


def bag_size_bytes(bag: Path) -> int:
    """Total size of the bag folder's .mcap files, bytes (-1 if the folder cannot be read)."""
    try:
        return sum(f.stat().st_size for f in Path(bag).glob("*.mcap"))
    except OSError:
        return -1


def wait_until_quiet(bag: Path, quiet_s: float = 1.5, limit_s: float = 120.0, poll_s: float = 0.1) -> bool:
    """Wait until the bag's files have not grown for ``quiet_s`` seconds (at most ``limit_s``).

    A recorder may lag the graph it records: once nothing new is published (a lockstep powertrain
    waits without its controller), this is how long to wait before SIGINT closes the bag without
    cutting off its backlog. Returns False if the bag was still growing at ``limit_s``."""
    deadline = time.monotonic() + limit_s
    size, since = bag_size_bytes(bag), time.monotonic()
    while time.monotonic() < deadline:
        time.sleep(poll_s)
        now_size = bag_size_bytes(bag)
        if now_size != size:
            size, since = now_size, time.monotonic()
        elif time.monotonic() - since >= quiet_s:
            return True
    return False

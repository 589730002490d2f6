"""A disk that fills up, as the bag writer sees it: its ``os.write`` refuses with ENOSPC past a byte
budget (tests/bag/test_writer.py, tests/sim/test_bag_sink.py)."""

from __future__ import annotations

import errno
import os

from hybrid_sim.bag import writer as writer_module


class LimitedDisk:
    """``os.write`` patched on ``monkeypatch`` for the bag writer: ``left`` bytes still fit (None:
    unlimited, set it later); a write larger than that fills the disk and raises ENOSPC.
    :meth:`restore` puts the real ``os.write`` back (to read what was written)."""

    def __init__(self, monkeypatch, left: int | None = None) -> None:
        self.left = left
        self._monkeypatch = monkeypatch
        self._real_write = os.write
        monkeypatch.setattr(writer_module.os, "write", self._write)

    def _write(self, fd: int, data) -> int:
        if self.left is not None:
            if len(data) > self.left:
                self.left = 0
                raise OSError(errno.ENOSPC, "No space left on device")
            self.left -= len(data)
        return self._real_write(fd, data)

    def restore(self) -> None:
        self._monkeypatch.setattr(writer_module.os, "write", self._real_write)

"""Realtime scheduling of the calling thread (the powertrain's ``realtime_*`` parameters, docs/ros.md):
SCHED_FIFO priority, CPU affinity, locked memory, as ros2_control's loops do on Linux. A request the
OS refuses raises :class:`RealtimeSetupError` naming the parameter and the fix. The priority applies
to the calling thread only: the DDS threads keep ordinary scheduling.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
from dataclasses import dataclass


_MCL_CURRENT, _MCL_FUTURE = 1, 2


class RealtimeSetupError(OSError):
    """A realtime scheduling request was refused by the OS; the message names the parameter."""


@dataclass(frozen=True)
class RealtimeSettings:
    """priority: SCHED_FIFO priority 1–99, 0 = ordinary scheduling; cpus: CPU numbers to run on
    (empty = no change); lock_memory: lock current and future pages in RAM."""

    priority: int = 0
    cpus: tuple[int, ...] = ()
    lock_memory: bool = False

    @property
    def requested(self) -> bool:
        return bool(self.priority or self.cpus or self.lock_memory)


def cpu_set(cpu: int) -> tuple[int, ...]:
    """The CPU set of the ``realtime_cpu`` parameter: ``(cpu,)``, or ``()`` (no change) for -1;
    a CPU not available to this process is a ValueError naming the parameter."""
    if cpu < 0:
        return ()
    available = os.sched_getaffinity(0)
    if cpu not in available:
        raise ValueError(f"realtime_cpu = {str(cpu)!r}: CPU [{cpu}] not available to this process "
                         f"(available: {sorted(available)})")
    return (cpu,)


def apply_realtime(settings: RealtimeSettings) -> list[str]:
    """Apply the settings to the calling thread; returns what was applied, for the log."""
    applied: list[str] = []
    if settings.cpus:
        try:
            os.sched_setaffinity(0, settings.cpus)
        except OSError as exc:
            raise RealtimeSetupError(exc.errno, f"realtime_cpu {list(settings.cpus)}: {exc.strerror}") from None
        applied.append(f"CPU affinity {list(settings.cpus)}")
    if settings.priority:
        if not 1 <= settings.priority <= 99:
            raise ValueError(f"realtime_priority = {settings.priority}: must be 0 (off) or 1–99")
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(settings.priority))
        except PermissionError as exc:
            raise RealtimeSetupError(exc.errno, f"realtime_priority {settings.priority}: SCHED_FIFO refused "
                                     "(needs root, CAP_SYS_NICE or an rtprio limit: ulimit -r)") from None
        applied.append(f"SCHED_FIFO priority {settings.priority}")
    if settings.lock_memory:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
            errno = ctypes.get_errno()
            raise RealtimeSetupError(errno, f"realtime_lock_memory: mlockall failed: {os.strerror(errno)} "
                                     "(needs CAP_IPC_LOCK or a memlock limit: ulimit -l)")
        applied.append("memory locked (mlockall)")
    return applied

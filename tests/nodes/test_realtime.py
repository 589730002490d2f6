"""Realtime scheduling of the powertrain loop's thread (no ROS: plain OS calls, in child processes
so the test process keeps its own scheduling)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from hybrid_sim.nodes import realtime
from hybrid_sim.nodes.realtime import RealtimeSettings, RealtimeSetupError, apply_realtime, cpu_set

CHILD = r'''
import json, os, sys
from hybrid_sim.nodes.realtime import RealtimeSettings, RealtimeSetupError, apply_realtime
s = RealtimeSettings(**json.loads(sys.argv[1]))
try:
    applied = apply_realtime(s)
except RealtimeSetupError as exc:
    print(json.dumps({"error": str(exc)})); sys.exit(0)
locked_kb = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmLck:"))
print(json.dumps({"applied": applied, "policy": os.sched_getscheduler(0),
                  "priority": os.sched_getparam(0).sched_priority,
                  "cpus": sorted(os.sched_getaffinity(0)), "locked_kb": locked_kb}))
'''


def _child(**settings) -> dict:
    done = subprocess.run([sys.executable, "-c", CHILD, json.dumps(settings)], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def _privileged() -> bool:
    """Whether this user may use SCHED_FIFO at all (root with CAP_SYS_NICE, or an rtprio limit)."""
    return "error" not in _child(priority=1)


def test_cpu_set_is_one_available_cpu_or_none() -> None:
    first = min(os.sched_getaffinity(0))
    assert cpu_set(-1) == ()
    assert cpu_set(first) == (first,)
    with pytest.raises(ValueError, match="realtime_cpu = '4096': CPU \\[4096\\] not available to this process"):
        cpu_set(4096)


def test_nothing_requested_changes_nothing() -> None:
    got = _child()
    assert got["applied"] == [] and got["policy"] == os.SCHED_OTHER
    assert got["cpus"] == sorted(os.sched_getaffinity(0))


def test_fifo_priority_affinity_and_locked_memory_are_applied_or_refused_by_name() -> None:
    first = min(os.sched_getaffinity(0))
    got = _child(priority=10, cpus=[first], lock_memory=True)
    if _privileged():
        assert got.get("error") is None, got
        assert got["policy"] == os.SCHED_FIFO and got["priority"] == 10
        assert got["cpus"] == [first]
        assert got["locked_kb"] > 0
        assert got["applied"] == [f"CPU affinity [{first}]", "SCHED_FIFO priority 10", "memory locked (mlockall)"]
    else:  # an unprivileged user: the refusal names the parameter and the fix
        assert "realtime_priority 10" in got["error"] and "ulimit -r" in got["error"]


def test_refused_priority_raises_a_named_error(monkeypatch) -> None:
    def refuse(*_args):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(realtime.os, "sched_setscheduler", refuse)
    with pytest.raises(RealtimeSetupError, match="realtime_priority 50: SCHED_FIFO refused"):
        apply_realtime(RealtimeSettings(priority=50))
    with pytest.raises(ValueError, match="must be 0 \\(off\\) or 1–99"):
        apply_realtime(RealtimeSettings(priority=120))

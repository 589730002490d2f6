"""First start of ``ros2 run hybrid_sim powertrain`` (the installed console script) from an empty
numba cache: its topics are in the graph within 5 s, and the node is not in the graph long before
them (no compile between joining the graph and creating the publishers; hybrid_sim.nodes.kernel_cache)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest

from hybrid_sim.interface import topics as T
from hybrid_sim.isolation import isolated_env

pytestmark = pytest.mark.ros

FIRST_START_S = 5.0


def test_first_start_from_an_empty_cache_shows_the_topics_within_5_s(rclpy_context, find_executable,
                                                                       tmp_path: Path) -> None:
    import rclpy

    probe = rclpy.create_node("first_start_probe", context=rclpy_context)
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    log = tmp_path / "powertrain.log"
    env = isolated_env({**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONUNBUFFERED": "1"})
    env.pop("HYBRID_SIM_JIT", None)
    name = f"powertrain_first_start_{os.getpid()}"  # not another graph's powertrain on a shared domain
    node_seen = topics_seen = None
    with open(log, "wb") as out:
        start = time.monotonic()
        proc = subprocess.Popen([find_executable("powertrain"), "--ros-args", "-r", f"__node:={name}"], stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=env, start_new_session=True)
    try:
        while time.monotonic() - start < 60.0 and proc.poll() is None:
            if name not in probe.get_node_names():
                time.sleep(0.01)
                continue
            if node_seen is None:
                node_seen = time.monotonic() - start
            published = {topic for topic, _ in probe.get_publisher_names_and_types_by_node(name, "/")}
            if {T.JOINT_STATES, T.BATTERY, T.CLOCK} <= published:
                topics_seen = time.monotonic() - start
                break
            time.sleep(0.01)
        wait_log = time.monotonic() + 10.0  # the start-up log lines are written before the loop starts
        while time.monotonic() < wait_log and "kernel" not in log.read_text(errors="replace"):
            time.sleep(0.05)
    finally:
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=30)
        text = log.read_text(errors="replace")
        compiler = re.search(r"in the background \(pid (\d+)\)", text)
        if compiler:  # the compile for the next start: not this test's business (saves CI ~10 s of CPU)
            try:
                os.killpg(int(compiler.group(1)), signal.SIGKILL)
            except ProcessLookupError:
                pass
        probe.destroy_node()
    assert code == 0, text[-3000:]
    assert topics_seen is not None, f"no topics within 60 s:\n{text[-3000:]}"
    assert topics_seen <= FIRST_START_S, f"topics after {topics_seen:.2f} s:\n{text[-3000:]}"
    assert topics_seen - node_seen < 1.0, (node_seen, topics_seen)  # not in the graph before it is ready
    assert "interpreted kernel for this run" in text and compiler, text[-3000:]

"""Shared helpers of the fault-injection tests (tests/reliability): CLI runs with a timeout and the
"one clean error line, no traceback" check, bad vehicle files, and the ROS graph's argv."""

from __future__ import annotations

import copy
import os
import subprocess
import sys
from pathlib import Path
from typing import Any, Callable

import yaml

from hybrid_sim.isolation import isolated_env
from hybrid_sim.model.params import vehicle_path

REPO = Path(__file__).resolve().parents[2]
NS = 1_000_000_000
PERIOD_NS = 10_000_000  # default publish_rate_hz = 100


# console script -> the code it runs. The tests start the same entry points through the running
# interpreter with the checkout on PYTHONPATH, so that they do not depend on the console scripts of a
# shared venv (which other engineers' packaging tests reinstall while the suite runs).
ENTRY_POINTS = {
    "hybrid-sim": "hybrid_sim.cli",
    "powertrain": "hybrid_sim.nodes.powertrain_node",
    "controller": "hybrid_sim.nodes.controller_node",
    "recorder": "hybrid_sim.nodes.recorder_node",
}


def bin_path(name: str) -> list[str]:
    """argv prefix that runs console script ``name`` (its ``main()``, exit code passed through)."""
    module = ENTRY_POINTS[name]
    return [sys.executable, "-c", f"import sys; from {module} import main; sys.exit(main())"]


def child_env(base: dict[str, str] | None = None) -> dict[str, str]:
    env = dict(os.environ if base is None else base)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), *[p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]])
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def run_cli(argv: list[str], timeout_s: float = 60.0, env: dict[str, str] | None = None,
            cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run a command (list argv) to completion with a hard timeout; text output captured."""
    return subprocess.run(argv, capture_output=True, text=True, timeout=timeout_s, env=child_env(env), cwd=cwd,
                          stdin=subprocess.DEVNULL)


def hybrid_sim(*args: str, timeout_s: float = 60.0, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return run_cli([*bin_path("hybrid-sim"), *args], timeout_s=timeout_s, env=env)


def run_all(commands: dict[str, list[str]], timeout_s: float, env: dict[str, str] | None = None
            ) -> dict[str, subprocess.CompletedProcess]:
    """Start every command at once (they are short) and collect them, each with the same timeout."""
    procs = {k: subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                 stdin=subprocess.DEVNULL, env=child_env(env), start_new_session=True)
             for k, argv in commands.items()}
    out = {}
    try:
        for k, p in procs.items():
            stdout, stderr = p.communicate(timeout=timeout_s)
            out[k] = subprocess.CompletedProcess(p.args, p.returncode, stdout, stderr)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
    return out


def error_lines(stderr: str) -> list[str]:
    """stderr without Python warnings (ParameterWarning of the shipped set and its source line)."""
    out = []
    skip_next = False
    for line in stderr.splitlines():
        if skip_next:
            skip_next = False
            continue
        if "Warning:" in line and ".py:" in line:
            skip_next = True  # the warnings module prints the source line after the message
            continue
        if line.strip():
            out.append(line)
    return out


def assert_clean_error(proc: subprocess.CompletedProcess, *needles: str, code: int | None = 2) -> str:
    """The process failed with ``code`` (any non-zero if None), no traceback anywhere, and one
    error line that contains every needle. Returns that line."""
    both = proc.stdout + proc.stderr
    assert "Traceback" not in both, f"traceback in output:\n{both[-3000:]}"
    if code is None:
        assert proc.returncode != 0, f"exit 0, expected failure:\n{both[-2000:]}"
    else:
        assert proc.returncode == code, f"exit {proc.returncode}, expected {code}:\n{both[-2000:]}"
    lines = [ln for ln in error_lines(proc.stderr)]
    hits = [ln for ln in lines if all(n in ln for n in needles)]
    assert hits, f"no stderr line contains {needles!r}; stderr:\n{proc.stderr[-2000:]}"
    return hits[0]


def shipped_vehicle(name: str = "prius_gen2") -> dict[str, Any]:
    return yaml.safe_load(vehicle_path(name).read_text(encoding="utf-8"))


def bad_vehicle(tmp_path: Path, label: str, mutate: Callable[[dict[str, Any]], None],
                base: str = "prius_gen2") -> Path:
    """Write a copy of a shipped vehicle file with ``mutate`` applied to its parsed mapping."""
    raw = copy.deepcopy(shipped_vehicle(base))
    mutate(raw)
    path = tmp_path / f"{label}.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


def set_value(section: str, key: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def mutate(raw: dict[str, Any]) -> None:
        raw[section][key]["value"] = value
    return mutate


def ros_env(extra: dict[str, str] | None = None) -> dict[str, str]:
    """The isolated environment of a ROS child process (same ROS_DOMAIN_ID as this session)."""
    env = child_env(isolated_env())
    env["PYTHONWARNINGS"] = "ignore::UserWarning"
    if extra:
        env.update(extra)
    return env


def ros_argv(exe: str, **params: Any) -> list[str]:
    """argv of a node; the powertrain publishes /diagnostics at every period unless told otherwise
    (GraphProbe reads the loop statistics per period)."""
    if exe == "powertrain":
        params.setdefault("diagnostics_rate_hz", 100.0)
    argv = [*bin_path(exe), "--ros-args"]
    for key, value in params.items():
        if isinstance(value, bool):
            value = "true" if value else "false"
        argv += ["-p", f"{key}:={value}"]
    return argv


def write_cycle(path: Path, points: list[tuple[float, float]]) -> Path:
    path.write_text("time_s,speed_mps\n" + "".join(f"{t},{v}\n" for t, v in points), encoding="utf-8")
    return path


SHORT_CYCLE = [(0.0, 0.0), (1.0, 0.0), (4.0, 6.0), (6.0, 6.0), (8.0, 0.0), (9.0, 0.0)]


class GraphProbe:
    """An in-test rclpy node watching the powertrain: joint_states (stamp, velocity, effort, wall
    time), the ``powertrain/loop`` and ``powertrain/limits`` diagnostics, and the torque commands."""

    def __init__(self, context, name: str = "reliability_probe") -> None:
        import time

        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.experimental import EventsExecutor
        from sensor_msgs.msg import JointState

        from hybrid_sim.interface import topics
        from hybrid_sim.nodes import qos

        self._time = time
        self.node = rclpy.create_node(name, context=context)
        self.executor = EventsExecutor(context=context)
        self.executor.add_node(self.node)
        self.states: list[tuple[int, float, list[float], list[float]]] = []  # stamp, wall, velocity, effort
        self.diags: list[tuple[int, float, dict[str, str]]] = []  # stamp, wall, loop values + limits.*
        self.commands: list[tuple[int, float]] = []  # stamp, wall
        self.node.create_subscription(JointState, topics.JOINT_STATES, self._on_state, qos.STATE)
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag, qos.STATE)
        self.node.create_subscription(JointState, topics.TORQUE_CMD, self._on_cmd, qos.COMMAND)

    def _on_state(self, msg) -> None:
        self.states.append((msg.header.stamp.sec * NS + msg.header.stamp.nanosec, self._time.monotonic(),
                            list(msg.velocity), list(msg.effort)))

    def _on_diag(self, msg) -> None:
        values: dict[str, str] = {}
        for status in msg.status:
            if status.name == "powertrain/loop":
                values.update({kv.key: kv.value for kv in status.values})
            elif status.name == "powertrain/limits":
                values.update({"limits." + kv.key: kv.value for kv in status.values})
            elif status.name == "powertrain/ledger":
                values.update({"ledger." + kv.key: kv.value for kv in status.values})
        self.diags.append((msg.header.stamp.sec * NS + msg.header.stamp.nanosec, self._time.monotonic(), values))

    def _on_cmd(self, msg) -> None:
        self.commands.append((msg.header.stamp.sec * NS + msg.header.stamp.nanosec, self._time.monotonic()))

    def spin(self, seconds: float) -> None:
        end = self._time.monotonic() + seconds
        while self._time.monotonic() < end:
            self.executor.spin_once(timeout_sec=max(0.0, min(0.01, end - self._time.monotonic())))

    def spin_until(self, predicate, timeout_s: float) -> bool:
        end = self._time.monotonic() + timeout_s
        while self._time.monotonic() < end:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return bool(predicate())

    @property
    def last_stamp_ns(self) -> int:
        return self.states[-1][0] if self.states else -1

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()

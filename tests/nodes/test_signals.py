"""SIGINT/SIGTERM as a ROS user sends them (hybrid_sim.nodes.lifecycle): a terminal Ctrl-C under
``ros2 launch`` (SIGINT to the whole process group, then launch forwards one more to each child,
reproduced here without launch), two signals to one node alone, signals during start-up. Every
process exits 0 without a traceback or a FATAL line, and the bag is complete and ends with whole
control periods."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from hybrid_sim.interface import topics as T
from hybrid_sim.isolation import isolated_env

pytestmark = pytest.mark.ros

POWERTRAIN_TOPICS = (T.CLOCK, T.BATTERY, T.ODOMETRY, T.FUEL, T.JOINT_STATES)
CONTROLLER_TOPICS = (T.TORQUE_CMD, T.TARGET_SPEED, T.DEMAND)
NOISE = ("Traceback", "[FATAL]", "KeyboardInterrupt", "Failed to publish log message to rosout", "[ERROR]")


class Graph:
    """recorder, powertrain (lockstep) and controller (udds, which outlasts the test), started the
    way ``hybrid-sim demo`` starts them; ``group=True`` puts the three in one process group, as
    launch does."""

    def __init__(self, find_executable, tmp_path: Path, group: bool) -> None:
        self.bag = tmp_path / "bag"
        env = isolated_env({**os.environ, "PYTHONUNBUFFERED": "1"})
        argv = {
            "recorder": [find_executable("recorder"), "--ros-args", "-p", f"bag_dir:={tmp_path}", "-p", "name:=bag",
                         "-p", "use_sim_time:=true"],
            "powertrain": [find_executable("powertrain"), "--ros-args", "-p", "mode:=lockstep",
                           "-p", "lockstep_start_subscribers:=2", "-p", "lockstep_start_recorders:=1"],
            "controller": [find_executable("controller"), "--ros-args", "-p", "cycle:=udds",
                           "-p", "start_subscribers:=1", "-p", "progress_period_s:=0.5"],
        }
        self.logs = {name: tmp_path / f"{name}.log" for name in argv}
        self.procs: dict[str, subprocess.Popen] = {}
        for name, args in argv.items():
            if not group:
                grouping = {"start_new_session": True}
            else:  # one new process group (in this session: setpgid cannot cross sessions)
                grouping = {"process_group": self.procs["recorder"].pid if self.procs else 0}
            with open(self.logs[name], "wb") as log:
                self.procs[name] = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT,
                                                    stdin=subprocess.DEVNULL, env=env, **grouping)

    def output(self, name: str) -> str:
        return self.logs[name].read_text(errors="replace")

    def wait_running(self, sim_s: float = 2.0, timeout_s: float = 120.0) -> None:
        """Until the controller reports progress past ``sim_s`` of sim time."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in self.output("controller").splitlines():
                if line.startswith("controller: t =") and float(line.split("=")[1].split("/")[0]) >= sim_s:
                    return
            for name, proc in self.procs.items():
                assert proc.poll() is None, f"{name} ended early ({proc.returncode}):\n{self.output(name)[-3000:]}"
            time.sleep(0.1)
        pytest.fail("the graph did not start:\n" + "\n".join(self.output(n)[-1500:] for n in self.procs))

    def wait_exit(self, name: str, timeout_s: float = 30.0) -> int:
        try:
            return self.procs[name].wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{name} did not end within {timeout_s} s of the signals:\n{self.output(name)[-3000:]}")

    def kill_all(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def assert_quiet_exit(graph: Graph, name: str, code: int) -> None:
    out = graph.output(name)
    assert code == 0, f"{name} exit code {code}:\n{out[-3000:]}"
    for noise in NOISE:
        assert noise not in out, f"{name} printed {noise!r}:\n{out[-3000:]}"


def assert_bag_complete(bag: Path, lockstep_pairs: bool = True) -> dict[str, int]:
    """metadata.yaml and the MCAP summary are there, both readers open the bag, the metadata counts
    what the file holds, and the powertrain's and the controller's topics end with whole periods."""
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    assert (bag / "metadata.yaml").is_file(), f"no metadata.yaml in {bag}: {sorted(os.listdir(bag))}"
    last: dict[str, int] = {}
    counts: dict[str, int] = {}
    for path in sorted(bag.glob("*.mcap")):
        with open(path, "rb") as f:
            reader = make_reader(f)
            assert reader.get_summary() is not None, f"{path.name} has no summary"
            for _, channel, message in reader.iter_messages():
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                last[channel.topic] = max(last.get(channel.topic, -1), message.publish_time)
    with AnyReader([bag]) as reader:
        assert reader.message_count == sum(counts.values())
        assert {c.topic: c.msgcount for c in reader.connections} == counts
    states = counts[T.JOINT_STATES]
    assert states > 100, counts
    for topic in POWERTRAIN_TOPICS:  # one of each per period, the last period too
        assert counts[topic] == states and last[topic] == last[T.JOINT_STATES], (topic, counts, last)
    commands = counts[T.TORQUE_CMD]
    for topic in CONTROLLER_TOPICS:
        assert counts[topic] == commands and last[topic] == last[T.TORQUE_CMD], (topic, counts, last)
    if lockstep_pairs:  # each state answered, but maybe the last (no lockstep timeout in between)
        assert states - 1 <= commands <= states, counts
    return counts


def test_terminal_ctrl_c_under_launch(ros_isolated, find_executable, tmp_path: Path) -> None:
    """SIGINT to the process group, then 20 ms later launch's SIGINT to each child."""
    graph = Graph(find_executable, tmp_path, group=True)
    try:
        graph.wait_running()
        os.killpg(graph.procs["recorder"].pid, signal.SIGINT)
        time.sleep(0.02)
        for proc in graph.procs.values():
            os.kill(proc.pid, signal.SIGINT)
        codes = {name: graph.wait_exit(name) for name in graph.procs}
    finally:
        graph.kill_all()
    for name, code in codes.items():
        assert_quiet_exit(graph, name, code)
    assert_bag_complete(graph.bag)


def test_two_signals_to_each_node_alone(ros_isolated, find_executable, tmp_path: Path) -> None:
    """The controller, then the powertrain, then the recorder each get two SIGINTs 20 ms apart
    (the recorder a SIGTERM too, launch's escalation, while it drains)."""
    graph = Graph(find_executable, tmp_path, group=False)
    try:
        graph.wait_running()
        for name, signals in (("controller", (signal.SIGINT, signal.SIGINT)),
                              ("powertrain", (signal.SIGINT, signal.SIGINT)),
                              ("recorder", (signal.SIGINT, signal.SIGINT, signal.SIGTERM))):
            for sig in signals:
                os.kill(graph.procs[name].pid, sig)
                time.sleep(0.02)
            assert_quiet_exit(graph, name, graph.wait_exit(name))
    finally:
        graph.kill_all()
    assert_bag_complete(graph.bag)


def _loaded(pid: int, library: str) -> bool:
    try:
        return library in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


@pytest.mark.parametrize("phase", ["importing", "waiting"])
def test_signals_during_start_up(ros_isolated, find_executable, tmp_path: Path, phase: str) -> None:
    """Two SIGINTs while the powertrain is still importing rclpy (its handlers are in before) or
    while it waits for its lockstep peers: exit 0, no traceback."""
    log = tmp_path / "powertrain.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen([find_executable("powertrain"), "--ros-args", "-p", "mode:=lockstep"], stdout=out,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                env=isolated_env({**os.environ, "PYTHONUNBUFFERED": "1"}), start_new_session=True)
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and proc.poll() is None:
            if (_loaded(proc.pid, "rclpy") if phase == "importing" else "lockstep: waiting" in log.read_text()):
                break
            time.sleep(0.005)
        assert proc.poll() is None, log.read_text()
        for _ in range(2):
            os.kill(proc.pid, signal.SIGINT)
            time.sleep(0.02)
        code = proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = log.read_text(errors="replace")
    assert code == 0 and "Traceback" not in text and "KeyboardInterrupt" not in text, (code, text[-3000:])

"""The controller node against the powertrain node, both as separate processes (their console
scripts), isolated: a lockstep run over a short cycle window gives exactly the headless command
sequence; the regime, target and demand topics are published; the node exits 0 when the cycle is
done. And the example external controller drives the powertrain with our controller off."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hybrid_sim.interface import topics
from hybrid_sim.cycles import load_cycle

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
WINDOW_S = 36.0  # UDDS 0-36 s: EV launch, engine start, power split, regenerative braking


@pytest.fixture
def ros_argv(find_executable):
    """ros_argv(exe, **params) -> argv of a console script with ``-p key:=value`` parameters."""

    def make(exe: str, **params) -> list[str]:
        argv = [find_executable(exe), "--ros-args"]
        for key, value in params.items():
            argv += ["-p", f"{key}:={value}"]
        return argv

    return make


def write_window(path: Path, t0: float, t1: float) -> Path:
    c = load_cycle("udds").window(t0, t1)
    path.write_text("time_s,speed_mps\n" + "".join(f"{float(t)!r},{float(v)!r}\n" for t, v in zip(c.time_s, c.speed_mps)))
    return path


class Listener:
    """In-test node recording the controller's topics."""

    def __init__(self, context) -> None:
        import rclpy
        from geometry_msgs.msg import TwistStamped, WrenchStamped
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        self.node = rclpy.create_node("controller_test_listener", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        # deep reader queues: the lockstep graph outruns this Python listener (a whole 36 s window
        # is 3 601 messages per topic); depth 1 on the regime topic lost changes that came close together
        latched = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        rel = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        self.regimes: list[str] = []
        self.targets: list[float] = []
        self.demands: list[tuple[float, float]] = []
        self.node.create_subscription(String, topics.REGIME, lambda m: self.regimes.append(m.data), latched)
        ns = lambda m: m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec  # noqa: E731
        self.node.create_subscription(TwistStamped, topics.TARGET_SPEED,
                                      lambda m: self.targets.append((ns(m), m.twist.linear.x)), rel)
        self.node.create_subscription(WrenchStamped, topics.DEMAND,
                                      lambda m: self.demands.append((ns(m), m.wrench.torque.y, m.wrench.force.x)), rel)
        # on every controller topic, so that the controller's start_subscribers handshake counts it
        self.node.create_subscription(JointState, topics.TORQUE_CMD, lambda m: None, rel)

    def spin_while(self, proc, timeout_s: float) -> None:
        end = time.monotonic() + timeout_s
        while proc.poll() is None and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
        for _ in range(20):
            self.executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


def read_log(path: Path) -> list[tuple[int, tuple[float, ...]]]:
    out = []
    for line in path.read_text().splitlines():
        stamp, *eff = line.split(",")
        out.append((int(stamp), tuple(float(e) for e in eff)))
    return out


def test_lockstep_ros_run_equals_headless(start_process, rclpy_context, ros_argv, tmp_path: Path) -> None:
    from hybrid_sim.sim.headless import run_headless

    cycle = write_window(tmp_path / "window.csv", 0.0, WINDOW_S)
    log = tmp_path / "commands.csv"
    listener = Listener(rclpy_context)
    try:
        pt = start_process(ros_argv("powertrain", mode="lockstep", vehicle="prius_gen2", lockstep_timeout_s=10.0,
                                    lockstep_start_subscribers=1), name="powertrain")
        ctl = start_process(ros_argv("controller", vehicle="prius_gen2", cycle=str(cycle), command_log=str(log),
                                     exit_when_done=True, progress_period_s=10.0, start_subscribers=1),
                            name="controller")  # the first command waits for this listener
        listener.spin_while(ctl.proc, timeout_s=240.0)
        rc = ctl.proc.poll()
        assert rc == 0, f"controller exit {rc}:\n{ctl.output()[-3000:]}\npowertrain:\n{pt.output()[-2000:]}"
    finally:
        listener.close()
    out = ctl.output()
    assert "controller: t =" in out and re.search(r"cycle window done at t = 36\.00 s", out), out[-2000:]

    ros = read_log(log)
    headless = run_headless("prius_gen2", load_cycle(cycle))
    assert len(ros) == len(headless.commands) == int(WINDOW_S * 100) + 1
    first_diff = next((k for k, (a, b) in enumerate(zip(ros, headless.commands)) if a != b), None)
    assert first_diff is None, f"first difference at period {first_diff}: ROS {ros[first_diff]} vs headless {headless.commands[first_diff]}"

    # the regime topic carried every change, in order (latched, published on change)
    changes = [r for k, r in enumerate(headless.regimes) if k == 0 or r != headless.regimes[k - 1]]
    assert listener.regimes == changes
    assert {"EV_LAUNCH", "ENGINE_START", "POWER_SPLIT", "REGEN_BRAKING"} <= set(changes)
    # target speed and demand: one per command, stamped with the state they answer (a listener on
    # a loaded machine may miss the last ones: the controller exits when done); the target is the trace at that stamp
    assert len(listener.targets) >= 0.8 * len(ros) and len(listener.demands) >= 0.8 * len(ros)
    stamps = [c[0] for c in headless.commands]
    index = {st: k for k, st in enumerate(stamps)}
    for st, v in listener.targets:
        assert v == pytest.approx(headless.series["target_mps"][index[st]], abs=1e-12)
    assert max(d[1] for d in listener.demands) > 300.0 and min(d[2] for d in listener.demands) >= 0.0


def test_controller_refuses_a_bad_cycle_with_one_line(start_process, ros_argv, tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,speed_mps\n0,0\n1,-3\n")
    proc = start_process(ros_argv("controller", cycle=str(bad)), name="controller")
    assert proc.wait(timeout_s=60.0) == 2
    out = proc.output()
    assert "controller: error: bad: line 3: negative speed_mps" in out and "Traceback" not in out


def test_external_controller_example_drives_the_powertrain(start_process, ros_argv, tmp_path: Path) -> None:
    pt = start_process(ros_argv("powertrain", mode="lockstep", vehicle="prius_gen2", lockstep_timeout_s=10.0),
                       name="powertrain")
    ext = start_process([sys.executable, str(REPO / "examples" / "external_controller.py"), "--target", "5.0",
                         "--duration", "15"], name="external")
    try:
        rc = ext.wait(timeout_s=180.0)
    except subprocess.TimeoutExpired:
        pytest.fail(f"external controller did not finish:\n{ext.output()[-2000:]}\n{pt.output()[-2000:]}")
    out = ext.output()
    assert rc == 0, out[-2000:]
    m = re.search(r"done, speed ([-0-9.]+) m/s, SOC ([0-9.]+)", out)
    speed, soc = float(m.group(1)), float(m.group(2))
    assert speed == pytest.approx(5.0, abs=0.2)  # P control with road-load feedforward: close to the target
    assert 0.55 < soc < 0.6  # MG2 drew on the battery (from 0.6)
    assert pt.returncode is None  # the powertrain keeps running for the next controller


def test_analyze_optimal_scores_a_bag_of_the_external_controller(start_process, ros_argv, tmp_path: Path, capsys) -> None:
    """A user's own controller (examples/external_controller.py), recorded, scored against the floor."""
    import json
    import signal

    from hybrid_sim.cli import main

    rec = start_process([sys.executable, "-m", "hybrid_sim.nodes.recorder_node", "--ros-args", "-p", f"bag_dir:={tmp_path}",
                         "-p", "name:=ext", "-p", "use_sim_time:=true"], name="recorder")
    pt = start_process(ros_argv("powertrain", mode="lockstep", vehicle="prius_gen2", lockstep_timeout_s=10.0,
                                lockstep_start_recorders=1), name="powertrain")
    ext = start_process([sys.executable, str(REPO / "examples" / "external_controller.py"), "--target", "5.0",
                         "--duration", "15"], name="external")
    try:
        assert ext.wait(timeout_s=180.0) == 0, ext.output()[-2000:]
    except subprocess.TimeoutExpired:
        pytest.fail(f"external controller did not finish:\n{ext.output()[-2000:]}\n{pt.output()[-2000:]}")
    pt.stop(signal.SIGINT, timeout_s=15)
    assert rec.stop(signal.SIGINT, timeout_s=30) == 0, rec.output()[-2000:]
    capsys.readouterr()
    assert main(["analyze", str(tmp_path / "ext"), "--optimal", "--vehicle", "prius_gen2", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    # electric driving only: no fuel burnt, the SOC drop valued by the plant's marginal cost
    assert d["fuel_g"] == pytest.approx(0.0, abs=1e-9) and d["charge_balance_soc"] < 0.0
    assert d["engine_starts"] == 0 and d["run_fuel_g_soc_corrected"] > 0.0
    assert d["optimal_fuel_g"] > 0.0 and np.isfinite(d["fuel_vs_optimal"]) and d["fuel_vs_optimal"] > 0.0

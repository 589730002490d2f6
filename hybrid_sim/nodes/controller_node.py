"""``ros2 run hybrid_sim controller``: the supervisory controller as a ROS 2 node: each state (the
JointState and BatteryState of one stamp) answered with a torque command of that stamp and the
controller topics (docs/control.md, "The node").
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import rclpy
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.task import Future
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import BatteryState, JointState
from std_msgs.msg import String

from hybrid_sim.interface import topics
from hybrid_sim.control.controller import ControlError, Controller, ControllerSettings
from hybrid_sim.control.observation import observation_from_messages
from hybrid_sim.interface.decoder import JointStateReader, MalformedMessage, UnsupportedEncoding, battery_state, stamp_ns_of
from hybrid_sim.interface.encoder import Encoder
from hybrid_sim.interface.messages import command_efforts
from hybrid_sim.cycles import CycleError, load_cycle
from hybrid_sim.nodes import kernel_cache, qos
from hybrid_sim.nodes.lifecycle import run_node_process, spin_until, wait_for_readers
from hybrid_sim.nodes.outlet import senders
from hybrid_sim.nodes.parameters import Param, declare_parameters

# when the cycle is done, how long the torque commands may wait for their readers' acknowledgements
# before the publisher is withdrawn, s (inside the powertrain's lockstep_timeout_s, 2 s by default)
COMMAND_ACK_BUDGET_S = 1.0

PARAMETERS: tuple[Param, ...] = (
    Param("vehicle", "prius_gen2", "parameter set: shipped name or YAML path", read_only=True),
    Param("cycle", "udds", "drive cycle: udds, hwfet, nedc, wltc, accel_0_100, cruise_120, reverse, or a CSV path",
          read_only=True),
    Param("control_rate_hz", 100.0, "control rate, Hz (= the powertrain's publish_rate_hz)", read_only=True,
          range=(1.0, 1000.0)),
    Param("soc_target", 0.60, "charge-sustaining SOC target, 0..1", read_only=True, range=(0.05, 0.95)),
    Param("strategy", "rule", "energy management: rule, ecms, or dp (follows optimal_trajectory)", read_only=True),
    Param("optimal_trajectory", "", "optimal trajectory file for strategy dp (from `hybrid-sim optimal --out FILE`)",
          read_only=True),
    Param("exit_when_done", True, "exit with code 0 when the cycle is over (writable)"),
    Param("progress_period_s", 60.0, "sim seconds between progress lines, 0: none (writable)", "s",
          range=(0.0, 1e9)),
    Param("start_subscribers", 0, "before the first command, wait until every controller topic has this many "
          "subscribers besides the powertrain (the demo sets 1 for its recorder, so the bag has them from t = 0)",
          read_only=True, range=(0, 100)),
    Param("command_log", "", "if set, a file receiving one line per command: stamp_ns and the efforts (repr)",
          read_only=True),
)


class ControllerNode(Node):
    """Adapter between the pure :class:`Controller` and ROS 2. ``subscribe_states=False`` (the
    composed deployment's in-process path) leaves out the state subscriptions: states are then
    handed in with :meth:`answer`."""

    def __init__(self, subscribe_states: bool = True, context: Any = None) -> None:
        super().__init__("controller", context=context)
        from hybrid_sim.model import load_params

        values = declare_parameters(self, PARAMETERS)
        self.params = load_params(values["vehicle"])
        self.cycle = load_cycle(values["cycle"])
        base = ControllerSettings(control_rate_hz=float(values["control_rate_hz"]))
        settings = replace(base, energy=replace(base.energy, soc_target=float(values["soc_target"]),
                                                strategy=str(values["strategy"])))
        trajectory = None
        if settings.energy.strategy == "dp":
            from hybrid_sim.optimal import Trajectory

            trajectory = Trajectory.read(values["optimal_trajectory"])  # TrajectoryError names the file
        self._settings, self._trajectory = settings, trajectory  # a restart (see _start_cycle) builds the same
        self.controller = Controller(self.params, self.cycle, settings, trajectory=trajectory)
        self._encoder = Encoder(self.params)
        self._origin_ns: int | None = None  # sim time of cycle time 0 (see _start_cycle)
        self._last_state_ns = -1
        self.exit_when_done = bool(values["exit_when_done"])
        self.progress_period_s = float(values["progress_period_s"])
        self.add_on_set_parameters_callback(self._on_set_parameters)
        path = str(values["command_log"])
        self._log = open(path, "w") if path else None  # noqa: SIM115 - closed in finish()
        self._period_ns = int(round(1e9 / settings.control_rate_hz))
        self._next_ns: int | None = None
        self._joint: dict[int, JointState] = {}
        self._battery: dict[int, BatteryState] = {}
        self._last_regime: str | None = None
        self._next_progress_s = 0.0
        self.finished = False
        self.done = Future()  # completed once the cycle is over
        self.commands = 0
        self.start_subscribers = int(values["start_subscribers"])
        self._started = self.start_subscribers == 0
        self._ready_since: float | None = None
        self._command_readers = 1 if subscribe_states else 0  # the powertrain reads torque_cmd over DDS
        self._pending_ns: int | None = None

        state_qos = qos.STATE
        self.pub_cmd = self.create_publisher(JointState, topics.TORQUE_CMD, qos.COMMAND)
        self.pub_regime = self.create_publisher(String, topics.REGIME, qos.LATCHED)
        self.pub_target = self.create_publisher(TwistStamped, topics.TARGET_SPEED, state_qos)
        self.pub_demand = self.create_publisher(WrenchStamped, topics.DEMAND, state_qos)
        self.pub_config = self.create_publisher(String, topics.CONTROLLER_CONFIG, qos.RECORD)
        self._topic_publishers = {topics.TORQUE_CMD: self.pub_cmd, topics.REGIME: self.pub_regime,
                                  topics.TARGET_SPEED: self.pub_target, topics.DEMAND: self.pub_demand,
                                  topics.CONTROLLER_CONFIG: self.pub_config}
        self._send = senders(self._topic_publishers)  # see record_into
        # the start handshake on the wall clock: with use_sim_time a timer on the node's clock would
        # wait for sim time, which a lockstep powertrain advances only on an answer (it then integrated
        # two held-command periods on its lockstep timeout before the cycle began, at t = 0.02 s)
        self._start_timer = None if self._started else self.create_timer(
            0.01, self._retry_start, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._read_joint = JointStateReader()
        if subscribe_states:  # serialized: only the fields the observation uses are read (interface.decoder)
            self.create_subscription(JointState, topics.JOINT_STATES, lambda data: self._on_state(
                data, self._read_joint, JointState, self._joint), state_qos, raw=True)
            self.create_subscription(BatteryState, topics.BATTERY, lambda data: self._on_state(
                data, battery_state, BatteryState, self._battery), state_qos, raw=True)
        self.get_logger().info(
            f"controller: vehicle {self.params.name}, cycle {self.cycle.name} ({self.cycle.duration_s:.0f} s), "
            f"{settings.control_rate_hz:g} Hz")

    def record_into(self, recorder) -> None:
        """Hand every published message also to ``recorder``, a RecorderNode in this process
        (:func:`hybrid_sim.nodes.outlet.senders`)."""
        self._send = senders(self._topic_publishers, recorder)

    def _on_state(self, data: Any, read, message_type, held: dict) -> None:  # data: bytes (raw=True)
        """Keep a serialized JointState or BatteryState by its stamp (``held``; a dict, or an rclpy
        message for an encoding the decoder does not read) and answer the state once both halves are in."""
        try:
            msg = read(data)
        except UnsupportedEncoding:
            msg = deserialize_message(data, message_type)
        except MalformedMessage as exc:
            self.get_logger().warning(f"ignoring a malformed {message_type.__name__}: {exc}", throttle_duration_sec=5.0)
            return
        stamp_ns = stamp_ns_of(msg["header"]["stamp"] if isinstance(msg, dict) else msg.header.stamp)
        held[stamp_ns] = msg
        self._try(stamp_ns)

    def _on_set_parameters(self, params: list) -> SetParametersResult:
        """``exit_when_done`` and ``progress_period_s`` (checked by rclpy against their descriptors)."""
        for p in params:
            if p.name == "exit_when_done":
                self.exit_when_done = bool(p.value)
            elif p.name == "progress_period_s":
                self.progress_period_s = float(p.value)
        return SetParametersResult(successful=True)

    def ready(self) -> bool:
        """True once every publisher has the subscribers ``start_subscribers`` asks for."""
        n = self.start_subscribers
        return (self.pub_cmd.get_subscription_count() >= n + self._command_readers
                and all(p.get_subscription_count() >= n for p in (self.pub_regime, self.pub_target, self.pub_demand)))

    def _retry_start(self) -> None:
        if self._ready_since is None:
            if self.ready():
                self._ready_since = time.monotonic()
            return
        if time.monotonic() - self._ready_since >= qos.HANDSHAKE_SETTLE_S:  # the readers' side of the matching
            self._started = True
            if self._start_timer is not None:  # this method's timer
                self._start_timer.cancel()
            if self._pending_ns is not None:
                self._try(self._pending_ns)

    def _try(self, stamp_ns: int) -> None:
        if self.finished or stamp_ns not in self._joint or stamp_ns not in self._battery:
            return
        if not self._started:  # answer this state once the recorder is connected (see start_subscribers)
            self._pending_ns = stamp_ns
            return
        joint, battery = self._joint.pop(stamp_ns), self._battery.pop(stamp_ns)
        for d in (self._joint, self._battery):  # forget older unmatched halves
            for k in [k for k in d if k < stamp_ns]:
                del d[k]
        self.answer(joint, battery, stamp_ns)

    def answer(self, joint, battery, stamp_ns: int) -> list[float] | None:
        """Answer a state (JointState/BatteryState messages or the dicts of
        :mod:`hybrid_sim.interface.messages`; the composed deployment hands them in directly):
        publish the command and the controller topics; the command's efforts, None if none."""
        if self.finished:
            return None
        if stamp_ns < self._last_state_ns:  # sim time went back (a rewinding reset)
            self._next_ns = None
            self._start_cycle(stamp_ns)
        self._last_state_ns = stamp_ns
        if self._next_ns is not None and stamp_ns < self._next_ns:
            return None  # faster than control_rate_hz: act on every n-th state only
        self._next_ns = stamp_ns + self._period_ns - self._period_ns // 100
        try:
            obs = observation_from_messages(joint, battery, self.controller.wheel_radius_m)
        except ValueError as exc:
            self.get_logger().warning(f"ignoring state at {stamp_ns} ns: {exc}", throttle_duration_sec=5.0)
            return None
        origin_ns = self._origin_ns
        if origin_ns is None:
            self._start_cycle(stamp_ns)
            origin_ns = stamp_ns
        cmd, out = self.controller.command(obs._replace(stamp_ns=stamp_ns - origin_ns))
        efforts = self._publish(cmd, out, stamp_ns)
        if self.progress_period_s > 0 and out.t_s >= self._next_progress_s:
            self._next_progress_s += self.progress_period_s
            print(f"controller: t = {out.t_s:7.1f} / {self.cycle.duration_s:.0f} s, {out.regime.value}, "
                  f"v = {obs.speed_mps:5.2f} m/s (target {out.target_speed_mps:5.2f}), SOC {obs.soc * 100:5.1f} %",
                  flush=True)
        if out.done:
            self.finished = True
            self.done.set_result(True)
            print(f"controller: cycle {self.cycle.name} done at t = {out.t_s:.2f} s after {self.commands} commands",
                  flush=True)
        return efforts

    def _start_cycle(self, stamp_ns: int) -> None:
        """Cycle time 0 is the first state this node answers (the settings then go out on
        ``/controller/config``), and again after sim time went back (a rewinding ``~/reset``): then
        the controller starts over with fresh state."""
        if self._origin_ns is not None:
            self.controller = Controller(self.params, self.cycle, self._settings, trajectory=self._trajectory)
            self._next_progress_s = 0.0
            self._last_regime = None
            self.get_logger().info(f"sim time went back to {stamp_ns / 1e9:.3f} s (reset): cycle "
                                   f"{self.cycle.name} starts over")
        else:
            self.get_logger().info(f"cycle {self.cycle.name} starts at sim time {stamp_ns / 1e9:.3f} s "
                                   "(cycle time 0)")
            self._send[topics.CONTROLLER_CONFIG](self._encoder.controller_config(self._settings))  # once, latched
        self._origin_ns = stamp_ns

    def _publish(self, cmd, out, stamp_ns: int) -> list[float]:
        """The command and the controller topics, as the interface encoder's bytes (the payloads
        headless runs record); returns the command's efforts."""
        efforts = command_efforts(cmd)
        enc = self._encoder
        send = self._send
        send[topics.TORQUE_CMD](enc.torque_cmd(cmd, stamp_ns))
        self.commands += 1
        if self._log is not None:
            self._log.write(f"{stamp_ns}," + ",".join(repr(e) for e in efforts) + "\n")
        if out.regime.value != self._last_regime:
            self._last_regime = out.regime.value
            send[topics.REGIME](enc.regime(out))
        send[topics.TARGET_SPEED](enc.target_speed(out, stamp_ns))
        send[topics.DEMAND](enc.demand(out, stamp_ns))
        return efforts

    def leave_lockstep(self, budget_s: float = COMMAND_ACK_BUDGET_S) -> None:
        """The cycle is done: once its readers acknowledged the torque commands, withdraw the
        torque_cmd publisher, so that a lockstep powertrain waits (docs/ros.md, lockstep protocol, 6)."""
        self.pub_cmd.wait_for_all_acked(Duration(nanoseconds=int(budget_s * 1e9)))
        self.destroy_publisher(self.pub_cmd)

    def wait_for_delivery(self, timeout_s: float) -> bool:
        """Wait until every reliable reader (the recorder) has acknowledged every message published
        (:func:`~hybrid_sim.nodes.lifecycle.wait_for_readers`); True when all were, within ``timeout_s``."""
        start = time.monotonic()
        acked = wait_for_readers([self], timeout_s)
        if not acked:
            self.get_logger().warning(f"not every reader acknowledged the last messages within {timeout_s:g} s")
        else:
            self.get_logger().info(f"every reader acknowledged the last messages ({time.monotonic() - start:.3f} s)")
        return acked

    def finish(self) -> None:
        """Close the command log (idempotent; called at shutdown)."""
        if self._log is not None:
            self._log.close()
            self._log = None


FINAL_DELIVERY_S = 10.0
"""How long an exiting controller waits for its readers to acknowledge its last messages, s."""


def _run(executor, nodes: Sequence[ControllerNode]) -> int:
    node = nodes[0]
    spin_until(executor, node.done)
    if node.finished and rclpy.ok():
        # no more commands, also when the node stays (exit_when_done false): a lockstep powertrain
        # then waits for a controller instead of integrating periods on the held last command
        node.leave_lockstep()
        if node.exit_when_done:
            node.wait_for_delivery(FINAL_DELIVERY_S)
        else:
            spin_until(executor)  # on the graph (its topics, parameters) until shut down
    return 0


def _report(exc: BaseException) -> None:
    print(f"controller: error: {str(exc).splitlines()[0]}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Console script ``controller``. Exit 0 when the cycle is done or on SIGINT/SIGTERM (any
    number: :mod:`hybrid_sim.nodes.signals`), 2 on a bad parameter, cycle or vehicle."""
    return run_node_process("controller", argv, lambda: [ControllerNode()], _run,
                            start_errors=(CycleError, ControlError, ValueError, OSError), report_start_error=_report,
                            before_init=kernel_cache.warm_up)


if __name__ == "__main__":
    sys.exit(main())

"""``powertrain`` node: the model behind ROS 2 topics, at a fixed rate, in ``realtime`` or ``lockstep``
(``ros2 run hybrid_sim powertrain``). The state topics and ``/clock`` as the interface encoder's bytes;
services ``~/reset``, ``~/pause``, ``~/step``; parameters, protocol and QoS: docs/ros.md, "The powertrain node".
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger

from hybrid_sim.interface import topics
from hybrid_sim.model import Powertrain, load_params
from hybrid_sim.model.errors import ModelError
from hybrid_sim.interface.decoder import JointStateReader, MalformedMessage, UnsupportedEncoding, stamp_ns_of
from hybrid_sim.interface.encoder import Encoder
from hybrid_sim.bag.msgdefs import message_class
from hybrid_sim.nodes import kernel_cache, qos
from hybrid_sim.nodes.outlet import senders
from hybrid_sim.nodes.parameters import ConfigError, Param, declare_parameters
from hybrid_sim.sim.loop import MODES, LoopConfig, LoopConfigError, PowertrainLoop
from hybrid_sim.nodes.lifecycle import keep_running, run_node_process
from hybrid_sim.nodes.signals import POLL_S
from hybrid_sim.nodes.realtime import RealtimeSettings, RealtimeSetupError, apply_realtime, cpu_set


WARN_THROTTLE_S = 1.0
_LOOP_FIELDS = frozenset(f.name for f in dataclasses.fields(LoopConfig))
MAX_LAG_PERIODS = 100  # realtime: further behind than this -> resynchronise instead of catching up


PARAMETERS: tuple[Param, ...] = (
    Param("vehicle", "prius_gen2", "vehicle parameter set: shipped name (prius_gen2, prius_gen4) or path to a YAML file",
          read_only=True),
    Param("mode", "realtime", "realtime: paced by the wall clock; lockstep: waits for the answering command",
          read_only=True, constraints="one of: " + ", ".join(MODES)),
    Param("rate_hz", 1000, "integration rate (nominal dt = 1/rate_hz)", "Hz", True, (1, 1_000_000),
          "must divide 1e9"),
    Param("publish_rate_hz", 100, "state publication and control rate", "Hz", True, (1, 10_000),
          "must divide rate_hz"),
    Param("real_time_factor", 1.0, "realtime mode: sim seconds per wall second", "1", False, (0.01, 1000.0)),
    Param("cmd_timeout_s", 0.5, "sim time without a good command before the safe state (0 disables)", "s",
          False, (0.0, 3600.0)),
    Param("lockstep_timeout_s", 2.0, "lockstep: wall time to wait for the answering command before "
          "integrating the period with the held command", "s", False, (0.001, 3600.0)),
    Param("lockstep_start_subscribers", 1, "lockstep: joint_states subscriptions to wait for (with a torque_cmd "
          "publisher and, if > 0, a battery subscription) before publishing the first state", "1", True, (0, 1000)),
    Param("lockstep_start_recorders", 0, "lockstep: matched subscriptions every published topic (the state "
          "topics and /clock) must have before the first state, e.g. 1 for a recorder so the bag starts at "
          "t = 0", "1", True, (0, 1000)),
    Param("initial_speed_mps", 0.0, "vehicle speed at start and after ~/reset", "m/s", False, (-70.0, 70.0)),
    Param("initial_soc", 0.6, "battery state of charge at start and after ~/reset", "1", False, (0.0, 1.0)),
    Param("reset_rewinds_time", False, "~/reset rewinds sim time to 0 (as Gazebo's reset_simulation; the "
          "controller then starts its cycle over) instead of going on from the next period's stamp"),
    Param("publish_clock", True, "publish /clock with the sim time", read_only=True),
    Param("diagnostics_rate_hz", 1.0, "rate of /diagnostics, Hz of sim time (every publish_rate_hz / "
          "diagnostics_rate_hz-th control period; the energy ledger goes out at every period on "
          "/powertrain/ledger)", "Hz", True, (0.001, 10_000.0)),
    Param("realtime_priority", 0, "SCHED_FIFO priority of the loop thread (0 = ordinary scheduling); needs root, "
          "CAP_SYS_NICE or an rtprio limit", "1", True, (0, 99)),
    Param("realtime_cpu", -1, "CPU the loop thread is pinned to, e.g. a core kept free of other work (-1 = "
          "unchanged)", "1", True, (-1, 4095), "a CPU available to the process"),
    Param("realtime_lock_memory", False, "lock the process's memory (mlockall) before the loop starts; needs "
          "CAP_IPC_LOCK or a memlock limit", read_only=True),
)
_WRITABLE_FLOATS = frozenset(p.name for p in PARAMETERS if not p.read_only and type(p.default) is float)


class PowertrainNode(Node):
    """Adapter between the pure loop (:class:`PowertrainLoop`) and ROS 2."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("powertrain", **kwargs)
        values = declare_parameters(self, PARAMETERS)
        self.loop, self.real_time_factor, self.lockstep_timeout_s = self._build(values)
        self.start_subscribers = int(values["lockstep_start_subscribers"])
        self.start_recorders = int(values["lockstep_start_recorders"])
        self.publish_clock = bool(values["publish_clock"])
        self.reset_rewinds_time = bool(values["reset_rewinds_time"])
        self.diagnostics_every = max(1, round(self.loop.config.publish_rate_hz / float(values["diagnostics_rate_hz"])))
        try:
            self.realtime = RealtimeSettings(priority=int(values["realtime_priority"]),
                                             cpus=cpu_set(int(values["realtime_cpu"])),
                                             lock_memory=bool(values["realtime_lock_memory"]))
        except ValueError as exc:
            raise ConfigError(f"parameter {exc}") from None
        self.paused = False
        self.pending_answer = False
        self.started = False  # lockstep: first state published
        self._resume_pacing = False  # realtime: restart the deadlines after a pause
        self._idle_logged = False  # lockstep: waiting because no controller is connected
        self._silent_since: float | None = None  # lockstep: wall time the unanswered state timed out
        self._answering_alive = False  # lockstep: a silent controller was found alive (reset by its next answer)
        self.last_publish_wall = time.monotonic()

        self._topic_publishers = {
            name: self.create_publisher(message_class(topics.TOPIC_TYPES[name]), name, qos.STATE)
            for name in (topics.BATTERY, topics.ODOMETRY, topics.FUEL, topics.LEDGER, topics.DIAGNOSTICS,
                         topics.JOINT_STATES)}
        if self.publish_clock:
            self._topic_publishers[topics.CLOCK] = self.create_publisher(Clock, topics.CLOCK, qos.CLOCK)
        self._topic_publishers[topics.VEHICLE] = self.create_publisher(
            message_class(topics.TOPIC_TYPES[topics.VEHICLE]), topics.VEHICLE, qos.RECORD)
        self._encoder = Encoder(self.loop.params)
        self._send = senders(self._topic_publishers)  # see record_into
        self._command_type = message_class(topics.TOPIC_TYPES[topics.TORQUE_CMD])
        self._read_command = JointStateReader()
        # serialized: only the fields a command uses are read (interface.decoder)
        self.create_subscription(self._command_type, topics.TORQUE_CMD, self._on_command, qos.COMMAND, raw=True)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)
        self.create_service(Trigger, "~/step", self._on_step)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        c = self.loop.config
        self.get_logger().info(
            f"{self.loop.params.name}: mode {c.mode}, {c.rate_hz} Hz integration, {c.publish_rate_hz} Hz publication, "
            f"cmd_timeout_s {c.cmd_timeout_s}")
        if kernel_cache.choice:
            self.get_logger().info(kernel_cache.choice)

    # --------------------------------------------------------------- parameters (validated once)
    def _build(self, values: dict[str, Any]) -> tuple[PowertrainLoop, float, float]:
        try:
            config = LoopConfig(**{f.name: values[f.name] for f in dataclasses.fields(LoopConfig)})
        except LoopConfigError as exc:
            raise ConfigError(f"parameter {exc}") from None
        try:
            params = load_params(values["vehicle"])
            model = Powertrain(params, dt_s=config.dt_s)
            loop = PowertrainLoop(model, config)
        except ModelError as exc:
            raise ConfigError(f"parameter vehicle = {values['vehicle']!r}: {exc}") from None
        return loop, float(values["real_time_factor"]), float(values["lockstep_timeout_s"])

    def _on_set_parameters(self, params: list) -> SetParametersResult:
        """The writable parameters: the loop's (one new :class:`LoopConfig`, validated whole),
        ``real_time_factor``, ``lockstep_timeout_s`` and ``reset_rewinds_time``."""
        updates: dict[str, Any] = {p.name: float(p.value) for p in params if p.name in _WRITABLE_FLOATS}
        rewinds = next((bool(p.value) for p in reversed(params) if p.name == "reset_rewinds_time"), self.reset_rewinds_time)
        try:
            new = dataclasses.replace(self.loop.config, **{k: v for k, v in updates.items() if k in _LOOP_FIELDS})
        except LoopConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.loop.config = new
        self.reset_rewinds_time = rewinds
        self.real_time_factor = updates.get("real_time_factor", self.real_time_factor)
        self.lockstep_timeout_s = updates.get("lockstep_timeout_s", self.lockstep_timeout_s)
        return SetParametersResult(successful=True)

    # --------------------------------------------------------------- publication
    def record_into(self, recorder: Any) -> None:
        """Hand every published message also to ``recorder``, a RecorderNode in this process
        (:func:`hybrid_sim.nodes.outlet.senders`)."""
        self._send = senders(self._topic_publishers, recorder)

    def start_publishing(self) -> None:
        """The first publication: the run's vehicle parameter set once (``/powertrain/vehicle``,
        latched), then the current state (:meth:`publish_state`)."""
        self.started = True
        self._send[topics.VEHICLE](self._encoder.vehicle())
        self.publish_state()

    def publish_state(self) -> None:
        """The current state's messages (:meth:`Encoder.state_payloads
        <hybrid_sim.interface.encoder.Encoder.state_payloads>`, /diagnostics every
        diagnostics_every-th period), stamped with its sim time."""
        loop = self.loop
        diagnostics = loop.diagnostics() if loop.period_index % self.diagnostics_every == 0 else None
        send = self._send
        for topic, data in self._encoder.state_payloads(loop.state, loop.stamp_ns, diagnostics,
                                                        clock=self.publish_clock):
            send[topic](data)
        self.last_publish_wall = time.monotonic()

    def advance_and_publish(self) -> None:
        _, entered_safe = self.loop.advance_period()
        if entered_safe:
            self.get_logger().warning(
                f"no good torque command for more than cmd_timeout_s = {self.loop.config.cmd_timeout_s} s of sim time: "
                "safe state (motor torques 0, fuel cut, brake if stopped)")
        if not all(math.isfinite(v) for v in (self.loop.state.omega_engine, self.loop.state.omega_ring)):
            raise ModelError(f"non-finite state at t = {self.loop.t_s} s")
        self.publish_state()

    # --------------------------------------------------------------- callbacks
    def _on_command(self, data: bytes) -> None:
        try:
            msg = self._read_command(data)
            names, efforts, stamp_ns = msg["name"], msg["effort"], stamp_ns_of(msg["header"]["stamp"])
        except UnsupportedEncoding:
            cmd = deserialize_message(data, self._command_type)
            names, efforts, stamp_ns = cmd.name, cmd.effort, stamp_ns_of(cmd.header.stamp)
        except MalformedMessage as exc:
            self.loop.rejected_commands += 1
            self.get_logger().warning(f"torque command rejected: {exc} (rejected {self.loop.rejected_commands})",
                                      throttle_duration_sec=WARN_THROTTLE_S)
            return
        outcome = self.loop.offer_command(names, efforts, stamp_ns)
        if outcome.warn_once:
            self.get_logger().warning(outcome.warn_once)
        if not outcome.accepted:
            self.get_logger().warning(
                f"torque command rejected: {outcome.problem} (rejected {self.loop.rejected_commands}, "
                f"stale {self.loop.stale_commands})", throttle_duration_sec=WARN_THROTTLE_S)
            return
        self._answering_alive = False
        if outcome.answers and self.started:
            if self.paused:
                self.pending_answer = True
            else:
                self.advance_and_publish()  # lockstep: the integration is driven from here

    def _on_reset(self, request: Any, response: Any) -> Any:
        self.loop.reset(rewind=self.reset_rewinds_time)
        self.pending_answer = False
        if self.started or self.loop.config.mode == "realtime":
            self.publish_state()
        response.success = True
        if self.reset_rewinds_time:
            response.message = "reset to initial conditions; sim time rewound to 0 s (reset_rewinds_time)"
        else:
            response.message = (f"reset to initial conditions; sim time kept running: the reset state is at "
                                f"{self.loop.t_s:.6f} s (reset_rewinds_time:=true rewinds it to 0)")
        self.get_logger().info(response.message)
        return response

    def _on_pause(self, request: Any, response: Any) -> Any:
        was = self.paused
        self.paused = bool(request.data)
        if was and not self.paused:
            self._resume_pacing = True
            if self.pending_answer:
                self.pending_answer = False
                self.advance_and_publish()
        response.success = True
        response.message = "paused" if self.paused else "running"
        return response

    def _on_step(self, request: Any, response: Any) -> Any:
        if not self.paused:
            response.success = False
            response.message = "~/step works only while paused (call ~/pause with data: true first)"
            return response
        self.pending_answer = False
        self.advance_and_publish()
        response.success = True
        response.message = f"stepped to sim time {self.loop.t_s:.6f} s"
        return response

    # --------------------------------------------------------------- loops
    def apply_realtime(self) -> None:
        """Apply the realtime_* parameters to the calling (loop) thread (:meth:`run`, once); a refusal is
        a ConfigError."""
        if not self.realtime.requested:
            return
        try:
            applied = apply_realtime(self.realtime)
        except (RealtimeSetupError, ValueError) as exc:
            raise ConfigError(f"parameter {exc}") from None
        self.get_logger().info(f"loop thread: {', '.join(applied)}")

    def wait_for_graph(self, executor: Any, peers_ready: Callable[[], bool], settle: bool) -> None:
        """The lockstep start handshake: spin until ``peers_ready()`` (the answering side) holds and
        every topic this node publishes (but the latched record) has ``lockstep_start_recorders`` readers; then, if anything
        was waited for (``settle`` or recorders), ``qos.HANDSHAKE_SETTLE_S`` more for the readers'
        side of the matching."""
        publishers = [p for topic, p in self._topic_publishers.items() if topic not in topics.LATCHED_TOPICS]
        while keep_running() and not (peers_ready()
                                and all(p.get_subscription_count() >= self.start_recorders for p in publishers)):
            executor.spin_once(timeout_sec=0.05)
        if settle or self.start_recorders:
            settle_end = time.monotonic() + qos.HANDSHAKE_SETTLE_S
            while keep_running() and time.monotonic() < settle_end:
                executor.spin_once(timeout_sec=0.05)

    def run_lockstep(self, executor: Any, until: Any = None) -> None:
        """Wait for the graph, publish t = 0, then let the command callback drive; advance on a
        lockstep timeout so a dead controller cannot hang the node. Returns on a stop request, or
        once the future ``until`` is done (the composed process: its controller's ``done``)."""
        log = self.get_logger()
        log.info(f"lockstep: waiting for a {topics.TORQUE_CMD} publisher, {self.start_subscribers} "
                 f"{topics.JOINT_STATES} subscriber(s), {min(self.start_subscribers, 1)} {topics.BATTERY} subscriber(s) "
                 f"and {self.start_recorders} reader(s) of every published topic")
        self.wait_for_graph(
            executor,
            lambda: (self.count_publishers(topics.TORQUE_CMD) >= 1
                     and self.count_subscribers(topics.JOINT_STATES) >= self.start_subscribers
                     and self.count_subscribers(topics.BATTERY) >= min(self.start_subscribers, 1)),
            settle=self.start_subscribers > 0)
        if not keep_running():
            return
        log.info("lockstep: graph ready, publishing the first state")
        self.start_publishing()
        while keep_running() and not (until is not None and until.done()):
            remaining = self.last_publish_wall + self.lockstep_timeout_s - time.monotonic()
            if remaining > 0.0:
                executor.spin_once(timeout_sec=min(remaining, POLL_S))
                continue
            if self.paused:
                self.last_publish_wall = time.monotonic()
                continue
            now = time.monotonic()
            if self.count_publishers(topics.TORQUE_CMD) == 0:
                # the controller has left, or died and its DDS lease expired: sim time waits for the next one
                if not self._idle_logged:
                    self.loop.command_source_lost()
                    log.warning(f"lockstep: the controller is gone (no live {topics.TORQUE_CMD} publisher): safe state "
                                f"(motor torques 0, fuel cut, brake if stopped); sim time waits at t = {self.loop.t_s:.3f} s "
                                "for a controller")
                    self._idle_logged = True
                self._silent_since = None
                self.last_publish_wall = now
                continue
            if self._idle_logged:
                self._idle_logged = False
                log.info(f"lockstep: a {topics.TORQUE_CMD} publisher is back: offering the state at t = {self.loop.t_s:.3f} s again")
                self.publish_state()  # a new controller: offer the current state again
                continue
            if not self._answering_alive:
                if self._silent_since is None or self._silent_since < self.last_publish_wall:
                    self._silent_since = now
                if now < self._silent_since + qos.PARTICIPANT_LEASE_S:
                    # dead with its DDS lease still running, or alive and slow: wait one lease for the graph to tell
                    executor.spin_once(timeout_sec=0.05)
                    continue
                self._silent_since = None
                self._answering_alive = True  # until its next accepted answer
                log.warning(f"lockstep: the controller is alive but did not answer the state at {self.loop.t_s:.3f} s "
                            f"within lockstep_timeout_s = {self.lockstep_timeout_s} s + one DDS lease "
                            f"({qos.PARTICIPANT_LEASE_S} s): integrating with the held command, one period per "
                            f"lockstep_timeout_s (safe state after cmd_timeout_s = {self.loop.config.cmd_timeout_s} s)")
            self.loop.lockstep_timeouts += 1
            log.warning(f"lockstep: no command answered the state at {self.loop.t_s:.3f} s within "
                        f"lockstep_timeout_s = {self.lockstep_timeout_s} s: integrating with the held command "
                        f"({self.loop.lockstep_timeouts} timeouts)", throttle_duration_sec=WARN_THROTTLE_S)
            self.advance_and_publish()

    def run_realtime(self, executor: Any, until: Any = None) -> None:
        """Deadline loop against the monotonic wall clock: one control period per
        1/(publish_rate_hz · real_time_factor) s; a period that starts a full period late is an overrun
        (the loop catches up, or resynchronises beyond MAX_LAG_PERIODS). ``until`` as in :meth:`run_lockstep`."""
        self.start_publishing()
        next_deadline = time.monotonic() + self._period_wall()
        self._resume_pacing = False
        while keep_running() and not (until is not None and until.done()):
            now = time.monotonic()
            if self._resume_pacing:
                self._resume_pacing = False
                next_deadline = now + self._period_wall()
            if now < next_deadline:
                executor.spin_once(timeout_sec=min(next_deadline - now, POLL_S))
                continue
            period = self._period_wall()
            if self.paused:
                next_deadline = now + period
                continue
            lateness = now - next_deadline
            if lateness > period:
                self.loop.overruns += 1
                self.get_logger().warning(
                    f"realtime overrun: period started {lateness * 1e3:.1f} ms late ({self.loop.overruns} overruns)",
                    throttle_duration_sec=WARN_THROTTLE_S)
            if lateness > MAX_LAG_PERIODS * period:
                next_deadline = now  # resynchronise instead of a long catch-up burst
            self.advance_and_publish()
            next_deadline += period

    def _period_wall(self) -> float:
        return 1.0 / (self.loop.config.publish_rate_hz * self.real_time_factor)

    def run_mode_loop(self, executor: Any, until: Any = None) -> None:
        """:meth:`run_lockstep` or :meth:`run_realtime`, as the ``mode`` parameter says."""
        if self.loop.config.mode == "lockstep":
            self.run_lockstep(executor, until)
        else:
            self.run_realtime(executor, until)

    def run(self, loop: Callable[[], None]) -> int:
        """``loop()`` on the calling thread after the realtime_* settings, as a process's exit status:
        0 when it returns or the context is shut down while it publishes, 2 for invalid realtime_*
        parameters, 1 for a model error (both logged)."""
        log = self.get_logger()
        try:
            self.apply_realtime()
        except ConfigError as exc:
            log.fatal(f"invalid parameters: {exc}")
            return 2
        try:
            loop()
        except ModelError as exc:
            log.fatal(f"model error: {exc}")
            return 1
        except Exception:
            # rclpy's RCLError (a RuntimeError; only its private module exports the class): publishing on
            # a context a signal has just shut down is a clean exit, anything else is re-raised
            if rclpy.ok():
                raise
        return 0


def _run(executor: Any, nodes: Sequence[PowertrainNode]) -> int:
    node = nodes[0]
    return node.run(lambda: node.run_mode_loop(executor))


def main(argv: list[str] | None = None) -> int:
    """Console script ``powertrain``. Exit 0 on SIGINT/SIGTERM (any number, in any phase: see
    :mod:`hybrid_sim.nodes.lifecycle`), 2 on invalid parameters, 1 on a model error."""
    argv = list(sys.argv if argv is None else argv)  # no own CLI options: everything is a ROS parameter

    def report(exc: BaseException) -> None:
        rclpy.logging.get_logger("powertrain").fatal(f"invalid parameters: {exc}")

    return run_node_process("powertrain", argv, lambda: [PowertrainNode()], _run,
                            start_errors=(ConfigError,), report_start_error=report, before_init=kernel_cache.warm_up)


if __name__ == "__main__":
    sys.exit(main())

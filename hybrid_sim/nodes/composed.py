"""Composed deployment: the powertrain and the controller nodes in one process, on one executor.

    python -m hybrid_sim.nodes.composed [--transport direct|dds] [--record] --ros-args \
        -p powertrain:mode:=lockstep -p controller:cycle:=udds

``--transport direct`` (default, lockstep only) hands states and commands between the two nodes as
calls (:func:`run_direct`); ``--record`` adds the recorder, fed in-process. docs/ros.md, "The
composed deployment".
"""

from __future__ import annotations

import argparse
import sys
import time

from hybrid_sim.interface import topics
from hybrid_sim.interface.messages import battery_message, joint_state_message

from hybrid_sim.bag.errors import BagError
from hybrid_sim.nodes.controller_node import ControllerNode
from hybrid_sim.nodes import kernel_cache
from hybrid_sim.nodes.lifecycle import keep_running, run_node_process, user_arguments
from hybrid_sim.nodes.signals import POLL_S
from hybrid_sim.nodes.parameters import ConfigError
from hybrid_sim.nodes.powertrain_node import PowertrainNode
from hybrid_sim.nodes.recorder_node import RecorderNode


# in the direct transport, the executor is spun (services, parameters, the recorder's timers) when
# this much wall time has passed since the last spin, s (a spin per period would cost a sizeable share of the period)
SPIN_PERIOD_S = 0.01


def run_direct(powertrain: PowertrainNode, controller: ControllerNode, executor) -> None:
    """Lockstep with the in-process path: answer each state by a call, integrate, publish. Returns
    when the cycle is done and ``exit_when_done`` holds, else when the context is shut down."""
    loop = powertrain.loop
    powertrain.get_logger().info(
        f"composed (direct): waiting for {powertrain.start_recorders} subscriber(s) on every topic")
    powertrain.wait_for_graph(executor, controller.ready, settle=controller.start_subscribers > 0)
    powertrain.start_publishing()
    answered_ns = None
    next_spin = time.monotonic() + SPIN_PERIOD_S
    while keep_running():
        stamp_ns = loop.stamp_ns
        if answered_ns != stamp_ns:
            answered_ns = stamp_ns
            state = loop.state
            joint = joint_state_message(state, stamp_ns)
            battery = battery_message(state, loop.params, stamp_ns)
            efforts = controller.answer(joint, battery, stamp_ns)
            if efforts is not None:
                outcome = loop.offer_command(topics.COMMAND_NAMES, efforts, stamp_ns)
                if not outcome.accepted:  # our own controller's command: a bug, not bad input
                    raise RuntimeError(f"composed: the controller's command was refused: {outcome.problem}")
            if controller.finished:
                break
        if powertrain.paused:  # ~/step advances from within the spin; the new state is answered above
            executor.spin_once(timeout_sec=0.05)
            continue
        powertrain.advance_and_publish()
        if time.monotonic() >= next_spin:
            executor.spin_once(timeout_sec=0.0)
            next_spin = time.monotonic() + SPIN_PERIOD_S
    while keep_running() and not controller.exit_when_done:  # stay on the graph until shut down
        executor.spin_once(timeout_sec=POLL_S)


def _options(argv: list[str]) -> argparse.Namespace | None:
    """The --transport and --record options; None when rcl refuses the ROS arguments (said on stderr)."""
    rest = user_arguments("composed", argv)
    if rest is None:
        return None
    parser = argparse.ArgumentParser(prog="python -m hybrid_sim.nodes.composed",
                                     description="powertrain + controller in one process")
    parser.add_argument("--transport", choices=("direct", "dds"), default="direct",
                        help="lockstep: states and commands by calls in-process (direct, default) or over DDS")
    parser.add_argument("--record", action="store_true",
                        help="record the bag in this process too (the recorder node, -p recorder:NAME:=V); "
                             "DDS then carries only the topics something else reads")
    return parser.parse_args(rest[1:])


def main(argv: list[str] | None = None) -> int:
    """Exit 0 when the cycle is done or on SIGINT/SIGTERM (any number: :mod:`hybrid_sim.nodes.lifecycle`),
    2 on invalid parameters, 1 on a model error."""
    argv = list(sys.argv if argv is None else argv)
    options = _options(argv)
    if options is None:
        return 2
    transport = options.transport

    def build() -> list:
        powertrain = PowertrainNode()
        direct = transport == "direct" and powertrain.loop.config.mode == "lockstep"
        try:
            controller = ControllerNode(subscribe_states=not direct)
        except BaseException:
            powertrain.destroy_node()
            raise
        if direct:
            for sub in list(powertrain.subscriptions):  # the one controller is in this process
                if sub.topic_name == topics.TORQUE_CMD:
                    powertrain.destroy_subscription(sub)
        if not options.record:
            return [powertrain, controller]
        try:
            recorder = RecorderNode()
        except BaseException:
            controller.destroy_node()
            powertrain.destroy_node()
            raise
        powertrain.record_into(recorder)
        controller.record_into(recorder)
        return [powertrain, controller, recorder]  # finished in reverse: the bag closes first, after the loop

    def run(executor, nodes) -> int:
        powertrain, controller = nodes[:2]
        if transport == "direct" and powertrain.loop.config.mode == "lockstep":
            return powertrain.run(lambda: run_direct(powertrain, controller, executor))
        until = controller.done if controller.exit_when_done else None
        return powertrain.run(lambda: powertrain.run_mode_loop(executor, until))

    return run_node_process("composed", argv, build, run, start_errors=(ConfigError, ValueError, OSError, BagError),
                            report_start_error=_report, before_init=kernel_cache.warm_up)


def _report(exc: BaseException) -> None:
    print(f"composed: invalid parameters: {str(exc).splitlines()[0]}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())

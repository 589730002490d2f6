"""Composed deployment: the powertrain and the controller nodes in one process, on one executor.

    python -m hybrid_sim.nodes.composed --ros-args -p powertrain:mode:=lockstep -p controller:cycle:=udds

The two nodes are the unmodified :class:`~hybrid_sim.nodes.powertrain_node.PowertrainNode` and
:class:`~hybrid_sim.nodes.controller_node.ControllerNode`; they still talk over their topics (rclpy
has no intra-process transport, so the messages go through the same SHM DDS path), but one
``rclpy.experimental.EventsExecutor`` dispatches both, so a lockstep period costs no process switch
and the controller is spun by the faster executor. The recorder and other tools see the same graph.
Parameters are given per node (``-p powertrain:NAME:=V``, ``-p controller:NAME:=V``); see
docs/performance.md for when this beats separate processes.

With the controller's ``exit_when_done`` (default true) the process exits 0 once the cycle is over.
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException

from hybrid_sim.model.errors import ModelError
from hybrid_sim.nodes.controller_node import ControllerNode
from hybrid_sim.nodes.powertrain_node import ConfigError, PowertrainNode
from hybrid_sim.nodes.executor import make_executor

__all__ = ["main"]


class _CycleDone(Exception):
    """Raised out of the executor once the controller has finished its cycle."""


def main(argv: list[str] | None = None) -> int:
    """Exit 0 when the cycle is done (or on SIGINT/SIGTERM), 2 on invalid parameters, 1 on a model error."""
    argv = list(sys.argv if argv is None else argv)
    rclpy.init(args=argv)
    powertrain = controller = executor = None
    code = 0
    try:
        try:
            powertrain = PowertrainNode()
            controller = ControllerNode()
        except (ConfigError, ValueError, OSError) as exc:
            print(f"composed: invalid parameters: {str(exc).splitlines()[0]}", file=sys.stderr)
            return 2
        if controller.exit_when_done:
            inner = controller._try

            def try_then_stop(stamp_ns: int) -> None:
                inner(stamp_ns)
                if controller.finished:
                    raise _CycleDone

            controller._try = try_then_stop
        executor = make_executor()
        executor.add_node(powertrain)
        executor.add_node(controller)
        if powertrain.loop.config.mode == "lockstep":
            powertrain.run_lockstep(executor)
        else:
            powertrain.run_realtime(executor)
    except _CycleDone:
        pass
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ModelError as exc:
        print(f"composed: model error: {exc}", file=sys.stderr)
        code = 1
    finally:
        if executor is not None:
            executor.shutdown()
        if controller is not None:
            controller.close()
            controller.destroy_node()
        if powertrain is not None:
            powertrain.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())

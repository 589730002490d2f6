#!/usr/bin/env python3
"""Micro-experiment: the controller node (``hybrid_sim.nodes.controller_node.ControllerNode``,
unmodified) spun by ``rclpy.experimental.EventsExecutor`` instead of the SingleThreadedExecutor of
its ``main()``; otherwise the same loop as its ``main()`` (exit when the cycle is done). Used by
``bench_lockstep.py --controller events`` to measure that one-line change; run only through it
(it re-execs itself isolated if started alone).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import ensure_isolated  # noqa: E402


def main() -> int:
    ensure_isolated()
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    from hybrid_sim.nodes.controller_node import ControllerNode

    rclpy.init(args=sys.argv)
    node = ControllerNode()
    ex = EventsExecutor()
    ex.add_node(node)
    try:
        while rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
            if node.finished and node.exit_when_done:
                for _ in range(5):
                    ex.spin_once(timeout_sec=0.02)
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        ex.shutdown()
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

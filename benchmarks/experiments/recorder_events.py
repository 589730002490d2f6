#!/usr/bin/env python3
"""Micro-experiment: the recorder node (``hybrid_sim.nodes.recorder_node.RecorderNode``, unmodified)
spun by ``rclpy.experimental.EventsExecutor`` (spin_once loop) instead of the SingleThreadedExecutor
its ``main()`` uses. Same ROS arguments as the node. Used by ``bench_recorder.py --executor events``
to estimate the gain of that one-line change; run only through it (it is isolated there).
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
    from rclpy.utilities import remove_ros_args

    from hybrid_sim.nodes.recorder_node import RecorderNode

    argv = list(sys.argv)
    remove_ros_args(argv)
    rclpy.init(args=sys.argv)
    node = RecorderNode()
    ex = EventsExecutor()
    ex.add_node(node)
    try:
        while rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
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

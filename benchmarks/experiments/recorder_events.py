#!/usr/bin/env python3
"""Micro-experiment: the recorder node (``hybrid_sim.nodes.recorder_node.RecorderNode``, unmodified)
spun by ``rclpy.experimental.EventsExecutor`` (spin_once loop) instead of the SingleThreadedExecutor
its ``main()`` uses. Same ROS arguments as the node. Used by ``bench_recorder.py --executor events``
to estimate the gain of that one-line change; run only through it (it is isolated there).

``HYBRID_SIM_REC_LOOP`` chooses how the executor is driven (the node's own ``main()`` uses
``spin_until_future_complete``): ``spin_once`` (default: one callback per Python call), or
``batch:<spin_ms>:<sleep_ms>`` (``spin_until_future_complete`` for spin_ms, then sleep sleep_ms
so that messages accumulate and are dispatched back to back, fewer wake-ups per message).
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
    import os
    import time

    from rclpy.task import Future

    loop = os.environ.get("HYBRID_SIM_REC_LOOP", "spin_once")
    try:
        if loop.startswith("batch:"):
            spin_s, sleep_s = (float(x) / 1000.0 for x in loop.split(":")[1:3])
            while rclpy.ok():
                ex.spin_until_future_complete(Future(), timeout_sec=spin_s)  # a fresh future: no callback pile-up
                time.sleep(sleep_s)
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

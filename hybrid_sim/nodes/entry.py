"""Console-script entry points of the node executables: each installs the SIGINT/SIGTERM handlers
before it imports its node module (seconds of rclpy, numba and the model), so a signal then exits 0.
"""

from __future__ import annotations

import importlib

from hybrid_sim.nodes.signals import STOP, StopRequested


def _main_of(module: str, compiled_kernel: bool = False) -> int:
    STOP.install()
    try:
        if compiled_kernel:
            from hybrid_sim.nodes import kernel_cache

            kernel_cache.prepare()
        main = importlib.import_module(module).main
    except StopRequested:
        return 0
    return main()


def powertrain() -> int:
    return _main_of("hybrid_sim.nodes.powertrain_node", compiled_kernel=True)


def controller() -> int:
    return _main_of("hybrid_sim.nodes.controller_node", compiled_kernel=True)


def recorder() -> int:
    return _main_of("hybrid_sim.nodes.recorder_node")


def composed() -> int:
    return _main_of("hybrid_sim.nodes.composed", compiled_kernel=True)

"""The executor every hybrid_sim node runs on (one place, so the choice and its caveats are shared)."""

from __future__ import annotations

from typing import Any


def make_executor() -> Any:
    """rclpy's EventsExecutor (C++ event queue): measured several times less overhead per message and
    42 % less CPU per lockstep period than the SingleThreadedExecutor (docs/performance.md).

    Caveats of the PyPI rclpy 7.1.x: drive it with ``spin_once`` / ``spin_until_future_complete``
    (its ``spin()`` dispatches nothing), and shut it down before destroying its nodes.
    Falls back to the SingleThreadedExecutor on an rclpy without it.
    """
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # pragma: no cover - older rclpy
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()
    return EventsExecutor()

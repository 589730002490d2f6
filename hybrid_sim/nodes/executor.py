"""The executor every hybrid_sim node runs on (one place, so the choice and its caveats are shared)."""

from __future__ import annotations

from typing import Any

import rclpy
from rclpy.task import Future

from hybrid_sim.nodes.signals import POLL_S, stop_requested


def make_executor() -> Any:
    """rclpy's EventsExecutor (less CPU per message than the SingleThreadedExecutor,
    ``benchmarks/bench_roundtrip.py``), else the SingleThreadedExecutor. In rclpy 7.1 drive it with
    ``spin_once`` / ``spin_until_future_complete`` (its ``spin()`` dispatches nothing) and shut it
    down before destroying its nodes."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # pragma: no cover - older rclpy
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()
    return EventsExecutor()


def spin_until(executor: Any, done: Future | None = None, poll_s: float = POLL_S) -> None:
    """Dispatch in C++ until ``done`` completes (``None``: until shutdown), a stop request (looked
    at every ``poll_s``) or the context's shutdown (quietly, also while a callback runs): one
    ``spin_until_future_complete`` per ``poll_s``, not a ``spin_once`` (~30-40 µs) per message."""
    while rclpy.ok() and not stop_requested() and not (done is not None and done.done()):
        try:
            # a fresh future when there is none to wait for: each call adds a done-callback to it
            executor.spin_until_future_complete(done if done is not None else Future(), timeout_sec=poll_s)
        except Exception:
            if rclpy.ok():
                raise
            return

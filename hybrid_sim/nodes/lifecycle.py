"""The shared ``main`` of every hybrid_sim node process: start, run on one executor until done or a
stop request, and a quiet, complete shutdown (signals: :mod:`hybrid_sim.nodes.signals`)."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any

from hybrid_sim.nodes.signals import POLL_S, STOP, StopRequested


# At the end, how long the nodes' publishers may wait for their readers' acknowledgements, s (launch
# sends SIGTERM 5 s after SIGINT and SIGKILL 5 s later: the drain and this stay within that)
ACK_BUDGET_S = 2.0


def keep_running() -> bool:
    """What a node's loop runs on: rclpy's context is valid and no SIGINT/SIGTERM arrived (then the
    loop finishes the control period in hand and returns)."""
    import rclpy

    return not STOP.requested and rclpy.ok()


def wait_for_readers(nodes: Sequence[Any], budget_s: float = ACK_BUDGET_S) -> bool:
    """Wait (at most ``budget_s`` in all) until every reliable publisher of ``nodes`` has its
    messages acknowledged (destroying a writer discards what a slow reader has not taken yet);
    whether all were, in time."""
    import time

    from rclpy.duration import Duration

    deadline = time.monotonic() + budget_s
    acked = True
    for node in nodes:
        for publisher in list(node.publishers):
            left = deadline - time.monotonic()
            if left <= 0 or not publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                acked = False
    return acked


def make_executor() -> Any:
    """rclpy's EventsExecutor (Jazzy's rclpy 7.1; less CPU per message than the SingleThreadedExecutor,
    ``benchmarks/bench_roundtrip.py``). Drive it with ``spin_once`` / ``spin_until_future_complete``
    (its ``spin()`` dispatches nothing) and shut it down before destroying its nodes."""
    from rclpy.experimental import EventsExecutor

    return EventsExecutor()


def spin_until(executor: Any, done: Any = None) -> None:
    """Dispatch in C++ until the future ``done`` completes (``None``: until shutdown), a stop request
    (looked at every ``POLL_S``) or the context's shutdown (quietly, also while a callback runs): one
    ``spin_until_future_complete`` per ``POLL_S``, not a ``spin_once`` per message (each call from Python has a fixed cost)."""
    import rclpy
    from rclpy.task import Future

    while rclpy.ok() and not STOP.requested and not (done is not None and done.done()):
        try:
            # a fresh future when there is none to wait for: each call adds a done-callback to it
            executor.spin_until_future_complete(done if done is not None else Future(), timeout_sec=POLL_S)
        except Exception:
            if rclpy.ok():
                raise
            return


def ros_arguments_problem(exc: BaseException) -> str:
    """One line for a ROS argument rcl refused (a ``--params-file`` it cannot parse, a malformed
    ``-p``): rcl's reason without its source locations, and what to do for YAML aliases."""
    text = " ".join(str(exc).split())
    for prefix in ("failed to initialize rcl: ", "Failed to parse ROS arguments: "):
        text = text.replace(prefix, "")
    text = text.split(", at /", 1)[0].strip()
    if "aliasing" in text:
        text += " (ROS parameter files take no YAML anchors or aliases: write each value out)"
    return f"bad ROS arguments: {text}"


def user_arguments(name: str, argv: Sequence[str]) -> list[str] | None:
    """``argv`` without its ROS arguments (``rclpy.utilities.remove_ros_args``), or ``None`` when
    rcl refuses them: then a one-line error naming the problem is on stderr (the caller exits 2)."""
    from rclpy.utilities import remove_ros_args

    try:
        return remove_ros_args(list(argv))
    except RuntimeError as exc:  # rclpy's RCLError, a RuntimeError (exported only by a private module)
        print(f"{name}: error: {ros_arguments_problem(exc)}", file=sys.stderr)
        return None


def run_node_process(name: str, argv: Sequence[str] | None,
                     build: Callable[[], Sequence[Any]],
                     run: Callable[[Any, Sequence[Any]], int | None],
                     start_errors: tuple[type[BaseException], ...] = (),
                     report_start_error: Callable[[BaseException], None] | None = None,
                     before_init: Callable[[], None] | None = None) -> int:
    """The ``main()`` of every hybrid_sim node process (docs/ros.md, "Start and stop").

    ``before_init()`` runs before the process joins the graph; ``build()`` creates the nodes (one of
    ``start_errors`` from it: ``report_start_error(exc)``, default a FATAL line, exit code 2);
    ``run(executor, nodes)`` spins and returns the exit code (``None`` = 0). Then, whatever happened:
    the executor shut down, :func:`wait_for_readers`, each node's ``finish()`` (if any) and
    ``destroy_node``, ``rclpy.try_shutdown``. Refused ROS arguments: exit code 2; SIGINT/SIGTERM: 0."""
    stop = STOP.install()
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    args = list(sys.argv if argv is None else argv)
    if user_arguments(name, args) is None:  # refused ROS arguments: before any slow start-up work
        return 2
    nodes: list[Any] = []
    executor = None
    code = 0
    try:
        if before_init is not None:
            before_init()
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        try:
            nodes = list(build())
        except start_errors as exc:
            if report_start_error is not None:
                report_start_error(exc)
            else:
                rclpy.logging.get_logger(name).fatal(f"cannot start: {exc}")
            return 2
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        stop.running()
        if not stop.requested:
            code = run(executor, nodes) or 0
    except StopRequested:
        code = 0
    except (KeyboardInterrupt, ExternalShutdownException):  # rclpy shut down by someone else
        code = 0
    finally:
        stop.stopping()
        if stop.requested and nodes:
            nodes[0].get_logger().info(f"{stop.name()}: stopping")
        if executor is not None:
            executor.shutdown()
        wait_for_readers(nodes)
        for node in reversed(nodes):
            finish = getattr(node, "finish", None)
            if finish is not None:
                finish()
            node.destroy_node()
        rclpy.try_shutdown()
    return code

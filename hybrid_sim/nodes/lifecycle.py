"""How a hybrid_sim node process starts and stops: SIGINT/SIGTERM handling and the shared ``main``.

ROS users stop nodes with SIGINT (a terminal Ctrl-C reaches the whole process group, and launch
forwards one more to each child) and SIGTERM (launch's escalation). rclpy's own handlers shut the
context down at once from a background thread, in the middle of whatever the node is doing (half a
control period published, a callback publishing on an invalid context, ``/rosout`` errors), and
chain to Python's ``KeyboardInterrupt``, which the second signal of a Ctrl-C under launch raises in
the middle of the cleanup (no ``metadata.yaml``, exit code -2). So rclpy is initialised without
its handlers and these ones are used instead (:func:`install_signal_handlers`):

* **starting** (imports, the kernel, node construction): the first signal raises
  :class:`StopRequested`; the process ends there with exit code 0;
* **running**: a signal only sets :attr:`StopSignals.requested`; the node's loop notices it within
  :data:`POLL_S`, finishes what it has in hand (a control period is published whole) and returns;
* **stopping** (from the first signal, or once the node is done): every further signal is
  ignored; the node shuts down with its context still valid (no ``/rosout`` errors), rclpy last.

Any number of signals, in any phase, therefore ends the process with exit code 0 and no
traceback. Free of rclpy at import (the console scripts install the handlers before importing it:
:mod:`hybrid_sim.nodes.entry`).
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["POLL_S", "STOP", "StopRequested", "StopSignals", "install_signal_handlers", "keep_running",
           "run_node_process", "stop_requested", "wait_for_readers"]

# Longest a loop waits in the executor before it looks at the stop flag again, s: the delay between
# a signal and the start of the shutdown (a Python signal handler only runs between bytecodes, not
# while the executor waits in C++).
POLL_S = 0.1
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
# At the end, how long the nodes' publishers may wait for their readers' acknowledgements, s (launch
# sends SIGTERM 5 s after SIGINT and SIGKILL 5 s later: the drain and this stay within that)
ACK_BUDGET_S = 2.0


class StopRequested(BaseException):
    """A SIGINT/SIGTERM arrived while the process was starting (a BaseException, so that no
    ``except Exception`` on the way swallows it)."""


class StopSignals:
    """The process's SIGINT/SIGTERM state: phase, how many arrived, which came first."""

    def __init__(self) -> None:
        self.phase = "starting"
        self.count = 0
        self.first: int | None = None
        self.installed = False

    @property
    def requested(self) -> bool:
        return self.count > 0

    def install(self) -> StopSignals:
        if not self.installed:
            for sig in STOP_SIGNALS:
                signal.signal(sig, self._on_signal)
            self.installed = True
        return self

    def _on_signal(self, signum: int, frame: Any) -> None:
        self.count += 1
        if self.first is None:
            self.first = signum
            if self.phase == "starting":
                self.stopping()
                raise StopRequested(signum)

    def running(self) -> None:
        """From now a signal only sets the flag (the node's loop polls it)."""
        if self.phase == "starting":
            self.phase = "running"

    def stopping(self) -> None:
        """From now every signal is ignored (SIG_IGN, not a Python handler: Python's finalization
        resets a Python handler to SIG_DFL, and a signal then would kill the exiting process)."""
        self.phase = "stopping"
        if self.installed:
            for sig in STOP_SIGNALS:
                signal.signal(sig, signal.SIG_IGN)

    def name(self) -> str:
        return signal.Signals(self.first).name if self.first is not None else "no signal"


STOP = StopSignals()


def install_signal_handlers() -> StopSignals:
    """Install the handlers (idempotent) and return the process's :data:`STOP`."""
    return STOP.install()


def stop_requested() -> bool:
    """True once SIGINT/SIGTERM arrived (always False where the handlers are not installed, e.g.
    nodes built inside a test process: their loops end with the context as before)."""
    return STOP.count > 0


def keep_running() -> bool:
    """What a node's loop runs on: rclpy's context is valid and no SIGINT/SIGTERM arrived (then the
    loop finishes the control period in hand and returns)."""
    import rclpy

    return STOP.count == 0 and rclpy.ok()


def wait_for_readers(nodes: Sequence[Any], budget_s: float = ACK_BUDGET_S) -> bool:
    """Wait (at most ``budget_s`` in all) until every reliable publisher of ``nodes`` has its
    messages acknowledged by its readers: destroying a writer discards what a slow reader (the
    recorder, behind by a few hundred messages at full lockstep speed) has not taken yet. Returns
    whether all were acknowledged in time."""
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


def run_node_process(name: str, argv: Sequence[str] | None,
                     build: Callable[[], Sequence[Any]],
                     run: Callable[[Any, Sequence[Any]], int | None],
                     start_errors: tuple[type[BaseException], ...] = (),
                     report_start_error: Callable[[BaseException], None] | None = None,
                     before_init: Callable[[], None] | None = None) -> int:
    """The ``main()`` of a node process, one implementation for every hybrid_sim executable.

    ``before_init()`` (e.g. loading the compiled model kernel) runs before the process joins the
    ROS graph. ``build()`` creates the nodes (after ``rclpy.init`` without rclpy's signal handlers); one of
    ``start_errors`` from it is a bad configuration: ``report_start_error(exc)`` says so (default:
    a FATAL log line naming it), exit code 2.
    ``run(executor, nodes)`` spins until done or :func:`stop_requested` and returns the exit code
    (``None`` = 0). Afterwards, whatever happened: the executor is shut down, the publishers wait
    for their readers (:func:`wait_for_readers`), each node's ``finish()`` (if it has one: finish
    the bag, close files) is called and the node destroyed, then rclpy is shut down. Exit code 0 on SIGINT/SIGTERM in any phase."""
    stop = install_signal_handlers()
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from hybrid_sim.nodes.executor import make_executor

    args = list(sys.argv if argv is None else argv)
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

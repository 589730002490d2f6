"""SIGINT/SIGTERM in a hybrid_sim node process, free of rclpy: while starting the first signal raises
:class:`StopRequested`, while running it sets the flag the loops poll, while stopping signals are
ignored (docs/ros.md, "Start and stop").
"""

from __future__ import annotations

import signal
from typing import Any


# Longest a loop waits in the executor (in C++, where no Python signal handler runs) before it looks
# at the stop flag again, s
POLL_S = 0.1
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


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
        """True once SIGINT/SIGTERM arrived (always False where the handlers are not installed, e.g.
        nodes built inside a test process: their loops end with the context as before)."""
        return self.count > 0

    def install(self) -> StopSignals:
        """Install the handlers (idempotent)."""
        if not self.installed:
            for sig in STOP_SIGNALS:
                signal.signal(sig, self._on_signal)
            self.installed = True
        return self

    def _on_signal(self, signum: int, _frame: Any) -> None:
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

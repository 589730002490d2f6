"""Shared test fixtures: DDS isolation before any rclpy use, and helpers to run the project's
executables as separate processes (own process group, stopped with SIGINT to the group).

Run the ROS tests through ``bash tools/test`` (or ``python -m hybrid_sim.isolation python -m pytest``):
the ``ros_isolated`` fixture fails (it does not skip) when the session is not isolated.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import pytest

from hybrid_sim.isolation import IsolationError, assert_isolated, isolated_env

REPO_ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def ros_isolated() -> dict[str, object]:
    """Assert (before any rclpy use) that this process is in a private network namespace or uses the
    SHM-only DDS profile; fail the test otherwise. Returns the isolation status."""
    try:
        status = assert_isolated()
    except IsolationError as exc:
        pytest.fail(str(exc), pytrace=False)
    # this process and the children it starts must share one (random) domain
    os.environ.setdefault("ROS_DOMAIN_ID", isolated_env()["ROS_DOMAIN_ID"])
    return status


@pytest.fixture
def rclpy_context(ros_isolated: dict[str, object]) -> Iterator[object]:
    """An initialised rclpy context of its own (isolated), shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


def executable(name: str) -> str:
    """Path of a console script of this project: next to the running interpreter first (the venv),
    then on PATH."""
    for candidate in (Path(sys.executable).parent / name, shutil.which(name)):
        if candidate and Path(candidate).is_file() and os.access(candidate, os.X_OK):
            return str(candidate)
    raise FileNotFoundError(f"executable {name!r} not found next to {sys.executable} nor on PATH")


@pytest.fixture(scope="session")
def find_executable():
    """``find_executable(name) -> path`` of a console script of this project (tests import no
    helpers from conftest: several conftest modules share that name)."""
    return executable


class NodeProcess:
    """A child process in its own session/process group, with its output captured to a file."""

    def __init__(self, argv: Sequence[str], log_path: Path, env: dict[str, str] | None = None) -> None:
        self.argv = list(argv)
        self.log_path = log_path
        self._log = open(log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(
            self.argv,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=isolated_env(env) if env is not None else isolated_env(),
            start_new_session=True,
        )

    @property
    def returncode(self) -> int | None:
        return self.proc.poll()

    def output(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def signal_group(self, sig: int) -> None:
        try:
            os.killpg(self.proc.pid, sig)
        except ProcessLookupError:
            pass

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 10.0) -> int:
        """Signal the process group, wait; SIGKILL the group if it does not end in time."""
        if self.proc.poll() is None:
            self.signal_group(sig)
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.signal_group(signal.SIGKILL)
                self.proc.wait(timeout=5.0)
        self._log.close()
        return self.proc.returncode

    def wait(self, timeout_s: float) -> int:
        return self.proc.wait(timeout=timeout_s)


@pytest.fixture
def start_process(ros_isolated: dict[str, object], tmp_path: Path) -> Iterator[object]:
    """Factory: ``start_process(argv, name=None, env=None) -> NodeProcess``; every process still
    running at teardown gets SIGINT to its group (then SIGKILL)."""
    started: list[NodeProcess] = []

    def start(argv: Sequence[str], name: str | None = None, env: dict[str, str] | None = None) -> NodeProcess:
        label = name or Path(argv[0]).name
        proc = NodeProcess(argv, tmp_path / f"{label}-{len(started)}.log", env=env)
        started.append(proc)
        return proc

    yield start
    for proc in reversed(started):
        proc.stop()


def wait_for(predicate, timeout_s: float, interval_s: float = 0.01, spin=None) -> bool:
    """Poll ``predicate`` (calling ``spin()`` between polls if given) until true or timeout."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        if spin is not None:
            spin()
        else:
            time.sleep(interval_s)
    return bool(predicate())

"""Shared helpers of the benchmarks: timing statistics, machine description, isolation re-exec.

Not part of the package; each script imports it through its own directory (``sys.path``).
"""

from __future__ import annotations

import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

ISOLATED_FLAG = "HYBRID_SIM_BENCH_ISOLATED"

CLI = [sys.executable, "-c", "import sys; from hybrid_sim.cli import main; sys.exit(main())"]
"""The ``hybrid-sim`` console script's body as a command: with ``-c`` the package comes from
PYTHONPATH (this checkout, or another one's with ``first_on_path``), not the installed script's."""


def first_on_path(tree: Path | str = REPO, env: dict[str, str] | None = None) -> dict[str, str]:
    """A copy of ``env`` (default: this process's environment) with ``tree`` first on PYTHONPATH."""
    env = dict(os.environ if env is None else env)
    env["PYTHONPATH"] = os.pathsep.join([str(tree)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


def machine() -> str:
    """One line: CPU model, cores, Python, load average (these machines are shared)."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()
    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"load avg {load[0]:.2f}/{load[1]:.2f}/{load[2]:.2f}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")


def load_now() -> str:
    la = os.getloadavg()
    return f"{la[0]:.2f}"


def percentile(values, q: float) -> float:
    """Nearest-rank-interpolated percentile (q in 0..100) of a sequence of numbers."""
    xs = sorted(values)
    if not xs:
        return float("nan")
    pos = (len(xs) - 1) * q / 100.0
    lo = int(pos)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (pos - lo)


def median(values) -> float:
    return statistics.median(values)


def ensure_isolated(argv: list[str] | None = None) -> None:
    """Re-exec this script through ``python -m hybrid_sim.isolation`` (private netns + SHM-only
    profile + random domain) unless that already happened. Call before importing rclpy."""
    if os.environ.get(ISOLATED_FLAG) == "1":
        from hybrid_sim.isolation import assert_isolated

        assert_isolated()
        return
    env = first_on_path()
    env[ISOLATED_FLAG] = "1"
    cmd = [sys.executable, "-m", "hybrid_sim.isolation", sys.executable, *(argv if argv is not None else sys.argv)]
    sys.stdout.flush()
    os.execvpe(cmd[0], cmd, env)


def child_env() -> dict[str, str]:
    """Environment for ROS child processes of an isolated benchmark (same domain and profile)."""
    env = first_on_path()
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def stop_process(proc: subprocess.Popen, sig: int = 2, timeout: float = 10.0) -> int | None:
    """Signal the process group of ``proc`` (started with ``start_new_session=True``), then wait;
    SIGKILL the group if it does not exit in ``timeout``."""
    import signal

    if proc.poll() is not None:
        return proc.returncode
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        return proc.poll()
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        return proc.wait(timeout=5)

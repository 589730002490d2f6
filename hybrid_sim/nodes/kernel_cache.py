"""First start without a compile in the way: the model kernel's numba cache, per user.

numba compiles :mod:`hybrid_sim.model.kernel` in ~10 s of CPU (30 s of wall time on a loaded
2-core machine) and caches the result; a process that finds it in the cache loads it in well under
a second. A node must not sit in the ROS graph while it compiles (``ros2 node list`` would show a
node without its topics), and a first start must not take half a minute. So, before the node
module is imported (:func:`prepare`, called by the ``powertrain`` and ``composed`` entry points):

* the cache lives in a user-writable directory: ``NUMBA_CACHE_DIR`` if set, else
  ``$XDG_CACHE_HOME/hybrid_sim/numba`` (``~/.cache/hybrid_sim/numba``), so an installed package
  (read-only ``site-packages``, a colcon ``install/``) caches too;
* when the compiled kernel is known to be in that cache (a stamp file written after a successful
  compile, keyed by the kernel source's size and mtime, numba's and Python's versions: numba's own
  invalidation rule), it is loaded now, before the node joins the graph;
* otherwise this process runs the interpreted kernel (the same functions, the same floats: the
  kernel's contract, ``HYBRID_SIM_JIT=0``; ~10x slower) and a detached, niced background process
  (``python -m hybrid_sim.nodes.kernel_cache``) compiles into the cache for the next start.

``HYBRID_SIM_JIT=0`` in the environment keeps the interpreted kernel and starts no compile.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import subprocess
import sys
from pathlib import Path

__all__ = ["cache_dir", "choice", "compile_into_cache", "prepare", "ready_stamp"]

KERNEL_SOURCE = Path(__file__).resolve().parents[1] / "model" / "kernel.py"
BACKGROUND_NICE = 10
choice = ""  # what prepare() chose, for the node's start-up log line


def cache_dir() -> Path:
    """The numba cache directory of this user (``NUMBA_CACHE_DIR``, else the XDG cache dir)."""
    configured = os.environ.get("NUMBA_CACHE_DIR", "").strip()
    if configured:
        return Path(configured)
    base = os.environ.get("XDG_CACHE_HOME", "").strip() or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "hybrid_sim" / "numba"


def ready_stamp(directory: Path) -> Path:
    """The stamp file that says the compiled kernel of this source is in ``directory``."""
    import importlib.metadata

    try:
        numba_version = importlib.metadata.version("numba")
    except importlib.metadata.PackageNotFoundError:
        numba_version = "none"
    st = KERNEL_SOURCE.stat()
    key = f"{st.st_size}:{st.st_mtime_ns}:{numba_version}:{sys.version_info[:3]}:{KERNEL_SOURCE}"
    return directory / f"hybrid_sim_kernel_{hashlib.sha1(key.encode()).hexdigest()[:16]}.ready"


def _jit_requested() -> bool:
    return os.environ.get("HYBRID_SIM_JIT", "1").strip().lower() not in ("0", "false", "no", "off")


def prepare() -> str:
    """Choose this process's kernel before ``hybrid_sim.model`` is imported (see the module
    docstring); returns (and keeps in :data:`choice`) what was chosen, for the log."""
    global choice
    choice = _choose()
    return choice


def _choose() -> str:
    if not _jit_requested():
        return "interpreted kernel (HYBRID_SIM_JIT=0)"
    directory = cache_dir()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        writable = os.access(directory, os.W_OK)
    except OSError:
        writable = False
    if not writable:
        os.environ["HYBRID_SIM_JIT"] = "0"
        return (f"interpreted kernel (numba cache {directory} not writable)")
    os.environ["NUMBA_CACHE_DIR"] = str(directory)
    if ready_stamp(directory).exists():
        _warm_up()
        return (f"compiled kernel (numba cache {directory})")
    os.environ["HYBRID_SIM_JIT"] = "0"
    pid = _start_background_compile(directory)
    return (f"interpreted kernel for this run (same floats, slower): the compiled one is not in "
                        f"{directory} yet; compiling it there in the background (pid {pid}) for the next start")


def _warm_up() -> None:
    """Load (or, if the cache was emptied behind the stamp, compile) the kernel now."""
    from hybrid_sim.model import Powertrain, load_params

    Powertrain(load_params("prius_gen2"), dt_s=1e-3)  # Powertrain loads the kernel with one step


def _start_background_compile(directory: Path) -> int:
    env = dict(os.environ, HYBRID_SIM_JIT="1", NUMBA_CACHE_DIR=str(directory))
    proc = subprocess.Popen([sys.executable, "-m", "hybrid_sim.nodes.kernel_cache"], env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # not in the node's process group: a Ctrl-C does not cut it off
    return proc.pid


def compile_into_cache() -> bool:
    """Compile the kernel into :func:`cache_dir` and write the stamp (one compiler at a time:
    returns False if another holds the lock)."""
    directory = cache_dir()
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / "hybrid_sim_kernel.lock", "w") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return False
        stamp = ready_stamp(directory)
        if not stamp.exists():
            os.environ["NUMBA_CACHE_DIR"] = str(directory)
            _warm_up()
            tmp = stamp.with_suffix(".tmp")
            tmp.write_text("compiled\n")
            tmp.replace(stamp)
    return True


if __name__ == "__main__":
    os.nice(BACKGROUND_NICE)
    compile_into_cache()

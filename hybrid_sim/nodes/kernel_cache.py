"""First start without a compile in the way (docs/ros.md, "Start and stop"): the compiled kernel when a
stamp file (keyed by :func:`hybrid_sim.jit.source_key`) says it is in numba's cache, else the
interpreted one while a detached, niced ``python -m hybrid_sim.nodes.kernel_cache`` compiles it.
"""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
from pathlib import Path

from hybrid_sim import jit


BACKGROUND_NICE = 10
choice = ""  # what prepare() chose, for the node's start-up log line


def ready_stamp(directory: Path) -> Path:
    """The stamp file that says the compiled kernels of these sources are in the cache (beside
    ``hybrid_sim.jit.cache_base``)."""
    return directory / f"hybrid_sim_kernel_{jit.source_key()}.ready"


def prepare() -> str:
    """Choose this process's kernel before ``hybrid_sim.model`` is imported (see the module
    docstring); returns (and keeps in :data:`choice`) what was chosen, for the log."""
    global choice
    choice = _choose()
    return choice


def _choose() -> str:
    if not jit.requested():
        return "interpreted kernel (HYBRID_SIM_JIT=0)"
    directory = jit.cache_base()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        ready = ready_stamp(directory).exists()
    except OSError as exc:
        os.environ["HYBRID_SIM_JIT"] = "0"
        return f"interpreted kernel ({directory}: {exc.strerror or exc})"
    if ready:
        return "compiled kernel (numba cache)"
    os.environ["HYBRID_SIM_JIT"] = "0"
    pid = _start_background_compile()
    return (f"interpreted kernel for this run (same floats, slower): the compiled one is not cached yet; "
            f"compiling it in the background (pid {pid}) for the next start")


def warm_up() -> None:
    """Load (or compile, then write the stamp) the kernel now if this process runs it compiled, so
    that the node joins the graph ready."""
    from hybrid_sim.control.controller import warm_up_kernel
    from hybrid_sim.model import Powertrain, kernel, load_params

    if not kernel.jit_enabled():
        return
    params = load_params("prius_gen2")
    Powertrain(params, dt_s=1e-3)  # loads (or compiles) the kernel with one step
    warm_up_kernel(params)  # and the controller's (hybrid_sim.control.kernel)
    try:
        _write_stamp(ready_stamp(jit.cache_base()))
    except OSError:
        pass  # no stamp: the next start runs interpreted once more and compiles again


def _write_stamp(stamp: Path) -> None:
    if stamp.exists():
        return
    stamp.parent.mkdir(parents=True, exist_ok=True)
    tmp = stamp.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text("compiled\n")
    tmp.replace(stamp)


def _start_background_compile() -> int:
    env = dict(os.environ, HYBRID_SIM_JIT="1")
    proc = subprocess.Popen([sys.executable, "-m", "hybrid_sim.nodes.kernel_cache"], env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # not in the node's process group: a Ctrl-C does not cut it off
    return proc.pid


def compile_into_cache() -> bool:
    """Compile the kernel into numba's cache and write the stamp (one compiler at a time: returns
    False if another holds the lock)."""
    directory = jit.cache_base()
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / "hybrid_sim_kernel.lock", "w") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return False
        if not ready_stamp(directory).exists():
            warm_up()
    return True


if __name__ == "__main__":
    os.nice(BACKGROUND_NICE)
    compile_into_cache()

"""The one numba switch of every compiled module, and their one on-disk cache.

The compiled modules (:data:`KERNEL_SOURCES`) are plain Python functions that numba compiles with
``njit(cache=True)`` when it is importable and ``HYBRID_SIM_JIT`` is not ``0``; otherwise the same
functions run as Python, with the same floats.

They are compiled without numba's reference-counting runtime (NRT) unless they ask for it
(:func:`compile`'s ``runtime``: slices, new arrays): the kernels allocate nothing and work on the
arrays their Python caller passes and keeps alive. With NRT every call between compiled functions
counted a reference on each array argument (an atomic add and subtract per array), more than half
of the plant step's cost (benchmarks/README.md). A function that needs NRT without asking fails
to compile, loudly.

numba's cache invalidates a compiled function only when *its own* source file changes, but a
kernel function compiles in the functions it calls from the other kernel files: after an edit of
``model/kernel.py``, a cached ``control/kernel.py`` or ``sim/compiled.py`` would still run the old
plant. So every function compiled here is cached in one directory keyed by the contents of all the
kernel sources and of this module (the compile options), and numba's and Python's versions
(:func:`cache_dir`): any edit selects a new,
empty directory. The base is ``NUMBA_CACHE_DIR`` when set, else ``$XDG_CACHE_HOME/hybrid_sim``
(``~/.cache/hybrid_sim``); where it cannot be written, numba falls back to its own locations.

Imports nothing of hybrid_sim (``nodes.kernel_cache`` reads it before the model is imported).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

__all__ = ["KERNEL_SOURCES", "cache_base", "cache_dir", "compile", "compile_inline", "enabled", "requested", "source_key"]

_PACKAGE = Path(__file__).resolve().parent
# every module that compiles functions through :func:`compile` (tests/test_jit.py checks the list)
KERNEL_SOURCES = tuple(_PACKAGE / rel for rel in
                       ("model/kernel.py", "control/kernel.py", "sim/compiled.py", "optimal/dp.py",
                        "bag/mcap_file.py"))

F = TypeVar("F", bound=Callable)


def requested() -> bool:
    """False when ``HYBRID_SIM_JIT`` is 0/false/no/off in the environment."""
    return os.environ.get("HYBRID_SIM_JIT", "1").strip().lower() not in ("0", "false", "no", "off")


@functools.cache
def enabled() -> bool:
    """True when the functions of this process run compiled (numba importable and not
    :func:`requested` off; decided at the first call, when the first kernel module is imported)."""
    return requested() and importlib.util.find_spec("numba") is not None


@functools.cache
def source_key() -> str:
    """A digest of the kernel sources' and this module's contents and of numba's and Python's versions."""
    import importlib.metadata

    digest = hashlib.sha1()
    try:
        digest.update(importlib.metadata.version("numba").encode())
    except importlib.metadata.PackageNotFoundError:
        digest.update(b"no numba")
    digest.update(repr(sys.version_info[:3]).encode())
    for path in (*KERNEL_SOURCES, Path(__file__)):  # this module: the compile options
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_base() -> Path:
    """``NUMBA_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/hybrid_sim`` (``~/.cache/hybrid_sim``)."""
    configured = os.environ.get("NUMBA_CACHE_DIR", "").strip()
    if configured:
        return Path(configured)
    base = os.environ.get("XDG_CACHE_HOME", "").strip() or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "hybrid_sim"


def cache_dir() -> Path:
    """Where the compiled functions of these sources are cached."""
    return cache_base() / f"numba-{source_key()}"


@functools.cache
def _numba() -> Any:
    """numba, its array-math module imported with ``scipy.linalg`` hidden when not yet imported.

    That module imports ``scipy.linalg`` (0.13 s of CPU, a quarter of numba's import and set-up
    before the first call) only to choose how ``np.correlate``/``np.convolve`` compile (BLAS or a plain
    loop); no kernel calls them. Later imports of ``scipy.linalg`` are unaffected."""
    import numba

    if "scipy.linalg" not in sys.modules:
        sys.modules["scipy.linalg"] = None  # type: ignore[assignment]  # `import scipy.linalg...` raises ImportError
        try:
            import numba.np.arraymath  # noqa: F401
        finally:
            del sys.modules["scipy.linalg"]
    return numba


def compile(fn: F, inline: bool = False, runtime: bool = False, nogil: bool = False) -> F:  # noqa: A001 - the module's verb
    """``fn`` compiled with ``numba.njit(cache=True)`` into :func:`cache_dir` (``inline``: inlined
    into its compiled callers; ``runtime``: with numba's NRT, for a function that slices or makes
    arrays; ``nogil``: a call from Python releases the GIL, so that another thread runs Python
    meanwhile), or ``fn`` itself when not :func:`enabled`."""
    if not enabled():
        return fn
    numba = _numba()
    config: Any = numba.config  # its settings are module attributes set from the environment at import
    saved = config.CACHE_DIR  # read by numba when the function's cache is set up, here
    config.CACHE_DIR = str(cache_dir())
    try:
        njit: Any = numba.njit  # its stubs do not list _nrt
        # a Dispatcher, called as fn is
        return cast(F, njit(cache=True, inline="always" if inline else "never", _nrt=runtime, nogil=nogil)(fn))
    finally:
        config.CACHE_DIR = saved


def compile_inline(fn: F) -> F:
    """:func:`compile` with the function inlined into its compiled callers (small functions called
    per RK4 stage, whose bodies cost less than a call that passes their array arguments field by
    field)."""
    return compile(fn, inline=True)

"""The one numba switch of every compiled module (:data:`KERNEL_SOURCES`), their one on-disk cache
keyed by all the kernel sources (docs/control.md), and the :func:`pointer` / :func:`borrowed`
argument passing of their entry points (docs/performance.md, "1. The model step"). Without numba,
or with ``HYBRID_SIM_JIT=0``, the same functions run as Python, with the same floats.

Imports nothing of hybrid_sim (``nodes.kernel_cache`` reads it before the model is imported).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.util
import os
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar, cast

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


@contextlib.contextmanager
def _hidden(module: str) -> Iterator[None]:
    """``import module`` raises ImportError inside the block, unless it is imported already."""
    if module in sys.modules:
        yield
        return
    sys.modules[module] = None  # type: ignore[assignment]
    try:
        yield
    finally:
        del sys.modules[module]


@functools.cache
def _numba() -> Any:
    """numba, imported with ``coverage`` hidden (a test tool numba imports to report compiled lines
    to a coverage run, which has imported it before) and ``scipy`` hidden (imported only to check
    its version), and its array-math module with ``scipy.linalg`` hidden (imported only to compile
    ``np.correlate``/``np.convolve``, which no kernel calls), each unless imported already. Later
    imports of each are unaffected."""
    with _hidden("coverage"), _hidden("scipy"):
        import numba
    with _hidden("scipy.linalg"):
        import numba.np.arraymath  # noqa: F401
    _register_pointer_and_borrowed(numba)
    return numba


def pointer(array: Any) -> Any:
    """``array`` itself; in compiled code, a typed pointer to a C-contiguous array's first element
    (``numba.types.CPointer``: indexing only, no length, slices or rows). It is valid while the
    caller keeps ``array``."""
    return array


def borrowed(array: Any) -> Any:
    """``array`` itself; in compiled code, the same C-contiguous array as a view that owns no memory
    (``numba.carray`` of its address: no NRT meminfo, so its reference counts are a null check).
    It is valid while the caller keeps ``array``."""
    return array


def _register_pointer_and_borrowed(numba: Any) -> None:
    """The compiled :func:`pointer` and :func:`borrowed` (``numba.extending.overload``); the address
    becomes a typed pointer as in numba's documented ``intrinsic`` example (``inttoptr``)."""
    from numba import types
    from numba.extending import intrinsic, overload

    @intrinsic
    def address_as_pointer(typingctx: Any, address: Any, dtype: Any) -> Any:
        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

        return types.CPointer(dtype.dtype)(address, dtype), codegen

    def check_contiguous(array: Any) -> None:
        if not (isinstance(array, types.Array) and array.layout == "C"):
            raise TypeError(f"jit.pointer / jit.borrowed take a C-contiguous array, not {array}")

    # numba compares these typing functions' parameter names and annotations with the implementations'
    @overload(pointer)
    def pointer_compiled(array):
        check_contiguous(array)
        return lambda array: address_as_pointer(array.ctypes.data, array.dtype)

    @overload(borrowed)
    def borrowed_compiled(array):
        check_contiguous(array)
        return lambda array: numba.carray(address_as_pointer(array.ctypes.data, array.dtype), array.shape)


def compile(fn: F, inline: bool = False, nogil: bool = False) -> F:  # noqa: A001 - the module's verb
    """``fn`` compiled with ``numba.njit(cache=True)`` into :func:`cache_dir` (``inline``: inlined
    into its compiled callers; ``nogil``: a call from Python releases the GIL, so that another
    thread runs Python meanwhile), or ``fn`` itself when not :func:`enabled`."""
    if not enabled():
        return fn
    numba = _numba()
    config: Any = numba.config  # its settings are module attributes set from the environment at import
    saved = config.CACHE_DIR  # read by numba when the function's cache is set up, here
    config.CACHE_DIR = str(cache_dir())
    try:
        # a Dispatcher, called as fn is
        return cast(F, numba.njit(cache=True, inline="always" if inline else "never", nogil=nogil)(fn))
    finally:
        config.CACHE_DIR = saved


def compile_inline(fn: F) -> F:
    """:func:`compile` with the function inlined into its compiled callers (small functions whose
    bodies cost less than a call)."""
    return compile(fn, inline=True)

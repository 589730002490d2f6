"""hybrid_sim.jit: every module that compiles with numba is in KERNEL_SOURCES (so that an edit of
any of them selects a new cache), and the cache key follows the sources' contents."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from hybrid_sim import jit

PACKAGE = Path(jit.__file__).resolve().parent


def test_every_compiling_module_is_a_kernel_source() -> None:
    compiling = {p for p in PACKAGE.rglob("*.py")
                 if p.name != "jit.py" and ("jit.compile" in p.read_text(encoding="utf-8")
                                            or "njit" in p.read_text(encoding="utf-8"))}
    assert compiling == set(jit.KERNEL_SOURCES), sorted(str(p.relative_to(PACKAGE)) for p in compiling ^ set(jit.KERNEL_SOURCES))


def test_the_cache_directory_follows_the_sources_and_the_base(tmp_path: Path) -> None:
    """A copy of the package with one kernel source (then jit.py, the compile options) edited gets
    another cache directory; the base is NUMBA_CACHE_DIR when set."""
    import shutil

    copy = tmp_path / "hybrid_sim"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    probe = "import hybrid_sim.jit as j; print(j.cache_dir())"

    def cache_dir_of(root: Path, **env: str) -> str:
        out = subprocess.run([sys.executable, "-c", probe], cwd=root, capture_output=True, text=True, check=True,
                             env={"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "PYTHONPATH": str(root), **env})
        return out.stdout.strip()

    before = cache_dir_of(tmp_path, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    assert before.startswith(str(tmp_path / "cache" / "numba-"))
    with open(copy / "model" / "kernel.py", "a", encoding="utf-8") as f:
        f.write("\n# an edit\n")
    after = cache_dir_of(tmp_path, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    assert after != before and after.startswith(str(tmp_path / "cache" / "numba-"))
    with open(copy / "jit.py", "a", encoding="utf-8") as f:  # the compile options
        f.write("\n# an edit\n")
    assert cache_dir_of(tmp_path, NUMBA_CACHE_DIR=str(tmp_path / "cache")) not in (before, after)
    assert cache_dir_of(tmp_path).startswith(str(tmp_path / ".cache" / "hybrid_sim" / "numba-"))


def test_compiled_functions_are_cached_in_the_keyed_directory(tmp_path: Path) -> None:
    """A compiled kernel function writes its numba cache into jit.cache_dir(), nowhere else."""
    code = ("import numpy as np; from hybrid_sim.model import kernel as k; from hybrid_sim import jit; "
            "assert jit.enabled(); assert k.interp(0.5, np.array([0.0, 1.0]), np.array([0.0, 2.0])) == 1.0; "
            "print(jit.cache_dir())")
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": str(PACKAGE.parent)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    cache = Path(out.stdout.strip().splitlines()[-1])
    files = [p for p in (tmp_path / "cache").rglob("*") if p.suffix in (".nbi", ".nbc")]
    assert files and all(cache in p.parents for p in files), files


def test_a_cached_compiled_call_does_not_import_scipy_linalg_or_coverage(tmp_path: Path) -> None:
    """numba's set-up for the first call of a cached compiled function runs without importing
    scipy.linalg (its array-math module would) or coverage (numba would, where installed); both
    still import afterwards. (A compile, the first process here, may import scipy.linalg.)"""
    code = ("import sys, importlib.util; from hybrid_sim.model import kernel as k; import numpy as np; "
            "assert k.interp(0.5, np.array([0.0, 1.0]), np.array([0.0, 2.0])) == 1.0; "
            "print('scipy.linalg' in sys.modules, 'numba.np.arraymath' in sys.modules, 'coverage' in sys.modules); "
            "import scipy.linalg; print(scipy.linalg.norm([3.0, 4.0])); "
            "print(importlib.util.find_spec('coverage') is None or __import__('coverage').__name__ == 'coverage')")
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": str(PACKAGE.parent)}
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
            for _ in range(2)]
    assert all(r.returncode == 0 for r in runs), [r.stderr[-2000:] for r in runs]
    assert runs[1].stdout.split() == ["False", "True", "False", "5.0", "True"]


POINTER_AND_BORROWED = """
import numpy as np
from hybrid_sim import jit


def double_into(a, b):
    p, v = jit.pointer(a), jit.borrowed(b)
    for i in range(len(v)):
        p[i] = 2.0 * v[i]
    v[0] = -1.0


a, b = np.zeros(3), np.array([1.0, 2.0, 3.0])
jit.compile(double_into)(a, b)
print(jit.enabled(), a.tolist(), b.tolist(), jit.pointer(a) is a, jit.borrowed(b) is b)
try:
    jit.compile(double_into)(a, b[::2])
except Exception as e:
    print("strided:", "C-contiguous" in str(e))
"""


def test_pointer_and_borrowed_are_the_callers_array(tmp_path: Path) -> None:
    """Compiled, jit.pointer indexes and writes the caller's array and jit.borrowed is a view of it
    (its length, its elements, written through); in Python both are the array itself. A strided
    array is refused, loudly."""
    script = tmp_path / "pointer_and_borrowed.py"  # a file: numba caches only functions that have one
    script.write_text(POINTER_AND_BORROWED, encoding="utf-8")
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": str(PACKAGE.parent)}
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.strip().splitlines()
    assert lines[0] == "True [2.0, 4.0, 6.0] [-1.0, 2.0, 3.0] True True"
    assert lines[1] == "strided: True"

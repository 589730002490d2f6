"""``ruff check`` with the rule set of pyproject.toml ([tool.ruff.lint]: what would fail at run time, and unused imports)
passes on the package, the tests, the tools and the benchmarks; ``mypy`` with [tool.mypy] passes on
the package."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_ruff_check_passes() -> None:
    proc = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "hybrid_sim", "tests", "tools", "benchmarks"],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_mypy_passes() -> None:
    # the cache lives in the venv (sys.prefix): a warm run takes about a second, a cold one ~10 s
    cache = Path(sys.prefix) / "mypy-cache"
    proc = subprocess.run([sys.executable, "-m", "mypy", "--cache-dir", str(cache), "--no-error-summary"],
                          cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr

"""Fixtures of the analysis tests: synthetic bags written with rosbags' own writer (foreign bags)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from synthetic_bag import write_synthetic_bag  # noqa: E402


@pytest.fixture(scope="session")
def synthetic(tmp_path_factory):
    """A 20 s synthetic bag with every topic, a 0.01 rad/s residual spike and a closing ledger."""
    path = tmp_path_factory.mktemp("synthetic") / "run"
    expected = write_synthetic_bag(path, duration_s=20.0, residual_rad_s=0.01, ledger_residual_j=123.0)
    return path, expected


@pytest.fixture
def make_bag(tmp_path):
    """Factory: write a synthetic bag with the given options, return (path, Expected)."""
    counter = iter(range(1000))

    def make(**kwargs):
        path = tmp_path / f"bag{next(counter)}"
        return path, write_synthetic_bag(path, **kwargs)

    return make

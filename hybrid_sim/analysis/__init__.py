"""The figures of a recorded run from any rosbag2 MCAP bag with the simulator's topics, without
rclpy (docs/analysis.md)."""

from __future__ import annotations

from pathlib import Path

from .errors import AnalysisError, reraise_corrupt
from .metrics import (
    GASOLINE_DENSITY_KG_L,
    AnalysisResult,
    compute,
    format_summary,
)
from .series import RunData, Series, load_run

__all__ = [
    "AnalysisError",
    "AnalysisResult",
    "GASOLINE_DENSITY_KG_L",
    "RunData",
    "Series",
    "format_summary",
    "analyze_bag",
    "compute",
    "load_run",
]


@reraise_corrupt
def analyze_bag(path: Path | str, allow_truncated: bool = False) -> AnalysisResult:
    """The figures of the bag at ``path`` (a rosbag2 folder or a bare .mcap). Raises AnalysisError.

    ``allow_truncated``: analyse a file without a summary (recorder killed) up to its last complete
    chunk instead of refusing it (``AnalysisResult.truncated`` is then true)."""
    return compute(load_run(path, allow_truncated=allow_truncated))

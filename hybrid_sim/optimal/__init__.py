"""The fuel floor of a drive cycle: deterministic dynamic programming on the quasi-static plant
(``hybrid-sim optimal``), and the optimal trajectory it writes (see docs/control.md)."""

from __future__ import annotations

from hybrid_sim.optimal.dp import DpGrid, solve
from hybrid_sim.optimal.trajectory import Trajectory, TrajectoryError

__all__ = ["DpGrid", "Trajectory", "TrajectoryError", "solve"]

"""The optimal trajectory file written by ``hybrid-sim optimal --out FILE`` and read by the ``dp``
strategy and ``analyze --optimal``: one JSON object ``{"summary": {...}, "columns": {...}}`` with
equal-length columns ``t_s``, ``speed_mps``, ``soc`` (at each sample) and ``engine_on``,
``engine_speed_rad_s``, ``engine_torque_nm``, ``bus_power_w``, ``fuel_g`` (over the step that
starts at the sample; the last row holds zeros)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hybrid_sim.analysis.metrics import jsonable

MAX_TRAJECTORY_BYTES = 64 * 1024 * 1024
COLUMNS: tuple[str, ...] = ("t_s", "speed_mps", "soc", "engine_on", "engine_speed_rad_s", "engine_torque_nm", "bus_power_w", "fuel_g")


class TrajectoryError(ValueError):
    """An optimal trajectory file could not be read; the message names the problem."""


@dataclass(frozen=True, eq=False)
class Trajectory:
    """An optimal trajectory: columns as float arrays, and the DP's summary."""

    summary: dict[str, Any]
    columns: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def write(self, path: str | Path) -> None:
        obj = {"summary": jsonable(self.summary), "columns": {k: [float(x) for x in v] for k, v in self.columns.items()}}
        Path(path).write_text(json.dumps(obj, sort_keys=True) + "\n", encoding="utf-8")

    @classmethod
    def read(cls, path: str | Path) -> Trajectory:
        p = Path(path)
        try:
            size = p.stat().st_size
            if not p.is_file():
                raise TrajectoryError(f"optimal trajectory {str(p)!r} is not a regular file")
            if size > MAX_TRAJECTORY_BYTES:
                raise TrajectoryError(f"optimal trajectory {str(p)!r} is {size} bytes (limit {MAX_TRAJECTORY_BYTES})")
            obj = json.loads(p.read_text(encoding="utf-8"))
        except OSError as exc:
            raise TrajectoryError(f"cannot read optimal trajectory {str(p)!r}: {exc.strerror or exc}") from None
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise TrajectoryError(f"optimal trajectory {str(p)!r} is not JSON: {exc}") from None
        if not isinstance(obj, dict) or not isinstance(obj.get("columns"), dict) or not isinstance(obj.get("summary"), dict):
            raise TrajectoryError(f"optimal trajectory {str(p)!r} lacks its 'summary' and 'columns' objects")
        cols: dict[str, np.ndarray] = {}
        for name in COLUMNS:
            raw = obj["columns"].get(name)
            try:
                cols[name] = np.asarray(raw, dtype=float)
            except (TypeError, ValueError):
                raise TrajectoryError(f"optimal trajectory {str(p)!r}: column {name!r} is not a list of numbers") from None
            if cols[name].ndim != 1 or not np.all(np.isfinite(cols[name])):
                raise TrajectoryError(f"optimal trajectory {str(p)!r}: column {name!r} is missing or not finite")
        n = {len(v) for v in cols.values()}
        if len(n) != 1 or n.pop() < 2:
            raise TrajectoryError(f"optimal trajectory {str(p)!r}: columns of unequal length or fewer than 2 rows")
        if np.any(np.diff(cols["t_s"]) <= 0.0):
            raise TrajectoryError(f"optimal trajectory {str(p)!r}: t_s is not strictly increasing")
        return cls(obj["summary"], cols)

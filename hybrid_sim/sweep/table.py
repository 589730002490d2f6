"""A sweep's output folder: one JSON row per finished point (resume), and the table of every point
in spec order as Parquet and CSV (docs/sweep.md, "The output folder")."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from hybrid_sim.sweep.point import ROW_KEYS, TIMING_KEYS

PARQUET_NAME = "results.parquet"
CSV_NAME = "results.csv"
POINTS_DIR = "points"


def load_points(out: Path) -> dict[str, dict[str, Any]]:
    """Every readable row stored under ``out/points`` by point id (a file cut short by a crash is
    ignored: re-run); the folder is created."""
    folder = Path(out) / POINTS_DIR
    folder.mkdir(parents=True, exist_ok=True)
    rows: dict[str, dict[str, Any]] = {}
    for path in sorted(folder.glob("*.json")):
        try:
            row = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(row, dict) and row.get("point_id") == path.stem:
            rows[path.stem] = row
    return rows


def save_point(out: Path, row: dict[str, Any]) -> None:
    """Store one row under ``out/points`` atomically (write, then rename)."""
    path = Path(out) / POINTS_DIR / f"{row['point_id']}.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(row, sort_keys=True), encoding="utf-8")
    os.replace(tmp, path)


def _arrow_column(values: list[Any]):
    """A pyarrow array of the values: its natural type, NaN/inf as null for floats; values of
    mixed types (e.g. a table parameter next to a number) as their JSON text."""
    import pyarrow as pa

    cleaned = [None if isinstance(v, float) and not math.isfinite(v) else v for v in values]
    try:
        return pa.array(cleaned)
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return pa.array([None if v is None else json.dumps(v, sort_keys=True) for v in cleaned], pa.string())


def write_table(rows: list[dict[str, Any]], input_keys: tuple[str, ...], out: Path) -> tuple[Path, Path]:
    """Write the table as OUT/results.parquet and OUT/results.csv; returns both paths."""
    import pyarrow as pa
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    skip = {*ROW_KEYS, *input_keys, *TIMING_KEYS}
    figures = sorted({k for r in rows for k in r if k not in skip})
    table = pa.table({c: _arrow_column([r.get(c) for r in rows]) for c in (*ROW_KEYS, *input_keys, *figures, *TIMING_KEYS)})
    parquet, csv = Path(out) / PARQUET_NAME, Path(out) / CSV_NAME
    for path, write in ((parquet, lambda p: pq.write_table(table, p)), (csv, lambda p: pcsv.write_csv(table, p))):
        tmp = path.with_name(path.name + ".tmp")
        write(str(tmp))
        os.replace(tmp, path)
    return parquet, csv


#!/usr/bin/env python3
"""Micro-experiment: where a sweep's wall time goes (``run_sweep``, embedded LocalCluster, 100
points: 4 masses x 5 whole cycles x 5 SOC0 at 10 ms, prius_gen4) with WORKERS workers: the time
to the first point's start (the cluster's start-up and the first task's dispatch), each worker's
points (their wall time, the gaps between them), and the tail after the last point (the table,
the plot, the cluster's close), from the rows' timeline columns (``started_unix_s``, ``wall_s``,
``worker``). Runs under ``python -m hybrid_sim.isolation`` (loopback only).

    python -m hybrid_sim.isolation python benchmarks/experiments/sweep_gaps.py 1
    python -m hybrid_sim.isolation python benchmarks/experiments/sweep_gaps.py 2
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    from hybrid_sim.sweep import parse_spec, run_sweep

    workers = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    spec = parse_spec({"base": {"vehicle": "prius_gen4", "dt": 0.01},
                       "grid": {"vehicle.mass_kg": [1300, 1400, 1500, 1600],
                                "cycle": ["udds", "hwfet", "nedc", "wltc", "accel_0_100"],
                                "soc0": [0.5, 0.55, 0.6, 0.65, 0.7]}})
    t0 = time.time()
    rows = run_sweep(spec, Path(tempfile.mkdtemp(prefix="sweep_gaps_")) / "out", workers=workers, progress=False).rows
    t_end = time.time()
    for r in rows:
        r["ended"] = r["started_unix_s"] + r["wall_s"]
    first, last = min(r["started_unix_s"] for r in rows), max(r["ended"] for r in rows)
    print(f"{workers} worker(s): sweep {t_end - t0:.2f} s; the first point starts at +{first - t0:.2f} s, the "
          f"last ends at +{last - t0:.2f} s; after it {t_end - last:.2f} s")
    per_worker: dict[str, list[dict]] = {}
    for r in rows:
        per_worker.setdefault(r["worker"], []).append(r)
    for worker, own in per_worker.items():
        own.sort(key=lambda r: r["started_unix_s"])
        gaps = sum(b["started_unix_s"] - a["ended"] for a, b in zip(own, own[1:]))
        print(f"  worker {worker}: {len(own)} points, the first starts at +{own[0]['started_unix_s'] - t0:.2f} s "
              f"({own[0]['wall_s']:.2f} s), the last ends at +{own[-1]['ended'] - t0:.2f} s; points' wall "
              f"{sum(r['wall_s'] for r in own):.2f} s, gaps between them {gaps:.2f} s")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Micro-experiment: a sweep's fixed cost, step by step. Four short points (``accel_0_100`` at
10 ms, four masses) through the steps of ``run_sweep`` with a timestamp after each: this process's
imports, the embedded cluster up (``runner._client``), the first and the last result, the table,
the plot, the cluster closed. Runs under ``python -m hybrid_sim.isolation`` (loopback only).

    python -m hybrid_sim.isolation python benchmarks/experiments/sweep_fixed.py WORKERS
"""

from __future__ import annotations

import time

T0 = time.time()

import sys  # noqa: E402
import tempfile  # noqa: E402
import threading  # noqa: E402
from pathlib import Path  # noqa: E402


def main() -> None:
    from distributed import as_completed

    from hybrid_sim.sweep import parse_spec, runner
    from hybrid_sim.sweep.plot import plot_sweep
    from hybrid_sim.sweep.table import write_table

    workers = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    spec = parse_spec({"base": {"vehicle": "prius_gen4", "dt": 0.01, "cycle": "accel_0_100"},
                       "grid": {"vehicle.mass_kg": [1300, 1400, 1500, 1600]}})
    out = Path(tempfile.mkdtemp(prefix="sweep_fixed_"))
    stamps = {"imports": time.time()}
    client, cluster, _ = runner._client(None, workers, runner._start_fork_server())
    stamps["cluster up"] = time.time()
    futures = [client.submit(runner.run_point, p.index, p.point_id, p.inputs, None, pure=False) for p in spec.points]
    rows = []
    for future in as_completed(futures):
        rows.append(future.result())
        stamps.setdefault("first result", time.time())
    stamps["last result"] = time.time()
    closing = threading.Thread(target=runner._close, args=(client, cluster))
    closing.start()
    write_table(rows, spec.input_keys, out)
    stamps["table"] = time.time()
    chosen = runner.default_plot(spec)
    plot_sweep(rows, chosen.figure, chosen.x, out / "plot.png", by=chosen.by, swept=spec.swept)
    stamps["plot"] = time.time()
    closing.join()
    stamps["closed"] = time.time()
    steps, previous = [], T0
    for name, stamp in stamps.items():
        steps.append(f"{name} +{stamp - previous:.2f}")
        previous = stamp
    print(f"{workers} worker(s): {previous - T0:.2f} s: " + ", ".join(steps)
          + f"; the points' wall {min(r['wall_s'] for r in rows):.2f}-{max(r['wall_s'] for r in rows):.2f} s")


if __name__ == "__main__":
    main()

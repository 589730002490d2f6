#!/usr/bin/env python3
"""Batch throughput: N independent headless runs (a parameter sweep of the vehicle mass) on 1 and
2 worker processes (multiprocessing): simulated seconds per wall second, and the scaling 1 -> 2.

    python benchmarks/bench_batch.py            # 4 runs of the first 300 s of UDDS (~2 min)
    python benchmarks/bench_batch.py --quick    # 2 runs of the first 100 s
    python benchmarks/bench_batch.py --runs 8 --window-s 1369   # a real sweep (whole UDDS)

Each run is ``hybrid_sim.sim.headless.run_headless`` (1 kHz physics, controller 100 Hz, no ROS). The
ideal scaling on this 2-core machine is 2.0; it is shared, so the load average is printed.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import load_now, machine  # noqa: E402


def _one(task: tuple[str, float, float]) -> tuple[float, float, float, int, float]:
    """One headless run: (simulated s, wall s, fuel g, worker pid, CPU s of the run)."""
    warnings.filterwarnings("ignore", message=".*profile-shifted.*")
    from hybrid_sim.cycles import load_cycle
    from hybrid_sim.sim.headless import run_headless
    from hybrid_sim.model import load_params

    vehicle, mass_kg, window_s = task
    p = load_params(vehicle, overrides={"vehicle.mass_kg": mass_kg})
    c = load_cycle("udds")
    if window_s < c.duration_s:
        c = c.window(0.0, window_s)
    t0 = time.perf_counter()
    c0 = time.process_time()
    r = run_headless(p, c)
    return (r.summary["duration_s"], time.perf_counter() - t0, r.summary["fuel_g"], os.getpid(),
            time.process_time() - c0)


def run_batch(tasks, workers: int) -> tuple[float, float, list]:
    ctx = mp.get_context("fork")
    t0 = time.perf_counter()
    with ctx.Pool(workers) as pool:
        results = pool.map(_one, tasks, chunksize=1)
    wall = time.perf_counter() - t0
    return sum(r[0] for r in results), wall, results


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--runs", type=int, default=None)
    ap.add_argument("--window-s", type=float, default=None, help="first N s of UDDS per run (1369 = whole)")
    ap.add_argument("--vehicle", default="prius_gen2")
    ap.add_argument("--workers", default="1,2")
    args = ap.parse_args(argv)
    runs = args.runs or (2 if args.quick else 4)
    window = args.window_s or (100.0 if args.quick else 300.0)
    masses = [1300.0 + 100.0 * k for k in range(runs)]
    tasks = [(args.vehicle, m, window) for m in masses]
    print(f"# bench_batch: {runs} headless runs (mass sweep {masses[0]:.0f}..{masses[-1]:.0f} kg), "
          f"first {window:g} s of UDDS each")
    print(f"# machine: {machine()}")
    base = None
    for w in (int(x) for x in args.workers.split(",")):
        load0 = load_now()
        sim, wall, res = run_batch(tasks, w)
        thr = sim / wall
        base = base or thr
        per_run = sorted(r[1] for r in res)
        cpu_share = sum(r[4] for r in res) / sum(r[1] for r in res)
        print(f"workers {w}: {sim:.0f} s simulated in {wall:.1f} s wall = {thr:.1f} sim s / wall s "
              f"(scaling {thr / base:.2f}x vs 1 worker; per-run wall {per_run[0]:.1f}..{per_run[-1]:.1f} s; "
              f"CPU/wall of the runs {cpu_share:.2f} (1.00 = each worker had a core); load avg at start {load0})",
              flush=True)
    fuels = ", ".join(f"{r[2]:.1f}" for r in res)
    print(f"# fuel g per run (mass sweep): {fuels}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

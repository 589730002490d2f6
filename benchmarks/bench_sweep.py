#!/usr/bin/env python3
"""``hybrid-sim sweep`` throughput: a 100-point sweep at a 10 ms step (4 masses x 5 cycles x 5
initial SOCs, prius_gen4) on the embedded Dask LocalCluster with 1 worker and with 2 workers, in the
same run: wall time (cluster start-up included), points per second, the scaling 1 -> 2 workers,
and whether both tables are the same (figures identical whatever the number of workers).

The five cycles are windows of ``--window-s`` seconds (default 200 s) of UDDS (two), HWFET, NEDC
and WLTC written as CSV traces, so that the whole benchmark stays within minutes; ``--window-s 0``
runs the whole cycles (~15 min on 2 free cores). The machine is shared: the load average is printed
before and after each sweep, and "busy" = sum of the points' wall times / (workers x sweep wall)
says how much of each worker's time went to points, and "cores obtained" = sum of the points' CPU
times / sweep wall says how much CPU the sweep got (2.0 of 2 = both cores to itself).

    python benchmarks/bench_sweep.py
    python benchmarks/bench_sweep.py --points 20      # the first 20 points only
    python benchmarks/bench_sweep.py --window-s 0 --repeats 5   # whole cycles, 5 interleaved rounds
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import load_now, machine  # noqa: E402

MASSES = [1300, 1400, 1500, 1600]
SOC0 = [0.5, 0.55, 0.6, 0.65, 0.7]
WINDOWS = [("udds", 0.0), ("udds", 600.0), ("hwfet", 100.0), ("nedc", 800.0), ("wltc", 600.0)]


def write_traces(folder: Path, window_s: float) -> list[str]:
    from hybrid_sim.cycles import load_cycle

    if window_s <= 0:
        return ["udds", "hwfet", "nedc", "wltc", "accel_0_100"]
    paths = []
    for name, start in WINDOWS:
        c = load_cycle(name).window(start, start + window_s)
        path = folder / f"{name}_{start:.0f}_{window_s:.0f}.csv"
        path.write_text("time_s,speed_mps\n" + "".join(f"{float(t)!r},{float(v)!r}\n" for t, v in zip(c.time_s, c.speed_mps)))
        paths.append(str(path))
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--window-s", type=float, default=200.0)
    ap.add_argument("--points", type=int, default=100)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeats", type=int, default=1,
                    help="run the worker counts this many times, interleaved: the scaling of each round and their median")
    args = ap.parse_args(argv)

    import pyarrow.parquet as pq

    from hybrid_sim.sweep import parse_spec, run_sweep
    from hybrid_sim.sweep.point import TIMING_KEYS
    from hybrid_sim.sweep.table import PARQUET_NAME

    print("# bench_sweep: hybrid-sim sweep on the embedded Dask LocalCluster")
    print(f"# machine: {machine()}")
    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    cycles = write_traces(tmp, args.window_s)
    spec = parse_spec({"base": {"vehicle": "prius_gen4", "dt": args.dt},
                       "grid": {"vehicle.mass_kg": MASSES, "cycle": cycles, "soc0": SOC0}})
    points = spec.points[: args.points]
    spec = type(spec)(points, spec.swept, None, False, spec.input_keys)
    what = f"{args.window_s:g} s windows" if args.window_s > 0 else "whole cycles"
    print(f"# {len(points)} points: {len(MASSES)} masses x {len(cycles)} cycles ({what}) x {len(SOC0)} SOC0, dt {args.dt} s")
    walls: dict[int, float] = {}
    scalings: list[float] = []
    tables = {}
    for n, round_ in [(n, r) for r in range(args.repeats) for n in args.workers]:
        out = tmp / f"w{n}_{round_}"
        load0 = load_now()
        t0 = time.perf_counter()
        outcome = run_sweep(spec, out, workers=n, progress=False)
        wall = time.perf_counter() - t0
        walls[n] = wall
        rows = pq.read_table(out / PARQUET_NAME).to_pylist()  # the table as its reader loads it
        tables[n] = [{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in rows]
        busy = sum(r["wall_s"] for r in rows) / (n * wall)
        cores = sum(r["cpu_s"] for r in rows) / wall
        cpu_per_point = sum(r["cpu_s"] for r in rows) / len(rows)
        sim_s = sum(r["duration_s"] or 0.0 for r in rows)
        print(f"{n} worker(s): {wall:7.1f} s wall, {len(rows) / wall:6.3f} points/s, {sim_s / wall:7.0f} sim s per wall s, "
              f"errors {outcome.errors}, busy {busy:.2f}, CPU {cpu_per_point:.2f} s per point, cores obtained "
              f"{cores:.2f} of {n}; load {load0} -> {load_now()}")
        if n == args.workers[-1] and 1 in walls and 2 in walls:  # a round done
            scalings.append(walls[1] / walls[2])
            print(f"SCALING 1 -> 2 workers: {scalings[-1]:.2f}x (target >= 1.8 where two cores are free)")
    if len(scalings) > 1:
        print(f"SCALING median of {len(scalings)} rounds: {statistics.median(scalings):.2f}x "
              f"(min {min(scalings):.2f}, max {max(scalings):.2f})")
    same = all(t == tables[args.workers[0]] for t in tables.values())
    print(f"tables identical across worker counts (timing columns aside): {same}")
    print(f"# output in {tmp}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())

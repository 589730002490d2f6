#!/usr/bin/env python3
"""``hybrid-sim sweep`` throughput: a 100-point sweep at a 10 ms step (4 masses x 5 cycles x 5
initial SOCs, prius_gen4) on the embedded Dask LocalCluster with 1 worker and with 2 workers: wall
time, points per second, the scaling 1 -> 2 workers, and whether the tables are the same (figures
identical whatever the number of workers).

Each sweep is its own ``hybrid-sim sweep SPEC --out DIR --workers N --quiet`` process, timed from
outside as a user waits for it: Python's start, the imports, the cluster's start-up, the table, the
plot and the cluster's close included, and nothing left warm by an earlier sweep (the embedded
cluster's fork server lives as long as its process). The wait ends when the process exits, as at a
shell's prompt (its standard error goes to a file: a pipe would also wait for the fork server,
which holds the pipe while it shuts down after its parent).

The five cycles are windows of ``--window-s`` seconds (default 200 s) of UDDS (two), HWFET, NEDC
and WLTC written as CSV traces, so that the whole benchmark stays within minutes; ``--window-s 0``
runs the whole cycles (UDDS, HWFET, NEDC, WLTC, accel_0_100). The machine is shared: the load
average is printed before and after each sweep, and "busy" = sum of the points' wall times /
(workers x sweep wall) says how much of each worker's time went to points, and "cores obtained" =
sum of the points' CPU times / sweep wall says how much CPU the points got (2.0 of 2 = both cores).

``--repeats R`` runs R rounds, the worker counts interleaved (the host's speed drifts between two
sweeps run one after the other), and prints each round's scaling and their median. "At equal CPU per
point" divides each sweep's wall time by its CPU per point first: the scaling had the host run at one
speed through both sweeps of a round. It also hides any slowdown of a point's own CPU with two
workers busy (shared caches, say), so the wall-time figure is the one the target counts. ``--compare DIR``
runs every sweep of a round also with another checkout first on ``PYTHONPATH`` (e.g. ``git worktree
add /tmp/base main``), the two checkouts' order alternating from round to round. Run under
``python -m hybrid_sim.isolation`` (the clusters listen on loopback).

    python -m hybrid_sim.isolation python benchmarks/bench_sweep.py
    python -m hybrid_sim.isolation python benchmarks/bench_sweep.py --points 20      # the first 20 points only
    python -m hybrid_sim.isolation python benchmarks/bench_sweep.py --window-s 0 --repeats 5 [--compare DIR]
    python -m hybrid_sim.isolation python benchmarks/bench_sweep.py --window-s 0 --strategy ecms   # ~4x the CPU a point
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CLI, REPO, first_on_path, load_now, machine  # noqa: E402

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


def sweep(spec: Path, out: Path, workers: int, tree: str) -> float:
    """Run one sweep process with ``tree`` first on PYTHONPATH; its wall time, s."""
    errors = out.with_name(out.name + ".stderr")
    with errors.open("w") as stderr:  # a file, not a pipe: the wait ends when the process does, as a shell's
        t0 = time.perf_counter()
        done = subprocess.run([*CLI, "sweep", str(spec), "--out", str(out), "--workers", str(workers), "--quiet"],
                              env=first_on_path(tree), cwd=tree, stdout=subprocess.DEVNULL, stderr=stderr)
        wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"bench_sweep: the sweep in {tree} failed ({done.returncode}): {errors.read_text().strip()[-500:]}")
    return wall


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--window-s", type=float, default=200.0)
    ap.add_argument("--points", type=int, default=100)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--strategy", help="every point's energy-management strategy (default: the controller's, rule)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeats", type=int, default=1,
                    help="run the worker counts this many times, interleaved: the scaling of each round and their median")
    ap.add_argument("--compare", metavar="DIR", help="another checkout, run beside this one in every round")
    args = ap.parse_args(argv)

    import pyarrow.parquet as pq

    from hybrid_sim.sweep import parse_spec
    from hybrid_sim.sweep.point import TIMING_KEYS
    from hybrid_sim.sweep.table import PARQUET_NAME

    print("# bench_sweep: hybrid-sim sweep processes on the embedded Dask LocalCluster")
    print(f"# machine: {machine()}")
    tmp = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    cycles = write_traces(tmp, args.window_s)
    grid = {"vehicle.mass_kg": MASSES, "cycle": cycles, "soc0": SOC0}
    base = {"vehicle": "prius_gen4", "dt": args.dt, **({"strategy": args.strategy} if args.strategy else {})}
    text = {"base": base, "grid": grid}
    points = parse_spec(text).points[: args.points]
    if len(points) < len(MASSES) * len(cycles) * len(SOC0):  # a part of the grid: its points one by one
        text = {"points": [p.inputs for p in points], "plot": {"figure": "fuel_l_per_100km", "x": "vehicle.mass_kg", "by": "cycle"}}
    spec = tmp / "spec.yaml"
    spec.write_text(json.dumps(text))  # JSON is YAML
    what = f"{args.window_s:g} s windows" if args.window_s > 0 else "whole cycles"
    print(f"# {len(points)} points: {len(MASSES)} masses x {len(cycles)} cycles ({what}) x {len(SOC0)} SOC0, dt {args.dt} s, "
          f"strategy {args.strategy or 'the default (rule)'}")
    trees = [("", str(REPO))] + ([(" [--compare]", str(Path(args.compare).resolve()))] if args.compare else [])
    for label, tree in trees:
        print(f"# checkout{label}: {tree}")
    scalings: dict[str, list[float]] = {label: [] for label, _ in trees}
    at_equal_cpu: dict[str, list[float]] = {label: [] for label, _ in trees}
    tables: list[list[dict]] = []
    for round_ in range(args.repeats):
        for label, tree in trees if round_ % 2 == 0 else trees[::-1]:
            walls: dict[int, float] = {}
            cpus: dict[int, float] = {}
            for n in args.workers:
                out = tmp / f"w{n}_{round_}{'_compare' if label else ''}"
                load0 = load_now()
                wall = sweep(spec, out, n, tree)
                walls[n] = wall
                rows = pq.read_table(out / PARQUET_NAME).to_pylist()  # the table as its reader loads it
                tables.append([{k: v for k, v in r.items() if k not in TIMING_KEYS} for r in rows])
                errors = sum(r["status"] != "ok" for r in rows)
                busy = sum(r["wall_s"] for r in rows) / (n * wall)
                cores = sum(r["cpu_s"] for r in rows) / wall
                cpu_per_point = sum(r["cpu_s"] for r in rows) / len(rows)
                cpus[n] = cpu_per_point
                sim_s = sum(r["duration_s"] or 0.0 for r in rows)
                print(f"{n} worker(s){label}: {wall:7.1f} s wall, {len(rows) / wall:6.3f} points/s, {sim_s / wall:7.0f} sim s "
                      f"per wall s, errors {errors}, busy {busy:.2f}, CPU {cpu_per_point:.2f} s per point, cores obtained "
                      f"{cores:.2f} of {n}; load {load0} -> {load_now()}", flush=True)
            if 1 in walls and 2 in walls:
                scalings[label].append(walls[1] / walls[2])
                at_equal_cpu[label].append(walls[1] / cpus[1] / (walls[2] / cpus[2]))
                print(f"SCALING{label} 1 -> 2 workers: {scalings[label][-1]:.2f}x (target >= 1.8 where two cores are "
                      f"free); at equal CPU per point {at_equal_cpu[label][-1]:.2f}x")
    for label, values in scalings.items():
        if len(values) > 1:
            print(f"SCALING{label} median of {len(values)} rounds: {statistics.median(values):.2f}x "
                  f"(min {min(values):.2f}, max {max(values):.2f}); at equal CPU per point "
                  f"{statistics.median(at_equal_cpu[label]):.2f}x (min {min(at_equal_cpu[label]):.2f}, "
                  f"max {max(at_equal_cpu[label]):.2f})")
    same = all(t == tables[0] for t in tables)
    print(f"tables identical across worker counts{' and checkouts' if args.compare else ''} (timing columns aside): {same}")
    print(f"# output in {tmp}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark (not a test): analyse a 1-hour, 100 Hz bag (360k JointState and as many battery,
odometry, fuel, diagnostics, torque_cmd, clock, target_speed and demand messages, zstd chunks),
written with rosbags' writer by the analysis tests' synthetic-bag factory. Target: <= 10 s.

    python benchmarks/analysis_1h.py [--bag /tmp/hybrid_sim_bench_1h] [--duration 3600]

The bag is generated once (about a minute) and reused.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "analysis"))
sys.path.insert(0, str(REPO))  # run from a checkout without installing


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bag", default="/tmp/hybrid_sim_bench_1h")
    ap.add_argument("--duration", type=float, default=3600.0)
    args = ap.parse_args()
    bag = Path(args.bag)
    if not (bag / "metadata.yaml").is_file():
        from synthetic_bag import write_synthetic_bag

        t = time.perf_counter()
        write_synthetic_bag(bag, duration_s=args.duration, residual_rad_s=0.01)
        print(f"generated {bag} in {time.perf_counter() - t:.1f} s")
    t = time.perf_counter()
    from hybrid_sim.analysis import analyze_bag

    res = analyze_bag(bag)
    dt = time.perf_counter() - t
    n = res.message_counts.get("/powertrain/joint_states", 0)
    size = sum(f.stat().st_size for f in bag.glob("*.mcap")) / 1e6
    print(f"analysed {bag} ({size:.0f} MB, {n} JointState, {sum(res.message_counts.values())} messages) "
          f"in {dt:.2f} s (import included)")
    print(f"duration {res.duration_s:.1f} s, distance {res.distance_m:.1f} m, fuel {res.fuel_g:.1f} g")
    return 0 if dt <= 10.0 else 1


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Micro-experiment: the platform's own wake-up latency, without ROS or the model. A plain Python
loop sleeps to a 10 ms (or --period-ms) deadline schedule and records how late each wake-up is,
with ordinary scheduling and with SCHED_FIFO (hybrid_sim.nodes.realtime; needs the privilege).
If this loop misses its deadlines by milliseconds, no realtime loop on the machine can meet the
issue's p99 ≤ 100 µs (bench_realtime.py measures the node itself).

    python benchmarks/experiments/platform_latency.py [--periods 1000] [--period-ms 10]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import machine, percentile  # noqa: E402


def run_loop(periods: int, period_s: float) -> list[float]:
    """Lateness of each wake-up against the ideal schedule, µs."""
    late = []
    start = time.monotonic()
    for k in range(1, periods + 1):
        deadline = start + k * period_s
        while (now := time.monotonic()) < deadline:
            time.sleep(deadline - now)
        late.append((time.monotonic() - deadline) * 1e6)
    return late


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--periods", type=int, default=1000)
    ap.add_argument("--period-ms", type=float, default=10.0)
    ap.add_argument("--child", choices=("ordinary", "fifo"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        if args.child == "fifo":
            from hybrid_sim.nodes.realtime import RealtimeSettings, RealtimeSetupError, apply_realtime

            try:
                apply_realtime(RealtimeSettings(priority=80))
            except RealtimeSetupError as exc:
                print(json.dumps({"error": str(exc)}))
                return 0
        print(json.dumps({"late": run_loop(args.periods, args.period_ms * 1e-3)}))
        return 0
    print(f"# platform_latency: plain Python sleep loop, {args.periods} periods of {args.period_ms:g} ms")
    print(f"# machine: {machine()}")
    for mode in ("ordinary", "fifo"):
        out = subprocess.run([sys.executable, __file__, "--child", mode, "--periods", str(args.periods),
                              "--period-ms", str(args.period_ms)], capture_output=True, text=True, timeout=3600)
        result = json.loads(out.stdout.strip().splitlines()[-1])
        if "error" in result:
            print(f"{mode:<9} not measured: {result['error']}")
            continue
        late = result["late"]
        print(f"{mode:<9} wake-up lateness: p50 {percentile(late, 50):7.0f} us  p99 {percentile(late, 99):7.0f} us  "
              f"max {max(late):7.0f} us  periods > 1 ms late: {sum(x > 1000 for x in late)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

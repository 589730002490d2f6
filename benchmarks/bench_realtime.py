#!/usr/bin/env python3
"""The powertrain node in realtime mode (1 kHz physics) with the controller and the recorder running,
for 60 s: distribution of the period error of its loop. Target (issue 7): p99 <= 100 us, no period
> 2 ms.

    python benchmarks/bench_realtime.py                       # 1 kHz loop (publish_rate_hz 1000), 60 s
    python benchmarks/bench_realtime.py --publish-rate-hz 100 # the default deployment: 10 ms periods
    python benchmarks/bench_realtime.py --quick               # 10 s

The powertrain node (``hybrid_sim.nodes.powertrain_node.PowertrainNode``, unmodified) runs in this
process with its own ``run_realtime`` loop and EventsExecutor; the benchmark only wraps its
``advance_and_publish`` to take ``time.monotonic()`` at the start of every period (the node's own
loop statistics count overruns only). The controller and the recorder run as separate processes as
in the launch file. Period error = actual period - nominal period. Runs under
``python -m hybrid_sim.isolation``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import child_env, ensure_isolated, machine, percentile, stop_process  # noqa: E402


class _Done(Exception):
    pass


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="10 s instead of 60 s")
    ap.add_argument("--duration-s", type=float, default=None)
    ap.add_argument("--publish-rate-hz", type=int, default=1000, help="loop rate (the node's publish_rate_hz)")
    ap.add_argument("--vehicle", default="prius_gen2")
    ap.add_argument("--no-recorder", action="store_true")
    ap.add_argument("--no-controller", action="store_true")
    ap.add_argument("--realtime-priority", type=int, default=0,
                    help="SCHED_FIFO priority 1-99 for the loop thread (hybrid_sim.nodes.realtime; 0 = ordinary)")
    ap.add_argument("--cpu", type=int, default=-1, help="CPU the loop thread is pinned to, as the node's realtime_cpu (default -1: unchanged)")
    ap.add_argument("--lock-memory", action="store_true", help="mlockall before the loop")
    ap.add_argument("--gc-freeze", action="store_true", help="gc.freeze() before the loop (start-up objects leave the collector)")
    args = ap.parse_args(argv)
    ensure_isolated()
    duration = args.duration_s or (10.0 if args.quick else 60.0)

    import rclpy
    from rclpy.parameter import Parameter

    from hybrid_sim.nodes import powertrain_node as ptn

    print(f"# bench_realtime: powertrain realtime, rate_hz 1000, publish_rate_hz {args.publish_rate_hz}, "
          f"{duration:g} s, controller {'off' if args.no_controller else 'on'}, recorder {'off' if args.no_recorder else 'on'}")
    print(f"# machine: {machine()}")
    env = child_env()
    tmp = Path(tempfile.mkdtemp(prefix="bench_realtime_"))
    procs = []
    if not args.no_recorder:
        procs.append(subprocess.Popen([sys.executable, "-m", "hybrid_sim.nodes.recorder_node", "--ros-args",
                                       "-p", f"bag_dir:={tmp}", "-p", "name:=rt"],
                                      env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    if not args.no_controller:
        procs.append(subprocess.Popen([sys.executable, "-m", "hybrid_sim.nodes.controller_node", "--ros-args",
                                       "-p", f"vehicle:={args.vehicle}", "-p", "cycle:=udds", "-p", "progress_period_s:=0.0",
                                       "-p", "control_rate_hz:=100.0"],
                                      env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    rclpy.init()
    node = ex = None
    starts: list[float] = []
    n_periods = int(duration * args.publish_rate_hz)
    try:
        node = ptn.PowertrainNode(parameter_overrides=[
            Parameter("mode", value="realtime"), Parameter("vehicle", value=args.vehicle),
            Parameter("rate_hz", value=1000), Parameter("publish_rate_hz", value=args.publish_rate_hz),
            Parameter("cmd_timeout_s", value=0.0)])
        # wait until the other processes are on the graph (their start-up would disturb the loop)
        from hybrid_sim.interface import topics

        want = (0 if args.no_controller else 1) + (0 if args.no_recorder else 1)
        deadline = time.monotonic() + 60.0
        while node.count_subscribers(topics.JOINT_STATES) < want and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(2.0)
        inner = node.advance_and_publish

        def timed():
            starts.append(time.monotonic())
            if len(starts) > n_periods:
                raise _Done
            inner()

        node.advance_and_publish = timed
        from hybrid_sim.nodes.lifecycle import make_executor
        ex = make_executor()
        ex.add_node(node)
        from hybrid_sim.nodes.realtime import RealtimeSettings, apply_realtime, cpu_set

        applied = apply_realtime(RealtimeSettings(priority=args.realtime_priority, cpus=cpu_set(args.cpu),
                                                  lock_memory=args.lock_memory))
        if args.gc_freeze:
            import gc

            gc.collect()
            gc.freeze()
            applied.append(f"gc.freeze() ({gc.get_freeze_count()} objects)")
        print(f"# loop thread: {', '.join(applied) or 'ordinary scheduling'}", flush=True)
        cpu0 = time.process_time()
        try:
            node.run_realtime(ex)
        except _Done:
            pass
        cpu = time.process_time() - cpu0
        overruns = node.loop.overruns
    finally:
        if ex is not None:
            ex.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for p in procs:
            stop_process(p)
    import shutil

    shutil.rmtree(tmp, ignore_errors=True)
    nominal = 1.0 / args.publish_rate_hz
    periods = [b - a for a, b in zip(starts, starts[1:])]
    err = [abs(p - nominal) * 1e6 for p in periods]
    late = [(s - (starts[0] + k * nominal)) * 1e6 for k, s in enumerate(starts)]
    wall = starts[-1] - starts[0]
    print(f"{len(periods)} periods of {nominal * 1e3:g} ms in {wall:.2f} s wall ({len(periods) * nominal / wall:.3f}x real time); "
          f"powertrain process CPU {cpu / wall * 100:.0f} % of one core; node overruns {overruns}")
    print(f"PERIOD ERROR |actual - nominal|: p50 {percentile(err, 50):.0f} us, p90 {percentile(err, 90):.0f} us, "
          f"p99 {percentile(err, 99):.0f} us, max {max(err):.0f} us (target p99 <= 100 us)")
    print(f"PERIOD: max {max(periods) * 1e3:.2f} ms, periods longer than nominal + 1 ms (> 2 ms at 1 kHz): "
          f"{sum(p > nominal + 1e-3 for p in periods)} (target 0); "
          f"start lateness vs the ideal schedule: p50 {percentile(late, 50):.0f} us, p99 {percentile(late, 99):.0f} us, "
          f"max {max(late):.0f} us")
    worst = sorted(range(len(periods)), key=lambda k: -abs(periods[k] - nominal))[:8]
    print("worst periods (index: ms): " + ", ".join(f"{k}: {periods[k] * 1e3:.2f}" for k in sorted(worst)))
    return 0


if __name__ == "__main__":
    sys.exit(main())

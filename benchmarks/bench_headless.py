#!/usr/bin/env python3
"""A whole UDDS headless (``hybrid_sim.sim.headless.run_headless``: 1 kHz physics, full controller at
100 Hz, no ROS) against FASTSim 3.1.0 ``SimDrive(veh, cyc).walk()`` on its
``2016_TOYOTA_Prius_Two.yaml`` and bundled ``udds.csv`` (1 s steps), timed in the same script.

    python benchmarks/bench_headless.py              # one full UDDS (~50 s) + FASTSim x7
    python benchmarks/bench_headless.py --quick      # first 200 s of UDDS, extrapolated
    python benchmarks/bench_headless.py --no-breakdown

FASTSim is an optional benchmark dependency (benchmarks/requirements.txt); without it the script
prints our figure and says the reference is missing. The breakdown run times each stage of the
headless loop (model ``advance``, controller ``command``, message dicts + observation, the rest)
with perf_counter wrappers on a window of the cycle, to say what bounds the ratio.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, median  # noqa: E402

warnings.filterwarnings("ignore", message=".*profile-shifted.*")
warnings.filterwarnings("ignore", message=".*walk is deprecated.*")  # the issue names walk()


def fastsim_walk(repeats: int) -> tuple[list[float], dict] | None:
    """Wall times (s) of SimDrive(veh, cyc).walk(), construction excluded; None without fastsim."""
    try:
        import fastsim as fsim
    except ImportError:
        return None
    veh = fsim.Vehicle.from_resource("2016_TOYOTA_Prius_Two.yaml")
    cyc = fsim.Cycle.from_resource("udds.csv")
    times, build = [], []
    sd = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        sd = fsim.SimDrive(veh, cyc)
        t1 = time.perf_counter()
        sd.walk()
        t2 = time.perf_counter()
        build.append(t1 - t0)
        times.append(t2 - t1)
    info = {"version": getattr(fsim, "__version__", "3.1.0"), "build_s_median": median(build)}
    return times, info


def run_ours(vehicle: str, window_s: float | None):
    from hybrid_sim.cycles import load_cycle
    from hybrid_sim.sim.headless import run_headless

    c = load_cycle("udds")
    if window_s is not None:
        c = c.window(0.0, window_s)
    t0 = time.perf_counter()
    r = run_headless(vehicle, c)
    return time.perf_counter() - t0, r


def breakdown(vehicle: str, window_s: float) -> dict[str, float]:
    """Seconds spent in each stage of run_headless over the first ``window_s`` of UDDS."""
    import hybrid_sim.sim.headless as hl
    import hybrid_sim.interface.messages as hm
    from hybrid_sim.control.controller import Controller
    from hybrid_sim.cycles import load_cycle
    from hybrid_sim.model import Powertrain

    acc: dict[str, float] = {"model advance (10 steps)": 0.0, "controller command": 0.0,
                             "state -> message dicts": 0.0, "observation from dicts": 0.0}

    def wrap(fn, key):
        def inner(*a, **kw):
            t0 = time.perf_counter()
            try:
                return fn(*a, **kw)
            finally:
                acc[key] += time.perf_counter() - t0
        return inner

    saved = (Powertrain.advance, Controller.command, hm.joint_state_message, hm.battery_message,
             hl.observation_from_messages)
    Powertrain.advance = wrap(Powertrain.advance, "model advance (10 steps)")
    Controller.command = wrap(Controller.command, "controller command")
    hm.joint_state_message = wrap(hm.joint_state_message, "state -> message dicts")
    hm.battery_message = wrap(hm.battery_message, "state -> message dicts")
    hl.observation_from_messages = wrap(hl.observation_from_messages, "observation from dicts")
    try:
        c = load_cycle("udds").window(0.0, window_s)
        t0 = time.perf_counter()
        hl.run_headless(vehicle, c)
        total = time.perf_counter() - t0
    finally:
        (Powertrain.advance, Controller.command, hm.joint_state_message, hm.battery_message,
         hl.observation_from_messages) = saved
    acc["rest (loop, series, summary)"] = total - sum(acc.values())
    acc["total"] = total
    return acc


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="first 200 s of UDDS, extrapolated to 1369 s")
    ap.add_argument("--vehicle", default="prius_gen2")
    ap.add_argument("--fastsim-repeats", type=int, default=7)
    ap.add_argument("--no-breakdown", action="store_true")
    ap.add_argument("--breakdown-window-s", type=float, default=200.0)
    args = ap.parse_args(argv)
    print("# bench_headless: UDDS, hybrid_sim headless (1 kHz physics, controller 100 Hz) vs FASTSim 3.1.0")
    print(f"# machine: {machine()}")

    fs = fastsim_walk(args.fastsim_repeats)
    if fs is None:
        print("FASTSim: not installed (pip install -r benchmarks/requirements.txt): no reference")
        ref = None
    else:
        times, info = fs
        ref = median(times)
        print(f"FASTSim {info['version']} SimDrive(Prius Two, UDDS).walk(): median {ref * 1e3:.1f} ms "
              f"(min {min(times) * 1e3:.1f}, max {max(times) * 1e3:.1f}, n={len(times)}; "
              f"SimDrive() construction {info['build_s_median'] * 1e3:.2f} ms, not counted)")

    window = 200.0 if args.quick else None
    wall, r = run_ours(args.vehicle, window)
    sim_s = r.summary["duration_s"]
    full = 1369.0
    est = wall * full / sim_s
    label = f"first {sim_s:.0f} s, extrapolated" if window else "whole cycle"
    print(f"hybrid_sim run_headless({args.vehicle}, UDDS): {wall:.2f} s wall for {sim_s:.0f} s simulated "
          f"({label}: {est:.2f} s for UDDS), {sim_s / wall:.1f}x real time, "
          f"{wall / (sim_s * 1000) * 1e6:.2f} us per 1 ms step incl. control; "
          f"fuel {r.summary['fuel_g']:.1f} g, SOC {r.summary['soc_start']:.3f} -> {r.summary['soc_end']:.3f}")
    if ref is not None:
        print(f"RATIO wall(hybrid_sim UDDS) / wall(FASTSim UDDS) = {est / ref:.0f} (target <= 1.0)")
        print(f"# per-step budget to reach 1.0: {ref / 1_369_000 * 1e9:.0f} ns per 1 ms step")

    if not args.no_breakdown:
        b = breakdown(args.vehicle, min(args.breakdown_window_s, 100.0 if args.quick else args.breakdown_window_s))
        total = b.pop("total")
        print(f"\n# breakdown over the first {min(args.breakdown_window_s, 100.0 if args.quick else args.breakdown_window_s):.0f} s "
              f"of UDDS (perf_counter wrappers add ~1 us per call): {total:.2f} s")
        for k, v in sorted(b.items(), key=lambda kv: -kv[1]):
            print(f"  {k:<32} {v:7.2f} s  {100 * v / total:5.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""µs per 1 ms model step (``hybrid_sim.model.Powertrain``) in typical regimes, and a cProfile
summary of the hot paths. No ROS.

    python benchmarks/bench_model_step.py            # ~1 min
    python benchmarks/bench_model_step.py --quick    # ~10 s
    python benchmarks/bench_model_step.py --profile-only

Each regime is timed in blocks of ``--steps`` steps taken as ``advance(cmd, 10)`` (what the
powertrain node and the headless runner do per 10 ms control period); the figure is the median over
blocks of the wall time per step, with the min and max beside it. Reference: FASTSim needs
~45 ns per simulated second-step on UDDS... see bench_headless.py for the end-to-end ratio; here the
reference is the budget a 1 kHz model needs for the headless target (FASTSim's UDDS wall time /
1,369,000 steps).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, median  # noqa: E402

warnings.filterwarnings("ignore", message=".*profile-shifted.*")

from hybrid_sim.model import Command, Powertrain, load_params  # noqa: E402

# (name, reset kwargs, command, what it exercises)
REGIMES = (
    ("ev", dict(speed_mps=10.0, soc=0.6), Command(0.0, 0.0, 100.0, 0.0),
     "EV drive: engine held at 0 (one stuck constraint), MG2 motoring, battery discharging"),
    ("power_split", dict(speed_mps=15.0, soc=0.6, omega_engine=200.0), Command(60.0, -16.0, 20.0, 0.0),
     "engine fuelled ~2000 rpm, MG1 reacting, MG2 assisting: no constraint, fuel integrated"),
    ("braking", dict(speed_mps=15.0, soc=0.6), Command(0.0, 0.0, -100.0, 600.0),
     "regenerative + friction braking, engine held, battery charging"),
    ("standstill", dict(speed_mps=0.0, soc=0.6), Command(0.0, 0.0, 0.0, 300.0),
     "car held by the brakes, engine held (two stuck constraints)"),
)

PERIOD_STEPS = 10


def time_regime(p, reset_kw, cmd, steps: int, blocks: int) -> list[float]:
    """Wall µs per step for each block of ``steps`` steps (reset before each block)."""
    pt = Powertrain(p, dt_s=1e-3)
    per_step = []
    n_calls = max(1, steps // PERIOD_STEPS)
    for _ in range(blocks):
        pt.reset(**reset_kw)
        t0 = time.perf_counter()
        for _ in range(n_calls):
            pt.advance(cmd, PERIOD_STEPS)
        per_step.append((time.perf_counter() - t0) / (n_calls * PERIOD_STEPS) * 1e6)
    return per_step


def time_single_steps(p, reset_kw, cmd, steps: int) -> float:
    """µs per ``step()`` call (one step per call: the State is built every step)."""
    pt = Powertrain(p, dt_s=1e-3)
    pt.reset(**reset_kw)
    t0 = time.perf_counter()
    for _ in range(steps):
        pt.step(cmd)
    return (time.perf_counter() - t0) / steps * 1e6


def profile(p, steps: int, top: int = 22) -> str:
    """cProfile of the regimes one after the other (same number of steps each)."""
    pt = Powertrain(p, dt_s=1e-3)
    prof = cProfile.Profile()
    prof.enable()
    for _name, reset_kw, cmd, _what in REGIMES:
        pt.reset(**reset_kw)
        for _ in range(max(1, steps // PERIOD_STEPS)):
            pt.advance(cmd, PERIOD_STEPS)
    prof.disable()
    out = io.StringIO()
    st = pstats.Stats(prof, stream=out)
    st.strip_dirs().sort_stats("tottime").print_stats(top)
    return out.getvalue()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="short variant (~10 s)")
    ap.add_argument("--vehicle", default="prius_gen2")
    ap.add_argument("--steps", type=int, default=None, help="steps per block")
    ap.add_argument("--blocks", type=int, default=None)
    ap.add_argument("--profile-only", action="store_true")
    ap.add_argument("--no-profile", action="store_true")
    ap.add_argument("--fastsim-ms", type=float, default=84.7,
                    help="FASTSim UDDS walk() wall time for the per-step budget (issue 7: 84.7 ms)")
    args = ap.parse_args(argv)
    steps = args.steps or (2000 if args.quick else 5000)
    blocks = args.blocks or (3 if args.quick else 7)
    p = load_params(args.vehicle)
    print(f"# bench_model_step: {args.vehicle}, dt = 1 ms, {blocks} blocks x {steps} steps per regime")
    print(f"# machine: {machine()}")
    budget_us = args.fastsim_ms * 1e3 / 1_369_000
    if not args.profile_only:
        print(f"{'regime':<12} {'median_us':>10} {'min_us':>8} {'max_us':>8} {'step()_us':>10}  "
              f"{'x budget':>9}  what")
        for name, reset_kw, cmd, what in REGIMES:
            xs = time_regime(p, reset_kw, cmd, steps, blocks)
            single = time_single_steps(p, reset_kw, cmd, max(200, steps // 5))
            print(f"{name:<12} {median(xs):10.2f} {min(xs):8.2f} {max(xs):8.2f} {single:10.2f}  "
                  f"{median(xs) / budget_us:8.0f}x  {what}")
        print(f"# budget for the headless target: {budget_us * 1e3:.1f} ns per 1 ms step "
              f"(FASTSim {args.fastsim_ms} ms / 1,369,000 UDDS steps)")
    if not args.no_profile:
        print("\n# cProfile, all regimes, sorted by own time (tottime)")
        print(profile(p, 1000 if args.quick else 3000))
    return 0


if __name__ == "__main__":
    sys.exit(main())

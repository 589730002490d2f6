#!/usr/bin/env python3
"""Micro-experiment for the lead: how much does the pure-Python model step gain if
``Powertrain._make_derivative`` builds its closure once per (command, contact set, slip directions,
capacities) instead of every step, the OCV (the only per-step change) being passed through a cell?

The variant is produced from the model's own source by three exact text substitutions (asserted),
so it is the same arithmetic; it is checked **bit-identical** to the unmodified model on a realistic
command sequence: the commands a headless run of the first ``--window-s`` of UDDS produced
(``run_headless(...).commands``), replayed with ``advance(cmd, 10)`` into both models. Timing: best
of 3 replays each, alternated.

    python benchmarks/experiments/model_closure_cache.py [--window-s 200]
"""

from __future__ import annotations

import argparse
import inspect
import sys
import textwrap
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import machine  # noqa: E402

warnings.filterwarnings("ignore", message=".*profile-shifted.*")

import hybrid_sim.model.powertrain as ptmod  # noqa: E402
from hybrid_sim.model import Command, Powertrain, load_params  # noqa: E402


def cached_class() -> type:
    src = textwrap.dedent(inspect.getsource(Powertrain._make_derivative))
    subs = (
        ("def _make_derivative(self, y0, engine_nm, mg1_nm, mg2_nm, brake_nm, fuelled, caps, stuck):",
         "def _build_rates(self, y0, engine_nm, mg1_nm, mg2_nm, brake_nm, fuelled, caps, stuck, cell):", 1),
        ("ocv = bat.ocv_v(y0[4])\n    ocv2 = ocv * ocv", "", 1),
        ("def rates(w1, w4):", "def rates(w1, w4):\n        ocv, ocv2 = cell", 1),
    )
    for old, new, count in subs:
        assert src.count(old) == count, f"model source changed: {old!r} found {src.count(old)} times"
        src = src.replace(old, new)
    ns: dict = {}
    exec(compile(src, "<closure-cache variant>", "exec"), vars(ptmod), ns)
    build = ns["_build_rates"]

    class Cached(Powertrain):
        def _make_derivative(self, y0, engine_nm, mg1_nm, mg2_nm, brake_nm, fuelled, caps, stuck):
            key = (engine_nm, mg1_nm, mg2_nm, brake_nm, fuelled, caps, stuck, self._slip_directions(y0[2], y0[3]))
            cache = self.__dict__.setdefault("_rates_cache", {})
            hit = cache.get(key)
            if hit is None:
                if len(cache) > 64:
                    cache.clear()
                cell = [0.0, 0.0]
                hit = cache[key] = (build(self, y0, engine_nm, mg1_nm, mg2_nm, brake_nm, fuelled, caps, stuck, cell), cell)
            rates, cell = hit
            ocv = self.params.battery.ocv_v(y0[4])
            cell[0] = ocv
            cell[1] = ocv * ocv
            return rates

    return Cached


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--window-s", type=float, default=200.0)
    args = ap.parse_args()
    from hybrid_sim.cycles import load_cycle
    from hybrid_sim.headless import run_headless

    p = load_params("prius_gen2")
    run = run_headless(p, load_cycle("udds").window(0.0, args.window_s))
    cmds = [Command(e[0], e[1], e[2], e[3], e[4] > 0.5) for _, e in run.commands]
    Cached = cached_class()

    def replay(cls):
        pt = cls(p, dt_s=1e-3)
        pt.reset(speed_mps=0.0, soc=run.summary["soc_start"])
        states = []
        t0 = time.perf_counter()
        for c in cmds:
            states.append(pt.advance(c, 10))
        return time.perf_counter() - t0, states

    times = {"model": [], "cached": []}
    ref = alt = None
    for _ in range(3):
        t, ref = replay(Powertrain)
        times["model"].append(t)
        t, alt = replay(Cached)
        times["cached"].append(t)
    same = all(a == b for a, b in zip(ref, alt))
    steps = len(cmds) * 10
    tm, tc = min(times["model"]), min(times["cached"])
    print(f"# model_closure_cache: {args.window_s:g} s of UDDS commands ({steps} steps), machine: {machine()}")
    print(f"model {tm / steps * 1e6:.2f} us/step, closure cached per period {tc / steps * 1e6:.2f} us/step: "
          f"{tm / tc:.2f}x (best of 3 each); states bit-identical: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())

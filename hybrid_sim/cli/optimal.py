"""``hybrid-sim optimal``: the fuel floor of a drive cycle by dynamic programming, from a start SOC back
to it (docs/control.md); ``--out FILE`` writes the trajectory for ``--strategy dp`` and ``analyze --optimal``."""

from __future__ import annotations

import argparse
import functools
import json

from hybrid_sim.cli import fail


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cycle", default="udds", help="shipped cycle (udds, hwfet, nedc, wltc) or a CSV path (default: udds)")
    parser.add_argument("--vehicle", default="prius_gen2", help="shipped parameter set or a YAML path (default: prius_gen2)")
    parser.add_argument("--window", nargs=2, type=float, metavar=("START_S", "END_S"),
                        help="only this part of the cycle (re-based to start at 0 s, as run --window)")
    parser.add_argument("--soc0", type=float, default=0.60, help="start (and end) SOC 0..1 (default: 0.60, the controller's target)")
    parser.add_argument("--soc-step", type=float, default=None, help="SOC grid spacing (default: 0.002)")
    parser.add_argument("--n-speed", type=int, default=None, help="engine speed grid points (default: 40)")
    parser.add_argument("--n-torque", type=int, default=None, help="engine torque grid points (default: 40)")
    parser.add_argument("--out", metavar="FILE", help="write the optimal trajectory (JSON) to FILE")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")


_fail = functools.partial(fail, "optimal")


def main(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from hybrid_sim.cli.run import load_cycle_and_vehicle
    from hybrid_sim.optimal import DpGrid, solve
    from hybrid_sim.analysis.metrics import jsonable

    loaded = load_cycle_and_vehicle(args, _fail)
    if isinstance(loaded, int):
        return loaded
    cycle, params = loaded
    grid = replace(DpGrid(), **{name: getattr(args, name) for name in ("soc_step", "n_speed", "n_torque")
                                if getattr(args, name) is not None})
    try:
        result = solve(params, cycle, soc_start=args.soc0, grid=grid)
    except ValueError as exc:
        return _fail(str(exc))
    s = result.summary
    if args.out:
        try:
            result.write(args.out)
        except OSError as exc:
            return _fail(f"cannot write {args.out!r}: {exc.strerror or exc}")
    if args.json:
        print(json.dumps(jsonable(s), sort_keys=True))
        return 0
    g = s["grid"]
    print(f"vehicle            {s['vehicle']}")
    print(f"cycle              {s['cycle']}  ({s['distance_m'] / 1000:.3f} km)")
    print(f"fuel floor         {s['fuel_g']:.1f} g   {s['fuel_l_per_100km']:.3f} L/100 km   {s['mpg_us']:.2f} mpg (US)")
    print(f"SOC start / end    {s['soc_start'] * 100:.2f} % / {s['soc_end'] * 100:.2f} %  (fuel corrected to the start SOC "
          f"at the DP's marginal {s['marginal_g_per_soc']:.0f} g per unit SOC: {s['fuel_g'] - s['fuel_g_uncorrected']:+.2f} g)")
    print(f"engine             {s['engine_starts']} starts, on {s['engine_on_s']:.0f} s (at rest a start loses {s['start_loss_j'] / 1000:.2f} kJ, a stop {s['stop_loss_j'] / 1000:.2f})")
    print(f"grid               SOC step {g['soc_step']} ({g['n_soc']} nodes), {g['n_speed']} engine speeds x {g['n_torque']} torques, {g['step_s']:.0f} s steps")
    print(f"runtime            {s['runtime_s']:.1f} s")
    if args.out:
        print(f"trajectory         {args.out}")
    return 0

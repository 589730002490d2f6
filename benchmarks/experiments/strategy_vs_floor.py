#!/usr/bin/env python3
"""Experiment: where a strategy spends fuel the DP floor does not (docs/control.md, "Ratio to the floor").

Runs ``--strategy`` headless (compiled loop, 1 ms, from SOC 0.60) and the floor (``hybrid_sim.optimal.solve``,
default grid, back to 0.60) on one cycle and vehicle, and prints side by side: SOC-corrected fuel over
the floor, engine work and its mean brake-specific fuel consumption, engine-on time and starts, the
battery energy each way; then the cycle's seconds split by who runs the engine (both, the strategy
only, the DP only, neither) with the engine work and battery energy of each side in them.
Supervisor and energy parameters can be overridden for an experiment (``--set energy.NAME=VALUE``,
``--set supervisor.NAME=VALUE``). No rclpy; about 10-20 s per run on this machine.

    python benchmarks/experiments/strategy_vs_floor.py --vehicle prius_gen4 --cycle udds --strategy ecms
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="prius_gen4")
    ap.add_argument("--cycle", default="udds")
    ap.add_argument("--strategy", default="ecms", choices=("rule", "ecms"))
    ap.add_argument("--dt", type=float, default=1e-3, help="physics step, s")
    ap.add_argument("--set", action="append", default=[], metavar="GROUP.NAME=VALUE")
    a = ap.parse_args()

    from hybrid_sim.control.controller import ControllerSettings
    from hybrid_sim.cycles import load_cycle
    from hybrid_sim.model import load_params
    from hybrid_sim.optimal import solve
    from hybrid_sim.sim.headless import run_headless

    groups: dict[str, dict[str, float]] = {"energy": {}, "supervisor": {}}
    for item in a.set:
        key, _, value = item.partition("=")
        group, _, name = key.partition(".")
        if group not in groups or not name or not value:
            ap.error(f"--set {item!r}: expected energy.NAME=VALUE or supervisor.NAME=VALUE")
        groups[group][name] = float(value)
    base = ControllerSettings()
    settings = dataclasses.replace(
        base, energy=dataclasses.replace(base.energy, strategy=a.strategy, **groups["energy"]),
        supervisor=dataclasses.replace(base.supervisor, **groups["supervisor"]))

    p, cycle = load_params(a.vehicle), load_cycle(a.cycle)
    run = run_headless(p, cycle, settings=settings, soc0=0.60, dt_s=a.dt)
    floor = solve(p, cycle, soc_start=0.60)
    s, S, f = run.summary, run.series, floor.summary

    period = float(S["t_s"][1] - S["t_s"][0])
    p_engine = np.clip(S["omega_engine"] * S["engine_nm"], 0.0, None)
    p_batt = S["battery_power_w"]
    on_run = p_engine > 0.0
    work_run = float(np.sum(p_engine) * period)
    steps = np.diff(floor["t_s"])
    on_dp = floor["engine_on"][:-1] > 0.5  # per step; the last row closes the trace
    p_engine_dp = floor["engine_speed_rad_s"][:-1] * floor["engine_torque_nm"][:-1] * on_dp
    work_dp = float(np.sum(p_engine_dp * steps))
    fuel_dp = float(np.sum(floor["fuel_g"]))
    bus_dp = floor["bus_power_w"][:-1]

    print(f"{a.vehicle} {a.cycle} {a.strategy} (dt {a.dt:g} s), floor {f['fuel_g']:.2f} g")
    print(f"  {'':10s} {'fuel g':>8s} {'/floor':>7s} {'dSOC':>7s} {'starts':>6s} {'on s':>5s} {'E_eng MJ':>8s} {'g/kWh':>6s} "
          f"{'batt out MJ':>11s} {'batt in MJ':>10s}")
    print(f"  {a.strategy:10s} {s['fuel_g_soc_corrected']:8.2f} {s['fuel_g_soc_corrected'] / f['fuel_g']:7.3f} "
          f"{s['soc_end'] - s['soc_start']:+7.3f} {s['engine_starts']:6d} {np.sum(on_run) * period:5.0f} {work_run / 1e6:8.3f} "
          f"{s['fuel_g'] / (work_run / 3.6e6):6.1f} {np.sum(np.clip(p_batt, 0, None)) * period / 1e6:11.3f} "
          f"{-np.sum(np.clip(p_batt, None, 0)) * period / 1e6:10.3f}")
    print(f"  {'DP':10s} {f['fuel_g']:8.2f} {1.0:7.3f} {f['soc_end'] - f['soc_start']:+7.3f} {f['engine_starts']:6d} "
          f"{np.sum(steps[on_dp]):5.0f} {work_dp / 1e6:8.3f} {fuel_dp / (work_dp / 3.6e6):6.1f} "
          f"{np.sum(np.clip(bus_dp, 0, None) * steps) / 1e6:11.3f} "
          f"{-np.sum(np.clip(bus_dp, None, 0) * steps) / 1e6:10.3f}   (bus power, aux included)")

    n = len(steps)
    k = np.minimum((S["t_s"] // 1.0).astype(int), n - 1)  # the DP's 1 s step each control period falls in
    e_run = np.bincount(k, p_engine * period, n)
    b_run = np.bincount(k, p_batt * period, n)
    running = e_run > 0.0
    v = 0.5 * (floor["speed_mps"][:-1] + floor["speed_mps"][1:])
    print("  seconds by who runs the engine: engine work and net battery energy (+ = out), MJ")
    for name, m in (("both", running & on_dp), (f"{a.strategy} only", running & ~on_dp),
                    ("DP only", ~running & on_dp), ("neither", ~running & ~on_dp)):
        mean_v = float(v[m].mean()) if m.any() else 0.0
        print(f"  {name:10s} {int(m.sum()):5d} s, mean {mean_v * 3.6:5.1f} km/h: {a.strategy} {e_run[m].sum() / 1e6:6.3f} / "
              f"{b_run[m].sum() / 1e6:+6.3f}   DP {np.sum((p_engine_dp * steps)[m]) / 1e6:6.3f} / "
              f"{np.sum((bus_dp * steps)[m]) / 1e6:+6.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

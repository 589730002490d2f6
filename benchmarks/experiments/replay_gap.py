#!/usr/bin/env python3
"""Experiment: where the ``dp`` strategy's replay on the dynamic plant spends more than the DP says
(docs/control.md, "The fuel floor").

Solves the floor (default grid, from and back to SOC 0.60), replays it headless (``--dt``), and
splits the cycle's 1 s steps four ways by the DP's engine: after a start (the step before it to 3 s
after), after a stop (6 s), running otherwise, off otherwise. For each: the fuel of the plant and of
the DP, and the SOC's chemical energy of each (the SOC change × Q·V_oc(0.60)), converted to fuel at
the DP's own marginal cost of stored energy; the sum is the replay's SOC-corrected fuel less the
floor, to the correction's own approximation. Beside it, the change of the gear set's kinetic
energy in the plant (eq. 30 less the car's ½Cω4²: ½A·ω1² − B·ω1·ω4, zero with the engine at rest)
over those steps, in g at the same cost: what of the difference is energy stored in the spinning
parts and given back elsewhere. No rclpy; 5-20 s per run on this machine.

    python benchmarks/experiments/replay_gap.py --vehicle prius_gen2 --cycle hwfet [--dt 0.01]
"""

from __future__ import annotations

import argparse
import os
import warnings

import numpy as np

AFTER_START_S, AFTER_STOP_S = 4, 6  # steps counted as the transient of a start (with the one before it) and of a stop


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="prius_gen2")
    ap.add_argument("--cycle", default="udds")
    ap.add_argument("--dt", type=float, default=1e-3, help="physics step, s")
    a = ap.parse_args()

    from hybrid_sim.control.controller import ControllerSettings
    from hybrid_sim.control.energy import EnergyParams
    from hybrid_sim.cycles import load_cycle
    from hybrid_sim.model import load_params
    from hybrid_sim.model.params import ParameterWarning
    from hybrid_sim.optimal import solve
    from hybrid_sim.sim.headless import run_headless

    warnings.simplefilter("ignore", ParameterWarning)
    p, cycle = load_params(a.vehicle), load_cycle(a.cycle)
    floor = solve(p, cycle, soc_start=0.60)
    run = run_headless(p, cycle, settings=ControllerSettings(energy=EnergyParams(strategy="dp")), soc0=0.60, dt_s=a.dt,
                       trajectory=floor)
    f, r, s = floor.summary, run.summary, run.series
    b = p.battery
    joule_per_soc = b.capacity_c * b.ocv_v(0.60)
    g_per_j = f["marginal_g_per_soc"] / joule_per_soc
    n = len(floor["t_s"]) - 1
    k = np.minimum((s["t_s"] // 1.0).astype(int), n - 1)  # the DP step each control period falls in
    fuel_run = np.bincount(k, np.diff(np.concatenate(([0.0], s["fuel_g"]))), n)
    w1, w4 = s["omega_engine"], s["omega_mg2"] / p.gear.mg2_ratio
    phi = 0.5 * p.mass.a * w1**2 - p.mass.b * w1 * w4
    kinetic = np.bincount(k, np.diff(np.concatenate(([0.0], phi))), n)
    chem_run = -np.bincount(k, np.diff(np.concatenate(([r["soc_start"]], s["soc"]))), n) * joule_per_soc
    on = floor["engine_on"][:-1] > 0.5
    fuel_dp = floor["fuel_g"][:-1]
    chem_dp = -np.diff(floor["soc"]) * joule_per_soc
    kind = np.zeros(n, dtype=int)  # 0 steady, 1 around a start, 2 after a stop
    for j in range(1, n):
        if on[j] and not on[j - 1]:
            kind[j - 1:j + AFTER_START_S] = 1
        elif on[j - 1] and not on[j]:
            kind[j:j + AFTER_STOP_S] = 2
    ratio = r["fuel_g_soc_corrected"] / f["fuel_g"]
    print(f"load average {os.getloadavg()[0]:.2f}; {a.vehicle} {a.cycle} dt {a.dt:g} s: floor {f['fuel_g']:.2f} g "
          f"({f['engine_starts']} starts), replay {r['fuel_g_soc_corrected']:.2f} g SOC-corrected ({ratio:.4f}), "
          f"stored energy at {g_per_j * 1e3:.4f} g/kJ")
    print("| steps | s | fuel plant / DP, g | chemical energy plant / DP, kJ | difference, g | of it kinetic, g |")
    print("| --- | --- | --- | --- | --- | --- |")
    total = 0.0
    for name, m in (("running", on & (kind == 0)), ("off", ~on & (kind == 0)), ("around a start", kind == 1),
                    ("after a stop", kind == 2)):
        d_fuel = float(fuel_run[m].sum() - fuel_dp[m].sum())
        d_chem = float(chem_run[m].sum() - chem_dp[m].sum())
        total += d_fuel + d_chem * g_per_j
        print(f"| {name} | {int(m.sum())} | {fuel_run[m].sum():.2f} / {fuel_dp[m].sum():.2f} | "
              f"{chem_run[m].sum() / 1e3:.1f} / {chem_dp[m].sum() / 1e3:.1f} | {d_fuel + d_chem * g_per_j:+.2f} | "
              f"{kinetic[m].sum() * g_per_j:+.2f} |")
    print(f"| all | {n} | | | {total:+.2f} (replay − floor {r['fuel_g_soc_corrected'] - f['fuel_g']:+.2f}) | "
          f"{kinetic.sum() * g_per_j:+.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

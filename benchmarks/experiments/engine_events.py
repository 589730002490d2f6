#!/usr/bin/env python3
"""Experiment: the battery energy of one engine start and one stop on the dynamic plant, by vehicle
speed, beside the allocation's quasi-static account of it (docs/control.md, "The fuel floor").

For each speed the car drives a trace that ramps to it at 0.5 m/s² and holds it; the ``dp``
strategy follows a hand-made trajectory that starts the engine 15 s into the hold, runs it 15 s at
the crank's target speed (firing × overshoot) and 40 N·m, and stops it (1 ms physics step, from SOC
0.60). Plant: start = the battery energy over the ENGINE_START periods above the steady EV draw
before it, less the car's kinetic energy gained meanwhile (½·m_eq·Δv²: the allocation compensates
MG1's i·M3 on the ring, not B·α, so the crank pushes the car); stop = the battery energy over the
10 s after the last running period above the steady EV draw at the end. Model:
``Allocator.start_energy_j`` at the ring speed and ``event_energy_j`` of the spin-down from the
running speed (``stop_energy_j`` at the crank's target), with their kinetic part
(``kinetic_change_j``, eq. 30). ``--engine-speed``: the engine runs at that speed (rad/s) instead
of the crank's target. ``--spin-down-accel``: the stop's deceleration limit, rad/s² (default: the
allocation's choice, ``Allocator.least_energy_spin_down``). No rclpy; about 5 s per speed.

    python benchmarks/experiments/engine_events.py [--vehicles prius_gen2 prius_gen4] [--speeds 0 30 50 70]
        [--engine-speed W] [--spin-down-accel A]
"""

from __future__ import annotations

import argparse
import os
import warnings

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", nargs="+", default=["prius_gen2", "prius_gen4"])
    ap.add_argument("--speeds", nargs="+", type=float, default=[0.0, 30.0, 50.0, 70.0], help="km/h")
    ap.add_argument("--dt", type=float, default=1e-3, help="physics step, s")
    ap.add_argument("--engine-speed", type=float, default=None,
                    help="the running engine's speed, rad/s (default: the crank's target, firing × overshoot)")
    ap.add_argument("--spin-down-accel", type=float, default=0.0,
                    help="the stop's deceleration limit, rad/s² (0: the allocation's least-energy choice)")
    a = ap.parse_args()

    from hybrid_sim.control.allocation import AllocationParams, Allocator
    from hybrid_sim.control.controller import ControllerSettings, equivalent_mass_kg
    from hybrid_sim.control.energy import EnergyParams
    from hybrid_sim.control.limits import LimitParams, Limits
    from hybrid_sim.cycles.cycle import Cycle
    from hybrid_sim.model import load_params
    from hybrid_sim.model.params import ParameterWarning
    from hybrid_sim.optimal.trajectory import Trajectory
    from hybrid_sim.sim.headless import run_headless

    warnings.simplefilter("ignore", ParameterWarning)
    print(f"load average {os.getloadavg()[0]:.2f}, dt {a.dt} s; energies in J (battery terminals; model's kinetic part in brackets)")
    print("| vehicle | km/h | ring rad/s | EV W | start: plant | model (kinetic) | stop: plant | model (kinetic) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    params = AllocationParams(spin_down_accel_rad_s2=a.spin_down_accel)
    settings = ControllerSettings(energy=EnergyParams(strategy="dp"), allocation=params)
    for vehicle in a.vehicles:
        p = load_params(vehicle)
        al = Allocator(p, Limits(p, LimitParams()), params)
        print(f"{vehicle}: spin-down at most {al.spin_down_accel_rad_s2:g} rad/s²")
        m_eq = equivalent_mass_kg(p)
        w_crank = p.engine.firing_speed_rad_s * AllocationParams().crank_overshoot
        w_run = a.engine_speed or w_crank
        for kmh in a.speeds:
            v = kmh / 3.6
            t_ramp = max(v / 0.5, 1.0)
            t_on, t_off = t_ramp + 15.0, t_ramp + 30.0
            t_end = t_off + 25.0
            t = np.arange(0.0, t_end + 1.0, 1.0)
            speed = np.minimum(t / t_ramp, 1.0) * v
            on = ((t >= t_on) & (t < t_off)).astype(float)
            zeros = np.zeros_like(t)
            trajectory = Trajectory({}, {"t_s": t, "speed_mps": speed, "soc": zeros + 0.6, "engine_on": on,
                                         "engine_speed_rad_s": on * w_run, "engine_torque_nm": on * 40.0,
                                         "bus_power_w": zeros, "fuel_g": zeros})
            run = run_headless(p, Cycle(f"hold_{kmh:g}", t, speed), settings=settings, soc0=0.6, dt_s=a.dt,
                               trajectory=trajectory)
            s, regimes = run.series, np.array(run.regimes)
            ts, pb, vs = s["t_s"], s["battery_power_w"], s["speed_mps"]
            period = float(ts[1] - ts[0])
            ev_before = float(pb[(ts > t_on - 6.0) & (ts < t_on - 1.0)].mean())
            ev_after = float(pb[(ts > t_end - 6.0) & (ts < t_end - 1.0)].mean())
            cranking = np.flatnonzero(regimes == "ENGINE_START")
            k0, k1 = int(cranking[0]), int(cranking[-1]) + 1
            start = float(np.sum(pb[k0:k1] - ev_before) * period) - 0.5 * m_eq * (vs[k1] ** 2 - vs[k0 - 1] ** 2)
            k_stop = int(np.flatnonzero((regimes != "EV_LAUNCH") & (ts > t_on))[-1]) + 1
            if k_stop >= len(ts):
                print(f"| {vehicle} | {kmh:g} | | {ev_before:.0f} | {start:.0f} | | the engine did not stop | |")
                continue
            stop = float(np.sum(pb[k_stop:k_stop + int(round(10.0 / period))] - ev_after) * period)
            w4 = float(s["omega_mg2"][k_stop]) / p.gear.mg2_ratio
            w_off = al.engine_off_speed(w4)
            print(f"| {vehicle} | {kmh:g} | {w4:.1f} | {ev_before:.0f} | {start:.0f} | {al.start_energy_j(w4):.0f} "
                  f"({al.kinetic_change_j(w4, w_off, w_crank):.0f}) | {stop:.0f} | {al.event_energy_j(w4, w_run, w_off):.0f} "
                  f"({al.kinetic_change_j(w4, w_run, w_off):.0f}) |", flush=True)
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

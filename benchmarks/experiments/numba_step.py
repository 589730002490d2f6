#!/usr/bin/env python3
"""Micro-experiment: how fast could the 1 ms model step be if its hot path (the RK4 of the rates of
``Powertrain._make_derivative`` with the contact set, slip directions and OCV held over the step,
plus the machine torque limits) were compiled with numba, what is the floor of the same minimal
loop in pure Python, and what would a 2-stage integrator (Heun) cost and deviate from RK4?

The kernel below re-implements, line by line, ``rates()`` / ``_rk4()`` / the constants of
``_make_derivative`` and ``_applied_torques``'s machine limits, for a fixed contact set (no events:
the power-split and EV regimes, which are ~95 % of a UDDS), and is checked against the real model
(``hybrid_sim.model.Powertrain``) over 2 s of simulated time: same ω1, ω4, SOC and fuel to ~1e-9
relative. It is an ESTIMATE of a port, not a replacement: events (stick/slip, regula falsi), the
battery-power bisection and the State/ledger output stay in Python in this sketch.

    python benchmarks/experiments/numba_step.py          (needs numba: benchmarks/requirements.txt)
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import machine  # noqa: E402

warnings.filterwarnings("ignore", message=".*profile-shifted.*")
from hybrid_sim.model import Command, Powertrain, load_params  # noqa: E402
from hybrid_sim.model.powertrain import ENGINE, WHEEL  # noqa: E402

N_Y = 5 + 16


def constants(pt: Powertrain, cmd: Command, stuck: tuple[int, ...], dirs: tuple[int, int, int]) -> np.ndarray:
    """The step constants of ``_make_derivative`` (no sun lock) in one float array."""
    p = pt.params
    eng, mg1, mg2, bat, veh = p.engine, p.mg1, p.mg2, p.battery, p.vehicle
    fuelled = cmd.engine_nm > 0.0
    (p11, p12, p21, p22), _ = pt._solvers[pt._independent(stuck)]
    d_engine = dirs[ENGINE] if (not fuelled and ENGINE not in stuck) else 0
    d_wheel = dirs[WHEEL] if WHEEL not in stuck else 0
    cap_w = (cmd.brake_nm + veh.rolling_force_n() * pt._r) / pt._it
    return np.array([
        pt._i, pt._k, pt._it, pt._r, p11, p12, p21, p22,
        veh.rolling_force_n(), veh.grade_force_n(), 0.5 * veh.air_density_kg_m3 * veh.drag_coefficient * veh.frontal_area_m2,
        bat.aux_load_w, 1.0 / bat.capacity_c, bat.resistance_discharge_ohm, bat.resistance_charge_ohm,
        1000.0 / eng.fuel_lhv_j_per_kg, 1.0 / eng.indicated_efficiency,
        eng.friction_nm, eng.friction_nm_per_rad_s, eng.friction_nm_per_rad_s2, eng.load_penalty_per_nm,
        float(fuelled), float(d_engine), float(d_wheel), d_wheel * cap_w, cmd.brake_nm / pt._r,
        mg1.copper_loss_w_per_nm2, mg1.proportional_loss, mg2.copper_loss_w_per_nm2, mg2.proportional_loss,
        mg1.max_torque_nm, mg1.max_power_w, mg2.max_torque_nm, mg2.max_power_w,
        float(ENGINE in stuck), float(WHEEL in stuck),
    ])


def make_kernel(jit):
    @jit
    def rates(w1, w4, c, eng_nm, mg1_nm, mg2_nm, ocv, out):
        i, k, it, r = c[0], c[1], c[2], c[3]
        p11, p12, p21, p22 = c[4], c[5], c[6], c[7]
        rolling_n, grade_n, aero_c, aux, inv_cap, r_dis, r_chg = c[8], c[9], c[10], c[11], c[12], c[13], c[14]
        inv_lhv_g, inv_eta, c0, c1, c2, lp = c[15], c[16], c[17], c[18], c[19], c[20]
        fuelled, d_engine, d_wheel, wheel_friction, brake_per_v = c[21] > 0.5, c[22], c[23], c[24], c[25]
        kcu1, kp1 = c[26] * mg1_nm * mg1_nm, c[27] * abs(mg1_nm)
        kcu2, kp2 = c[28] * mg2_nm * mg2_nm, c[29] * abs(mg2_nm)
        one_i = 1.0 + i
        m3 = mg1_nm
        q1_const = (eng_nm if fuelled else 0.0) + one_i * m3
        q4_const = k * mg2_nm - i * m3 - r / it * grade_n - wheel_friction
        v = w4 * r / it
        aero_n = aero_c * v * abs(v)
        if d_engine != 0.0:
            aw1 = abs(w1)
            m1 = -d_engine * (c0 + aw1 * (c1 + aw1 * c2))
        else:
            m1 = eng_nm if fuelled else 0.0
        q1 = q1_const + (m1 if d_engine != 0.0 else 0.0)
        q4 = q4_const - r / it * aero_n
        w3 = one_i * w1 - i * w4
        w_mg2 = k * w4
        pm1 = mg1_nm * w3
        pm2 = mg2_nm * w_mg2
        pe1 = pm1 + kcu1 + kp1 * abs(w3)
        pe2 = pm2 + kcu2 + kp2 * abs(w_mg2)
        p_bus = pe1 + pe2 + aux
        r_int = r_dis if p_bus > 0.0 else r_chg
        disc = ocv * ocv - 4.0 * r_int * p_bus
        current = 2.0 * p_bus / (ocv + math.sqrt(disc if disc > 0.0 else 0.0))
        if fuelled:
            aw1 = abs(w1)
            fuel_w = w1 * (eng_nm + c0 + aw1 * (c1 + aw1 * c2)) * inv_eta + lp * eng_nm * eng_nm * w1
        else:
            fuel_w = 0.0
        speed = d_wheel * v
        out[0] = p11 * q1 + p12 * q4
        out[1] = p21 * q1 + p22 * q4
        out[2] = -current * inv_cap
        out[3] = fuel_w
        out[4] = m1 * w1
        out[5] = pm1
        out[6] = pe1
        out[7] = pm2
        out[8] = pe2
        out[9] = ocv * current
        out[10] = r_int * current * current
        out[11] = aux
        out[12] = rolling_n * speed
        out[13] = aero_n * v
        out[14] = grade_n * v
        out[15] = brake_per_v * speed
        out[16] = 0.0
        out[17] = speed
        out[18] = fuel_w * inv_lhv_g

    @jit
    def clamp_machine(t, w, t_max0, p_max):
        aw = abs(w)
        t_max = t_max0
        if aw * t_max > p_max:
            t_max = p_max / aw
        return min(max(t, -t_max), t_max)

    @jit
    def advance(y, c, eng_nm, mg1_cmd, mg2_cmd, h, n, soc_tab, ocv_tab):
        """n RK4 steps of h with the command held; y = [θ1, θ4, ω1, ω4, SOC, 16 accumulators]."""
        k1 = np.empty(19)
        k2 = np.empty(19)
        k3 = np.empty(19)
        k4 = np.empty(19)
        i, k = c[0], c[1]
        for _ in range(n):
            w1, w4 = y[2], y[3]
            mg1_nm = clamp_machine(mg1_cmd, (1.0 + i) * w1 - i * w4, c[30], c[31])
            mg2_nm = clamp_machine(mg2_cmd, k * w4, c[32], c[33])
            ocv = np.interp(y[4], soc_tab, ocv_tab)
            hh = 0.5 * h
            rates(w1, w4, c, eng_nm, mg1_nm, mg2_nm, ocv, k1)
            w1b, w4b = w1 + hh * k1[0], w4 + hh * k1[1]
            rates(w1b, w4b, c, eng_nm, mg1_nm, mg2_nm, ocv, k2)
            w1c, w4c = w1 + hh * k2[0], w4 + hh * k2[1]
            rates(w1c, w4c, c, eng_nm, mg1_nm, mg2_nm, ocv, k3)
            w1d, w4d = w1 + h * k3[0], w4 + h * k3[1]
            rates(w1d, w4d, c, eng_nm, mg1_nm, mg2_nm, ocv, k4)
            h6 = h / 6.0
            y[0] += h6 * (w1 + 2.0 * (w1b + w1c) + w1d)
            y[1] += h6 * (w4 + 2.0 * (w4b + w4c) + w4d)
            y[2] = w1 + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
            y[3] = w4 + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])
            for j in range(2, 19):
                y[j + 2] += h6 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
            if c[34] > 0.5:  # engine held: exact constraint
                y[2] = 0.0
            if c[35] > 0.5:
                y[3] = 0.0
        return y

    @jit
    def advance_heun(y, c, eng_nm, mg1_cmd, mg2_cmd, h, n, soc_tab, ocv_tab):
        """The same with Heun's 2-stage method (2 rate evaluations per step instead of 4)."""
        k1 = np.empty(19)
        k2 = np.empty(19)
        i, k = c[0], c[1]
        for _ in range(n):
            w1, w4 = y[2], y[3]
            mg1_nm = clamp_machine(mg1_cmd, (1.0 + i) * w1 - i * w4, c[30], c[31])
            mg2_nm = clamp_machine(mg2_cmd, k * w4, c[32], c[33])
            ocv = np.interp(y[4], soc_tab, ocv_tab)
            rates(w1, w4, c, eng_nm, mg1_nm, mg2_nm, ocv, k1)
            w1e, w4e = w1 + h * k1[0], w4 + h * k1[1]
            rates(w1e, w4e, c, eng_nm, mg1_nm, mg2_nm, ocv, k2)
            y[0] += 0.5 * h * (w1 + w1e)
            y[1] += 0.5 * h * (w4 + w4e)
            y[2] = w1 + 0.5 * h * (k1[0] + k2[0])
            y[3] = w4 + 0.5 * h * (k1[1] + k2[1])
            for j in range(2, 19):
                y[j + 2] += 0.5 * h * (k1[j] + k2[j])
            if c[34] > 0.5:
                y[2] = 0.0
            if c[35] > 0.5:
                y[3] = 0.0
        return y

    return advance, advance_heun


CASES = (
    ("power_split", dict(speed_mps=15.0, soc=0.6, omega_engine=200.0), Command(60.0, -16.0, 20.0, 0.0), (), (1, -1, 1)),
    ("ev", dict(speed_mps=10.0, soc=0.6), Command(0.0, 0.0, 100.0, 0.0), (ENGINE,), (0, -1, 1)),
)


def main() -> int:
    try:
        import numba
    except ImportError:
        print("numba is not installed (pip install -r benchmarks/requirements.txt)")
        return 2
    print(f"# numba_step: numba {numba.__version__}; machine: {machine()}")
    p = load_params("prius_gen2")
    soc_tab = np.array(p.battery.ocv_soc, float)
    ocv_tab = np.array(p.battery.ocv_v_table, float)
    adv_nb, heun_nb = make_kernel(numba.njit(cache=False, fastmath=False))
    adv_py, _ = make_kernel(lambda f: f)
    steps = 2000
    for name, reset_kw, cmd, stuck, dirs in CASES:
        pt = Powertrain(p, dt_s=1e-3)
        pt.reset(**reset_kw)
        c = constants(pt, cmd, stuck, dirs)
        y0 = np.array([pt._theta1, pt._theta4, pt._w1, pt._w4, pt._soc] + list(pt._acc), float)
        eng_nm = cmd.engine_nm if cmd.engine_nm > 0 else 0.0
        adv_nb(y0.copy(), c, eng_nm, cmd.mg1_nm, cmd.mg2_nm, 1e-3, 10, soc_tab, ocv_tab)  # compile
        heun_nb(y0.copy(), c, eng_nm, cmd.mg1_nm, cmd.mg2_nm, 1e-3, 10, soc_tab, ocv_tab)
        # each timing: best of 5 repetitions (this machine is shared; the best is the least disturbed)
        def best(fn, reps=5):
            out = []
            for _ in range(reps):
                t0 = time.perf_counter()
                fn()
                out.append((time.perf_counter() - t0) / steps)
            return min(out)

        def run_model():
            pt.reset(**reset_kw)
            for _ in range(steps // 10):
                pt.advance(cmd, 10)

        def run_nb_10():
            y = y0.copy()
            for _ in range(steps // 10):
                adv_nb(y, c, eng_nm, cmd.mg1_nm, cmd.mg2_nm, 1e-3, 10, soc_tab, ocv_tab)

        def run_nb_batch():
            adv_nb(y0.copy(), c, eng_nm, cmd.mg1_nm, cmd.mg2_nm, 1e-3, steps, soc_tab, ocv_tab)

        def run_py():
            y = y0.copy()
            for _ in range(steps // 10):
                adv_py(y, c, eng_nm, cmd.mg1_nm, cmd.mg2_nm, 1e-3, 10, soc_tab, ocv_tab)

        def run_heun_batch():
            heun_nb(y0.copy(), c, eng_nm, cmd.mg1_nm, cmd.mg2_nm, 1e-3, steps, soc_tab, ocv_tab)

        t_model, t_nb, t_nb_batch, t_py = best(run_model), best(run_nb_10), best(run_nb_batch), best(run_py, 3)
        t_heun = best(run_heun_batch)
        y_rk4 = adv_nb(y0.copy(), c, eng_nm, cmd.mg1_nm, cmd.mg2_nm, 1e-3, steps, soc_tab, ocv_tab)
        y_heun = heun_nb(y0.copy(), c, eng_nm, cmd.mg1_nm, cmd.mg2_nm, 1e-3, steps, soc_tab, ocv_tab)
        heun_dev = max(abs(a - b) / max(1e-9, abs(a)) for a, b in zip(y_rk4[2:], y_heun[2:]) if abs(a) > 1e-6)
        pt.reset(**reset_kw)
        for _ in range(steps // 10):
            s = pt.advance(cmd, 10)
        y = y0.copy()
        for _ in range(steps // 10):
            adv_nb(y, c, eng_nm, cmd.mg1_nm, cmd.mg2_nm, 1e-3, 10, soc_tab, ocv_tab)
        rel = max(abs(y[2] - s.omega_engine) / max(1.0, abs(s.omega_engine)),
                  abs(y[3] - s.omega_ring) / max(1.0, abs(s.omega_ring)),
                  abs(y[4] - s.soc), abs(y[5 + 15] - s.fuel_g) / max(1.0, s.fuel_g))
        print(f"{name:<12} model {t_model * 1e6:7.2f} us/step | same kernel, pure Python (numpy arrays) {t_py * 1e6:7.2f} us | "
              f"numba, called per 10 steps {t_nb * 1e6:6.3f} us | numba, {steps} steps in one call {t_nb_batch * 1e9:6.0f} ns "
              f"| speed-up per 10-step call (best of 5 each) {t_model / t_nb:5.0f}x | max rel. diff vs model after {steps} steps {rel:.1e} "
              f"(clamped: {s.clamped or 'none'})")
        print(f"{'':<12} Heun (2 rate evaluations per step), numba, {steps} steps in one call {t_heun * 1e9:6.0f} ns/step; "
              f"largest relative deviation from RK4 over the state and the 16 accumulators after {steps} steps: {heun_dev:.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

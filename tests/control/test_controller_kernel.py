"""The controller's kernel (hybrid_sim.control.kernel) compiled by numba and the same functions run
as Python give the same commands, bit for bit: short headless runs (an urban launch with engine
starts and braking, full throttle, a 120 km/h cruise with the MG1 lock; the rule and the ecms
strategy) in two interpreters, one
with HYBRID_SIM_JIT=0; every command, regime and the fuel and SOC must be equal."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from hybrid_sim.control import kernel

SCRIPT = r'''
import json, sys
from hybrid_sim.control import kernel
from hybrid_sim.cycles import load_cycle
from hybrid_sim.sim.headless import run_headless

from hybrid_sim.control.controller import ControllerSettings
from hybrid_sim.control.energy import EnergyParams

runs = []
for vehicle, cycle, end_s, strategy in (("prius_gen4", "udds", 120.0, "rule"), ("prius_gen2", "wot", 10.0, "rule"),
                                        ("prius_gen4", "cruise_120", 45.0, "rule"), ("prius_gen4", "udds", 120.0, "ecms")):
    settings = ControllerSettings(energy=EnergyParams(strategy=strategy))
    r = run_headless(vehicle, load_cycle(cycle).window(0.0, end_s), dt_s=0.01, settings=settings)
    runs.append({"commands": [[t, [repr(x) for x in e]] for t, e in r.commands], "regimes": r.regimes,
                 "fuel_g": repr(r.summary["fuel_g"]), "soc_end": repr(r.summary["soc_end"])})
json.dump({"jit": kernel.jit_enabled(), "runs": runs}, sys.stdout)
'''


def _run(jit: bool) -> dict:
    env = dict(os.environ, HYBRID_SIM_JIT="1" if jit else "0")
    done = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout)


def test_numba_is_available_so_the_controller_kernel_is_compiled() -> None:
    import numba  # noqa: F401  (a declared dependency: its absence is a failure, not a skip)

    assert kernel.jit_enabled() or os.environ.get("HYBRID_SIM_JIT") == "0"


def test_compiled_and_interpreted_controller_give_identical_commands() -> None:
    compiled, interpreted = _run(True), _run(False)
    assert compiled["jit"] is True and interpreted["jit"] is False
    regimes = {r for run in compiled["runs"] for r in run["regimes"]}
    # the runs exercise every allocation path of the forward regimes
    assert {"EV_LAUNCH", "ENGINE_START", "POWER_SPLIT", "MAX_POWER", "MG1_LOCKED", "REGEN_BRAKING"} <= regimes, regimes
    for a, b in zip(compiled["runs"], interpreted["runs"]):
        assert a["regimes"] == b["regimes"]
        differing = [k for k, (x, y) in enumerate(zip(a["commands"], b["commands"])) if x != y]
        assert len(a["commands"]) == len(b["commands"]) and not differing, f"commands differ from period {differing[:3]}"
        assert (a["fuel_g"], a["soc_end"]) == (b["fuel_g"], b["soc_end"])


def test_parameter_layouts_hold_each_field_at_its_index() -> None:
    """AK and DK are packed by field name (kernel.fields_array): every slot holds its own parameter."""
    from hybrid_sim.control.allocation import AllocationParams, Allocator
    from hybrid_sim.control.driver import DriverParams, driver_arrays
    from hybrid_sim.control.limits import LimitParams, Limits
    from hybrid_sim.model import load_params

    p = load_params("prius_gen4")
    ap = AllocationParams(*(1.0 + k for k in range(9)), 0.5, 11.0)  # distinct values, regen zero below full
    al = Allocator(p, Limits(p, LimitParams()), ap)
    slots = {kernel.A_KP: ap.engine_speed_kp_per_s, kernel.A_KI: ap.engine_speed_ki_per_s2,
             kernel.A_CRANK_ACCEL: ap.crank_accel_rad_s2, kernel.A_ACCEL_MAX: ap.engine_accel_max_rad_s2,
             kernel.A_CRANK_OVERSHOOT: ap.crank_overshoot, kernel.A_SPIN_DOWN_KP: ap.spin_down_kp_per_s,
             kernel.A_STOPPED: ap.engine_stopped_rad_s, kernel.A_LOCK_SYNC: ap.lock_sync_rad_s,
             kernel.A_REGEN_FULL: ap.regen_full_speed_mps, kernel.A_REGEN_ZERO: ap.regen_zero_speed_mps,
             kernel.A_J_CARRIER: al.j_carrier, kernel.A_LOCK_RATIO: al.lock_ratio, kernel.A_B_COUPLING: al.b_coupling,
             kernel.A_SPIN_DOWN_ACCEL: ap.spin_down_accel_rad_s2}
    assert len(al.AK) == kernel.N_AK == len(slots)
    assert {k: float(al.AK[k]) for k in slots} == slots

    dp = DriverParams(kp_per_s=1.5, ki_per_s2=0.25, integral_limit_m=3.5, integral_zone_mps=1.25, stop_speed_mps=0.075)
    dk, _ = driver_arrays(dp, mass_eq_kg=1400.0, wheel_radius_m=0.3, dt_s=0.02, speed_limit_mps=50.0)
    slots = {kernel.D_KP: 1.5, kernel.D_KI: 0.25, kernel.D_INTEGRAL_LIMIT: 3.5, kernel.D_INTEGRAL_ZONE: 1.25,
             kernel.D_STOP_SPEED: 0.075, kernel.D_MASS_EQ: 1400.0, kernel.D_R: 0.3, kernel.D_DT: 0.02,
             kernel.D_SPEED_LIMIT: 50.0}
    assert len(dk) == kernel.N_DK == len(slots)
    assert {k: float(dk[k]) for k in slots} == slots

"""The supervisor's transitions as a pure function: a table of cases."""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import pytest

from hybrid_sim.control import kernel as ck
from hybrid_sim.control.observation import Observation
from hybrid_sim.control.regimes import REGIME_CODE, REGIMES, Regime
from hybrid_sim.control.supervisor import SupervisorParams

R = Regime
KMH = 1 / 3.6
SP = SupervisorParams()
I = 78 / 30
FIRING, LOCK_RATIO, MG2_RATIO = 104.72, I / (1 + I), 1.0
R_WHEEL, I_T = 0.297, 4.113


def engine_max_torque(w):
    return 110.0 if 90 < w < 530 else 0.0


class Demand(NamedTuple):
    """What the driver and the energy manager ask for at one control instant (SI units)."""

    target_speed_mps: float
    ref_accel_mps2: float
    wheel_torque_nm: float
    wheel_power_w: float
    engine_power_request_w: float
    full_demand: bool = False


def next_regime(current, o, d, sp, dwell_s):
    """kernel.next_regime on these plant facts, the full load read at the lock's engine speed."""
    vk = ck.fields_array(sp, ck.SUPERVISOR_FIELDS, FIRING, LOCK_RATIO, MG2_RATIO)
    t_max_at_lock = engine_max_torque(o.omega_mg2 / MG2_RATIO * LOCK_RATIO)
    code = ck.next_regime(vk, REGIME_CODE[current], o.speed_mps, o.omega_engine, o.omega_mg2, o.soc, d.target_speed_mps,
                          d.ref_accel_mps2, d.wheel_torque_nm, d.engine_power_request_w, d.full_demand, ck.WANTED_NONE,
                          t_max_at_lock, dwell_s)
    return REGIMES[code]


def obs(v_kmh=0.0, soc=0.6, omega_engine=0.0):
    v = v_kmh * KMH
    w4 = v / R_WHEEL * I_T
    return Observation(0, omega_engine, 0.0, omega_engine * (1 + I) - I * w4, w4, v / R_WHEEL, 0, 0, 0, 0, v, soc, 201.6, 0.0)


def dem(torque=100.0, p_req=2000.0, target_kmh=None, accel=0.0, full=False, v_kmh=0.0):
    return Demand(target_kmh * KMH if target_kmh is not None else v_kmh * KMH, accel, torque, 0.0, p_req, full)


FIRED = 150.0  # rad/s, above the firing speed
LONG, SHORT = 10.0, 0.5  # dwell s

CASES = [
    # (name, current, observation, demand, dwell, expected)
    ("at rest stays EV", R.EV_LAUNCH, obs(0), dem(0.0, 1000, 0), LONG, R.EV_LAUNCH),
    ("EV launch at low demand", R.EV_LAUNCH, obs(20), dem(300, 5000, 20), LONG, R.EV_LAUNCH),
    ("no start above 55 km/h at low demand (no speed rule)", R.EV_LAUNCH, obs(56), dem(100, 3000, 56), LONG, R.EV_LAUNCH),
    ("no start at 54 km/h, low demand", R.EV_LAUNCH, obs(54), dem(100, 3000, 54), LONG, R.EV_LAUNCH),
    ("engine start on power demand", R.EV_LAUNCH, obs(30), dem(800, 12000, 30), LONG, R.ENGINE_START),
    ("engine start on low SOC", R.EV_LAUNCH, obs(10, soc=0.45), dem(50, 1000, 10, v_kmh=10), LONG, R.ENGINE_START),
    ("start waits for the dwell", R.EV_LAUNCH, obs(30), dem(800, 12000, 30), SHORT, R.EV_LAUNCH),
    ("full demand starts at once", R.EV_LAUNCH, obs(1), dem(5000, 60000, 100, full=True), SHORT, R.ENGINE_START),
    ("EV brake -> regen", R.EV_LAUNCH, obs(30), dem(-300, 0, 30), SHORT, R.REGEN_BRAKING),
    ("cranking continues", R.ENGINE_START, obs(60, omega_engine=50), dem(100, 5000, 60), SHORT, R.ENGINE_START),
    ("fired -> power split", R.ENGINE_START, obs(60, omega_engine=FIRED), dem(100, 5000, 60), SHORT, R.POWER_SPLIT),
    ("fired at full demand -> max power", R.ENGINE_START, obs(20, omega_engine=FIRED), dem(3000, 60000, 100, full=True), SHORT, R.MAX_POWER),
    ("crank timeout -> EV", R.ENGINE_START, obs(60, omega_engine=20), dem(100, 5000, 60), 3.5, R.EV_LAUNCH),
    ("hard braking aborts the start", R.ENGINE_START, obs(60, omega_engine=20), dem(-400, 0, 60), SHORT, R.REGEN_BRAKING),
    ("light braking lets the start finish", R.ENGINE_START, obs(60, omega_engine=20), dem(-100, 0, 60), SHORT, R.ENGINE_START),
    ("power split keeps running (power hysteresis)", R.POWER_SPLIT, obs(40, omega_engine=FIRED), dem(100, 5000, 40), LONG, R.POWER_SPLIT),
    ("power split -> EV at 70 km/h and low power (no speed rule)", R.POWER_SPLIT, obs(70, omega_engine=FIRED), dem(100, 3000, 70), LONG, R.EV_LAUNCH),
    ("power split -> EV below 45 km/h and low power", R.POWER_SPLIT, obs(40, omega_engine=FIRED), dem(100, 3000, 40), LONG, R.EV_LAUNCH),
    ("engine stop waits for the dwell", R.POWER_SPLIT, obs(40, omega_engine=FIRED), dem(100, 3000, 40), SHORT, R.POWER_SPLIT),
    ("low SOC keeps the engine on", R.POWER_SPLIT, obs(40, soc=0.53, omega_engine=FIRED), dem(100, 3000, 40), LONG, R.POWER_SPLIT),
    ("braking -> regen at once", R.POWER_SPLIT, obs(70, omega_engine=FIRED), dem(-200, 0, 70), SHORT, R.REGEN_BRAKING),
    ("mild deceleration stays (hysteresis)", R.POWER_SPLIT, obs(70, omega_engine=FIRED), dem(-20, 5000, 70), LONG, R.POWER_SPLIT),
    ("power split -> max power", R.POWER_SPLIT, obs(60, omega_engine=FIRED), dem(3000, 50000, 80), SHORT, R.MAX_POWER),
    ("max power holds between thresholds", R.MAX_POWER, obs(80, omega_engine=400), dem(1500, 38000, 80), LONG, R.MAX_POWER),
    ("max power -> power split", R.MAX_POWER, obs(80, omega_engine=400), dem(500, 20000, 80), LONG, R.POWER_SPLIT),
    ("max power keeps its dwell", R.MAX_POWER, obs(80, omega_engine=400), dem(500, 20000, 80), SHORT, R.MAX_POWER),
    ("steady 120 km/h -> MG1 locked", R.POWER_SPLIT, obs(120, omega_engine=FIRED), dem(600, 20000, 120), LONG, R.MG1_LOCKED),
    ("accelerating at 120 km/h: no lock", R.POWER_SPLIT, obs(120, omega_engine=FIRED), dem(900, 30000, 120, accel=0.5), LONG, R.POWER_SPLIT),
    ("104 km/h: below the lock speed", R.POWER_SPLIT, obs(104, omega_engine=FIRED), dem(600, 18000, 104), LONG, R.POWER_SPLIT),
    ("lock waits for the dwell", R.POWER_SPLIT, obs(120, omega_engine=FIRED), dem(600, 20000, 120), SHORT, R.POWER_SPLIT),
    ("lock holds at 100 km/h (hysteresis)", R.MG1_LOCKED, obs(100, omega_engine=300), dem(500, 15000, 100), LONG, R.MG1_LOCKED),
    ("unlock below 98 km/h", R.MG1_LOCKED, obs(95, omega_engine=300), dem(500, 15000, 95), LONG, R.POWER_SPLIT),
    ("unlock: engine torque beyond the locked share", R.MG1_LOCKED, obs(120, omega_engine=300), dem(1500, 40000, 120), LONG, R.POWER_SPLIT),
    ("locked -> regen on braking", R.MG1_LOCKED, obs(120, omega_engine=300), dem(-500, 0, 120), SHORT, R.REGEN_BRAKING),
    ("regen continues", R.REGEN_BRAKING, obs(30), dem(-300, 0, 30), LONG, R.REGEN_BRAKING),
    ("regen, light coast, stays (hysteresis)", R.REGEN_BRAKING, obs(30), dem(10, 0, 30), LONG, R.REGEN_BRAKING),
    ("regen -> EV on propulsion", R.REGEN_BRAKING, obs(30), dem(300, 5000, 30), LONG, R.EV_LAUNCH),
    ("regen keeps its dwell", R.REGEN_BRAKING, obs(30), dem(300, 5000, 30), SHORT, R.REGEN_BRAKING),
    ("regen -> engine start at speed", R.REGEN_BRAKING, obs(70), dem(300, 12000, 70), LONG, R.ENGINE_START),
    ("regen -> power split, engine still spinning", R.REGEN_BRAKING, obs(70, omega_engine=FIRED), dem(300, 12000, 70), LONG, R.POWER_SPLIT),
    ("stopped -> EV (hold)", R.REGEN_BRAKING, obs(0), dem(0, 0, 0), SHORT, R.EV_LAUNCH),
    ("reverse target -> reverse", R.EV_LAUNCH, obs(0), dem(-200, 0, -5), SHORT, R.REVERSE),
    ("reverse continues while rolling back", R.REVERSE, obs(-5), dem(50, 0, 0), SHORT, R.REVERSE),
    ("reverse ends at rest", R.REVERSE, obs(0), dem(0, 0, 0), SHORT, R.EV_LAUNCH),
]


SP_PAPER = replace(SP, engine_speed_rule=True)
PAPER_CASES = [  # the paper's speed rule (SupervisorParams.engine_speed_rule)
    ("engine start above 55 km/h", R.EV_LAUNCH, obs(56), dem(100, 3000, 56), LONG, R.ENGINE_START),
    ("no start at 54 km/h, low demand", R.EV_LAUNCH, obs(54), dem(100, 3000, 54), LONG, R.EV_LAUNCH),
    ("start waits for the dwell", R.EV_LAUNCH, obs(56), dem(100, 3000, 56), SHORT, R.EV_LAUNCH),
    ("power split keeps running (hysteresis, 50 km/h)", R.POWER_SPLIT, obs(50, omega_engine=FIRED), dem(100, 3000, 50), LONG, R.POWER_SPLIT),
    ("power split -> EV below 45 km/h and low power", R.POWER_SPLIT, obs(40, omega_engine=FIRED), dem(100, 3000, 40), LONG, R.EV_LAUNCH),
    ("engine start on power demand", R.EV_LAUNCH, obs(30), dem(800, 12000, 30), LONG, R.ENGINE_START),
]


@pytest.mark.parametrize(("current", "o", "d", "dwell", "expected"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_transition_table(current, o, d, dwell, expected):
    assert next_regime(current, o, d, SP, dwell) is expected


@pytest.mark.parametrize(("current", "o", "d", "dwell", "expected"), [c[1:] for c in PAPER_CASES], ids=[c[0] for c in PAPER_CASES])
def test_transition_table_with_the_papers_speed_rule(current, o, d, dwell, expected):
    assert next_regime(current, o, d, SP_PAPER, dwell) is expected


def test_pure_function_same_inputs_same_output():
    o, d = obs(30), dem(800, 12000, 30)
    assert {next_regime(R.EV_LAUNCH, o, d, SP, LONG) for _ in range(5)} == {R.ENGINE_START}


def test_every_regime_reachable_in_the_table():
    assert {c[-1] for c in CASES} == set(Regime)


@pytest.mark.parametrize("bad", [
    {"engine_stop_speed_mps": 20.0},  # above the start speed: no hysteresis
    {"soc_start": 0.7},
    {"min_dwell_s": -1.0},
    {"regen_enter_torque_nm": float("nan")},
])
def test_params_validation_names_the_parameter(bad):
    with pytest.raises(ValueError, match=next(iter(bad)).split("_")[0]):
        replace(SP, **bad).validate()


def test_default_engine_start_speed_is_the_papers_but_off():
    assert 50 * KMH <= SP.engine_start_speed_mps <= 60 * KMH
    assert not SP.engine_speed_rule
    SP.validate()

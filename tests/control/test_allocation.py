"""Each regime's torque allocation against the steady-state torque balance of the gear set
(Q1 = M1 + (1+i) M3 = 0, ring torque = M4 - i M3), and the limits every command respects."""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np
import pytest

from hybrid_sim.control import kernel as ck
from hybrid_sim.control.allocation import AllocationParams, Allocator
from hybrid_sim.control.energy import EnergyParams, RuleStrategy
from hybrid_sim.control.limits import LimitParams, Limits
from hybrid_sim.control.observation import Observation
from hybrid_sim.control.regimes import REGIME_CODE, Regime
from hybrid_sim.model import load_params
from strategy_calls import EngineSetpoint, operating_point

pytestmark = pytest.mark.filterwarnings("ignore::hybrid_sim.model.params.ParameterWarning")  # plausibility notes

DT = 0.01


class Allocation(NamedTuple):
    """The allocation the kernel writes (slots ``ck.A_*``): shaft torques N·m, as ``model.Command``."""

    engine_nm: float
    mg1_nm: float
    mg2_nm: float
    brake_nm: float
    mg1_lock: bool
    engine_speed_target_rad_s: float
    wheel_torque_nm: float
    regen_wheel_nm: float
    bus_power_w: float


def allocation(al: Allocator) -> Allocation:
    o = al.AO
    return Allocation(*(float(o[k]) for k in range(ck.A_LOCK)), o[ck.A_LOCK] != 0.0,
                      *(float(o[k]) for k in range(ck.A_W_TARGET, ck.N_ALLOC)))


def electric(al: Allocator, regime, obs, wheel_nm, hold, hold_brake_nm, dt) -> Allocation:
    """EV_LAUNCH, REGEN_BRAKING, REVERSE: kernel.alloc_electric."""
    ck.alloc_electric(al.lim.LK, al.AK, al.AX, REGIME_CODE[regime], al.observation_array(obs), float(wheel_nm), hold,
                      float(hold_brake_nm), dt, al.AO)
    return allocation(al)


def engine_start(al: Allocator, obs, wheel_nm, hold, hold_brake_nm, dt) -> Allocation:
    """ENGINE_START: kernel.alloc_engine_start."""
    ck.alloc_engine_start(al.lim.LK, al.AK, al.AX, al.observation_array(obs), float(wheel_nm), hold, float(hold_brake_nm),
                          dt, al.AO)
    return allocation(al)


def engine_on(al: Allocator, regime, obs, wheel_nm, setpoint: EngineSetpoint, hold, hold_brake_nm, dt) -> Allocation:
    """POWER_SPLIT, MAX_POWER, MG1_LOCKED at the strategy's set point: kernel.alloc_engine_on."""
    ck.alloc_engine_on(al.lim.LK, al.AK, al.AX, REGIME_CODE[regime], al.observation_array(obs), float(wheel_nm),
                       float(setpoint.speed_rad_s), float(setpoint.torque_nm), hold, float(hold_brake_nm), dt, al.AO)
    return allocation(al)


@pytest.fixture(scope="module", params=["prius_gen2", "prius_gen4"])
def plant(request):
    p = load_params(request.param)
    lim = Limits(p, LimitParams())
    return p, lim


def strategy(p, lim):
    return RuleStrategy(p, lim, EnergyParams(), mass_eq_kg=p.vehicle.mass_kg, dt_s=DT)


def make_obs(p, v_mps, omega_engine, soc=0.6):
    g = p.gear
    w4 = v_mps / p.vehicle.wheel_radius_m * g.final_ratio
    w2, w3 = omega_engine * (1.0 - g.i24) + g.i24 * w4, omega_engine * (1.0 + g.i) - g.i * w4  # eq. (6), (4)
    return Observation(0, omega_engine, w2, w3, w4 * g.mg2_ratio, w4 / g.final_ratio,
                       0.0, 0.0, 0.0, 0.0, v_mps, soc, 201.6, 0.0)


def ring_torque(p, a, locked=False):
    g = p.gear
    eng = a.engine_nm * g.i / (1 + g.i) if locked else 0.0
    return a.mg2_nm * g.mg2_ratio - (0.0 if locked else g.i * a.mg1_nm) + eng


def test_mg_limits_many_is_mg_limits_at_every_speed(plant):
    p, lim = plant
    for machine, block in ((p.mg1, ck.L_M1), (p.mg2, ck.L_M2)):
        top = machine.max_speed_rad_s
        speeds = np.array([-1.1 * top, -top, -300.0, -1.0, 0.0, 0.5, 120.0, 640.0, top, 1.1 * top])
        lo, hi = lim.mg_limits_many(machine, speeds)
        assert [(a, b) for a, b in zip(lo.tolist(), hi.tolist())] == [ck.mg_limits(lim.LK, block, w) for w in speeds.tolist()]
    with pytest.raises(ValueError, match="neither MG1 nor MG2"):
        lim.mg_limits_many(replace(p.mg1, max_torque_nm=1.0), speeds)


def test_power_split_steady_state_balance(plant):
    p, lim = plant
    al = Allocator(p, lim, AllocationParams())
    v, wheel_nm, p_e = 20.0, 300.0, 15000.0
    w4 = v / p.vehicle.wheel_radius_m * p.gear.final_ratio
    w_t, t_e = operating_point(strategy(p, lim), p_e, w4, wheel_nm / p.gear.final_ratio)
    obs = make_obs(p, v, w_t)                    # engine already at its target speed
    a = engine_on(al, Regime.POWER_SPLIT, obs, wheel_nm, EngineSetpoint(w_t, t_e), False, 0.0, DT)
    i = p.gear.i
    assert a.engine_nm == pytest.approx(t_e) and t_e > 0
    assert a.mg1_nm == pytest.approx(-t_e / (1 + i), rel=1e-9)        # MG1 reacts the engine
    assert a.engine_nm + (1 + i) * a.mg1_nm == pytest.approx(0.0, abs=1e-9)
    assert ring_torque(p, a) * p.gear.final_ratio == pytest.approx(wheel_nm, rel=1e-9)
    assert a.brake_nm == 0.0 and not a.mg1_lock
    # engine best-efficiency point: P = T ω
    assert a.engine_nm * w_t == pytest.approx(p_e, rel=1e-6)


def test_power_split_speed_loop_moves_engine_toward_target(plant):
    p, lim = plant
    al = Allocator(p, lim, AllocationParams())
    v, p_e = 20.0, 15000.0
    w4 = v / p.vehicle.wheel_radius_m * p.gear.final_ratio
    sp = operating_point(strategy(p, lim), p_e, w4, 300.0 / p.gear.final_ratio)
    w_t = sp.speed_rad_s
    slow = engine_on(al, Regime.POWER_SPLIT, make_obs(p, v, w_t - 30.0), 300.0, sp, False, 0.0, DT)
    ck.alloc_reset_loop(al.AX)
    fast = engine_on(al, Regime.POWER_SPLIT, make_obs(p, v, w_t + 30.0), 300.0, sp, False, 0.0, DT)
    i = p.gear.i
    assert slow.engine_nm + (1 + i) * slow.mg1_nm > 0.0        # net carrier torque accelerates
    assert fast.engine_nm + (1 + i) * fast.mg1_nm < 0.0        # ... or decelerates the engine


@pytest.mark.parametrize("offset", [-30.0, 30.0])
def test_power_split_mg2_holds_the_ring_against_the_engines_speed_change(plant, offset):
    """While the speed reference ramps (at most engine_accel_max a period), MG2 also supplies −B·α
    at the reference's rate (eq. 32), so the wheels get the driver's torque."""
    p, lim = plant
    al = Allocator(p, lim, AllocationParams())
    v, p_e = 20.0, 15000.0
    w4 = v / p.vehicle.wheel_radius_m * p.gear.final_ratio
    sp = operating_point(strategy(p, lim), p_e, w4, 300.0 / p.gear.final_ratio)
    w_e = sp.speed_rad_s + offset
    a = engine_on(al, Regime.POWER_SPLIT, make_obs(p, v, w_e), 300.0, sp, False, 0.0, DT)
    rate = (al.AX[ck.AX_W_REF] - w_e) / DT
    assert rate == pytest.approx(-np.sign(offset) * al.a.engine_accel_max_rad_s2, rel=1e-9)
    assert ring_torque(p, a) == pytest.approx(300.0 / p.gear.final_ratio - al.b_coupling * rate, rel=1e-9)
    assert a.wheel_torque_nm == pytest.approx(300.0, rel=1e-9)


def test_mg1_locked_balance(plant):
    p, lim = plant
    al = Allocator(p, lim, AllocationParams())
    g = p.gear
    v, wheel_nm, p_e = 33.3, 300.0, 22000.0
    w4 = v / p.vehicle.wheel_radius_m * g.final_ratio
    w_lock = g.i * w4 / (1 + g.i)
    obs = make_obs(p, v, w_lock)
    assert abs(obs.omega_mg1) < 1e-9                          # ω1 (1+i) = i ω4
    a = engine_on(al, Regime.MG1_LOCKED, obs, wheel_nm, EngineSetpoint(w_lock, p_e / w_lock), False, 0.0, DT)
    assert a.mg1_lock and a.mg1_nm == 0.0
    assert a.engine_nm == pytest.approx(p_e / w_lock, rel=1e-9)
    assert ring_torque(p, a, locked=True) * g.final_ratio == pytest.approx(wheel_nm, rel=1e-6)


def test_mg1_lock_waits_for_synchronous_speed(plant):
    p, lim = plant
    al = Allocator(p, lim, AllocationParams())
    g = p.gear
    v = 33.3
    w4 = v / p.vehicle.wheel_radius_m * g.final_ratio
    w_lock = g.i * w4 / (1 + g.i)
    a = engine_on(al, Regime.MG1_LOCKED, make_obs(p, v, w_lock + 40.0), 500.0, EngineSetpoint(w_lock, 20000.0 / w_lock), False, 0.0, DT)
    assert not a.mg1_lock                                       # MG1 still turning: sync first
    assert a.engine_speed_target_rad_s == pytest.approx(g.i * w4 / (1 + g.i))


def test_max_power_uses_engine_full_load(plant):
    p, lim = plant
    al = Allocator(p, lim, AllocationParams())
    v = 15.0
    w4 = v / p.vehicle.wheel_radius_m * p.gear.final_ratio
    w_t, t_e = ck.max_power_point(lim.LK, w4)
    a = engine_on(al, Regime.MAX_POWER, make_obs(p, v, w_t), 5000.0, EngineSetpoint(w_t, t_e), False, 0.0, DT)
    assert a.engine_nm == pytest.approx(t_e)
    # no other engine speed in MG1's window gives more power that MG1 can react
    lo_w, hi_w = ck.engine_speed_window(lim.LK, w4)
    for w in np.linspace(lo_w, hi_w, 50):
        assert ck.engine_torque_cap(lim.LK, w, w4) * w <= t_e * w_t * 1.01
    assert t_e == pytest.approx(ck.engine_torque_cap(lim.LK, w_t, w4))   # at its cap: full load or MG1's reaction
    # a large share of the engine's peak: Gen 2 81 %; Gen 4 59.5 %, MG1's assumed 30 kW reacting
    # 42.2 kW of the 2ZR-FXE's 71.0 kW at 15 m/s
    assert t_e * w_t > 0.55 * lim.max_power_w
    # MG1 reacts the engine (steady state), and MG2 and the battery give what they can on top
    assert a.engine_nm + (1 + p.gear.i) * a.mg1_nm == pytest.approx(0.0, abs=1e-6)
    lo, hi = p.mg2.torque_limits_nm(make_obs(p, v, w_t).omega_mg2)
    assert a.mg2_nm > 0.0
    assert a.mg2_nm >= 0.95 * hi or a.bus_power_w >= 0.95 * lim.battery_limits_w(0.6)[1]


def test_ev_launch_mg2_only(plant):
    p, lim = plant
    al = Allocator(p, lim, AllocationParams())
    obs = make_obs(p, 5.0, 0.0)
    a = electric(al, Regime.EV_LAUNCH, obs, 800.0, False, 1500.0, DT)
    assert a.engine_nm == 0.0 and a.mg1_nm == 0.0 and a.brake_nm == 0.0   # engine held, MG1 free
    assert a.mg2_nm * p.gear.mg2_ratio * p.gear.final_ratio == pytest.approx(800.0)
    assert obs.omega_mg1 == pytest.approx(-p.gear.i * obs.omega_mg2 / p.gear.mg2_ratio)  # ω3 = -i ω4


def test_ev_pulls_a_spinning_engine_down_and_mg2_compensates(plant):
    p, lim = plant
    al = Allocator(p, lim, AllocationParams())
    g = p.gear
    a = electric(al, Regime.EV_LAUNCH, make_obs(p, 10.0, 150.0), 400.0, False, 1500.0, DT)
    assert a.engine_nm == 0.0 and a.mg1_nm < 0.0                # MG1 decelerates the carrier
    alpha = ((1.0 + g.i) * a.mg1_nm - p.engine.friction_torque_nm(150.0)) / al.j_carrier
    assert alpha == pytest.approx(-min(al.spin_down_accel_rad_s2, al.a.spin_down_kp_per_s * 150.0), rel=1e-9)
    # MG2 holds the ring against MG1's i·M3 and the carrier's deceleration (−B·α, eq. 32): the wheels get the demand
    assert ring_torque(p, a) == pytest.approx(400.0 / g.final_ratio - al.b_coupling * alpha, rel=1e-6)
    assert a.wheel_torque_nm == pytest.approx(400.0, rel=1e-6)


def test_regen_blending(plant):
    p, lim = plant
    al = Allocator(p, lim, AllocationParams())
    g = p.gear
    # moderate braking at speed: all electric
    a = electric(al, Regime.REGEN_BRAKING, make_obs(p, 15.0, 0.0), -300.0, False, 1500.0, DT)
    assert a.mg2_nm < 0.0 and a.brake_nm == pytest.approx(0.0, abs=1e-9)
    assert a.regen_wheel_nm == pytest.approx(300.0, rel=1e-6)
    # hard braking: friction takes what MG2 and the battery cannot
    a = electric(al, Regime.REGEN_BRAKING, make_obs(p, 15.0, 0.0), -3000.0, False, 1500.0, DT)
    assert a.brake_nm > 0.0 and a.regen_wheel_nm + a.brake_nm == pytest.approx(3000.0, rel=1e-6)
    assert a.bus_power_w >= lim.battery_limits_w(0.6)[0] - 1.0
    # low speed: friction only
    a = electric(al, Regime.REGEN_BRAKING, make_obs(p, 0.5, 0.0), -500.0, False, 1500.0, DT)
    assert a.mg2_nm == pytest.approx(0.0, abs=1e-9) and a.brake_nm == pytest.approx(500.0)
    # at rest: held by the brake
    a = electric(al, Regime.REGEN_BRAKING, make_obs(p, 0.0, 0.0), 0.0, True, 1500.0, DT)
    assert a.brake_nm == 1500.0 and a.mg2_nm == 0.0
    # full battery: no regeneration
    a = electric(al, Regime.REGEN_BRAKING, make_obs(p, 15.0, 0.0, soc=p.battery.soc_max + 0.01), -300.0, False, 1500.0, DT)
    assert a.mg2_nm * g.mg2_ratio * g.final_ratio > -300.0 * 0.1 and a.brake_nm > 250.0


def test_reverse_mg2_backwards(plant):
    p, lim = plant
    al = Allocator(p, lim, AllocationParams())
    a = electric(al, Regime.REVERSE, make_obs(p, -1.0, 0.0), -400.0, False, 1500.0, DT)
    assert a.engine_nm == 0.0 and a.mg1_nm == 0.0 and a.mg2_nm < 0.0
    assert a.mg2_nm * p.gear.mg2_ratio * p.gear.final_ratio == pytest.approx(-400.0)


def test_engine_start_cranks_with_mg1_and_mg2_compensates(plant):
    p, lim = plant
    al = Allocator(p, lim, AllocationParams())
    a = engine_start(al, make_obs(p, 10.0, 0.0), 300.0, False, 1500.0, DT)
    assert a.engine_nm == 0.0                                    # no fuel while cranking
    assert (1 + p.gear.i) * a.mg1_nm > p.engine.hold_capacity_nm  # breaks the engine loose
    alpha = ((1 + p.gear.i) * a.mg1_nm - p.engine.friction_torque_nm(0.0) - p.engine.hold_capacity_nm) / al.j_carrier
    assert alpha == pytest.approx(al.a.crank_accel_rad_s2, rel=1e-9)
    # MG2 holds the ring against MG1's i·M3 and the carrier's acceleration (−B·α, eq. 32): the wheels get the demand
    assert ring_torque(p, a) == pytest.approx(300.0 / p.gear.final_ratio - al.b_coupling * alpha, rel=1e-6)
    assert a.wheel_torque_nm == pytest.approx(300.0, rel=1e-6)
    # near the firing speed the cranking torque eases off
    b = engine_start(al, make_obs(p, 10.0, p.engine.firing_speed_rad_s * 1.15), 300.0, False, 1500.0, DT)
    assert abs(b.mg1_nm) < abs(a.mg1_nm)


def test_commands_within_limits_for_random_states(plant):
    p, lim = plant
    rng = np.random.default_rng(7)
    al = Allocator(p, lim, AllocationParams())
    for _ in range(400):
        v = rng.uniform(0.0, 38.0)
        w4 = v / p.vehicle.wheel_radius_m * p.gear.final_ratio
        lo_w, hi_w = ck.engine_speed_window(lim.LK, w4)
        we = rng.uniform(max(lo_w, 0.0), max(hi_w, lo_w + 1.0))
        soc = rng.uniform(0.3, 0.9)
        obs = make_obs(p, v, we, soc)
        regime = rng.choice([Regime.POWER_SPLIT, Regime.MAX_POWER, Regime.EV_LAUNCH, Regime.REGEN_BRAKING, Regime.ENGINE_START])
        wheel = rng.uniform(-4000.0, 4000.0)
        if regime is Regime.POWER_SPLIT:
            sp = operating_point(strategy(p, lim), rng.uniform(0, 60000.0), w4, wheel / p.gear.final_ratio)
            a = engine_on(al, regime, obs, wheel, sp, False, 0.0, DT)
        elif regime is Regime.MAX_POWER:
            a = engine_on(al, regime, obs, wheel, EngineSetpoint(*ck.max_power_point(lim.LK, w4)), False, 0.0, DT)
        elif regime is Regime.ENGINE_START:
            a = engine_start(al, obs, wheel, False, 0.0, DT)
        else:
            a = electric(al, regime, obs, wheel, False, 0.0, DT)
        lo, hi = p.mg1.torque_limits_nm(obs.omega_mg1)
        assert lo - 1e-9 <= a.mg1_nm <= hi + 1e-9
        lo, hi = p.mg2.torque_limits_nm(obs.omega_mg2)
        assert lo - 1e-9 <= a.mg2_nm <= hi + 1e-9
        assert 0.0 <= a.engine_nm <= p.engine.max_torque_nm(we) + 1e-9 or (a.engine_nm >= 0 and we < p.engine.firing_speed_rad_s)
        blo = -p.battery.max_charge_power_w if soc < p.battery.soc_max else 0.0  # the terminal power limits
        bhi = p.battery.max_discharge_power_w if soc > p.battery.soc_min else 0.0
        bus = ck.bus_power(lim.LK, obs.omega_mg1, a.mg1_nm, obs.omega_mg2, a.mg2_nm)
        # the aux load is served whatever the SOC: at the SOC floor the bus may still draw it
        assert blo - 1.0 <= bus <= max(bhi, p.battery.aux_load_w) + 1.0
        assert 0.0 <= a.brake_nm <= p.vehicle.max_brake_torque_nm


def _frictionless(p):
    return replace(p, engine=replace(p.engine, friction_nm=0.0, friction_nm_per_rad_s=0.0, friction_nm_per_rad_s2=0.0,
                                     hold_capacity_nm=0.0))


@pytest.mark.parametrize("omega_ring", [0.0, 120.0, 300.0])
def test_engine_start_and_stop_work_is_the_gear_sets_kinetic_energy(plant, omega_ring):
    """Without friction, the machines' mechanical work over a crank and a spin-down (the ring held at
    its speed) is the change of eq. 30's kinetic energy, ½A(ω²_to − ω²_from) − B·ω4·(ω_to − ω_from),
    with A and B of the plant's mass matrix; with friction, the crank adds the friction's work
    ∫T_f·ω dt = (c0·ω²/2 + c1·ω³/3 + c2·ω⁴/4) / α at the constant crank acceleration α; the machines'
    losses make the battery pay more than the work, both ways."""
    p, _ = plant
    bare = _frictionless(p)
    al = Allocator(bare, Limits(bare, LimitParams()), AllocationParams())
    a, b = p.mass.a, p.mass.b
    w_t = p.engine.firing_speed_rad_s * AllocationParams().crank_overshoot
    crank = al.event_energy_j(omega_ring, 0.0, w_t, electric=False)
    assert crank == pytest.approx(0.5 * a * w_t**2 - b * omega_ring * w_t, rel=1e-9, abs=1e-6)
    w_end = AllocationParams().engine_stopped_rad_s
    spin_down = al.event_energy_j(omega_ring, w_t, 0.0, electric=False)
    assert spin_down == pytest.approx(0.5 * a * (w_end**2 - w_t**2) - b * omega_ring * (w_end - w_t), rel=1e-9, abs=1e-6)
    assert al.kinetic_change_j(omega_ring, 0.0, w_t) == pytest.approx(0.5 * a * w_t**2 - b * omega_ring * w_t, rel=1e-12)

    held = replace(p, engine=replace(p.engine, hold_capacity_nm=0.0))
    al = Allocator(held, Limits(held, LimitParams()), AllocationParams())
    e = p.engine
    alpha = AllocationParams().crank_accel_rad_s2
    friction = (e.friction_nm * w_t**2 / 2 + e.friction_nm_per_rad_s * w_t**3 / 3 + e.friction_nm_per_rad_s2 * w_t**4 / 4) / alpha
    mechanical = al.event_energy_j(omega_ring, 0.0, w_t, electric=False)
    assert mechanical - al.kinetic_change_j(omega_ring, 0.0, w_t) == pytest.approx(friction, rel=1e-4)
    assert al.event_energy_j(omega_ring, 0.0, w_t) > mechanical
    assert al.event_energy_j(omega_ring, w_t, 0.0) > al.event_energy_j(omega_ring, w_t, 0.0, electric=False)


def test_engine_start_energy_at_rest_is_the_crank_from_standstill(plant):
    """start_energy_j() (the DP's and the ECMS's start cost) is the crank with the ring at rest; at
    speed MG1's rotor slows as the engine spins up and gives energy back (B·ω4·ω, eq. 30), so a
    start costs less and a stop more; a stop at rest gives back the engine's kinetic energy."""
    p, lim = plant
    al = Allocator(p, lim, AllocationParams())
    assert al.start_energy_j() == al.start_energy_j(0.0) == al.event_energy_j(0.0, 0.0, p.engine.firing_speed_rad_s * 1.15)
    assert 2000.0 < al.start_energy_j() < 10000.0
    assert al.stop_energy_j(0.0) < 0.0
    w4 = 200.0
    assert al.start_energy_j(w4) < al.start_energy_j(0.0) and al.stop_energy_j(w4) > al.stop_energy_j(0.0)


def test_spin_down_friction_work_falls_with_a_harder_pull(plant):
    """At a constant deceleration α (the limit binding over the whole stop), the machines' mechanical
    work less eq. 30's kinetic change is the friction's work (c0·ω²/2 + c1·ω³/3 + c2·ω⁴/4) / α from
    the stopped speed to the running one: a harder pull loses less to friction."""
    p, _ = plant
    e = p.engine
    al = Allocator(p, Limits(p, LimitParams()), AllocationParams(spin_down_kp_per_s=1e9))
    w_run, w_end = 200.0, AllocationParams().engine_stopped_rad_s

    def work(w):
        return e.friction_nm * w**2 / 2 + e.friction_nm_per_rad_s * w**3 / 3 + e.friction_nm_per_rad_s2 * w**4 / 4

    for omega_ring in (0.0, 150.0):
        for alpha in (60.0, 250.0):
            mechanical = al.event_energy_j(omega_ring, w_run, 0.0, electric=False, spin_down_accel=alpha)
            friction = mechanical - al.kinetic_change_j(omega_ring, w_run, w_end)
            assert friction == pytest.approx((work(w_run) - work(w_end)) / alpha, rel=1e-4)


def test_spin_down_is_the_least_energy_rate_within_mg1s_torque(plant):
    """The allocation's stop deceleration (``least_energy_spin_down``): the candidates' stops summed
    with ``event_energy_j`` over the ring and engine speeds of its grid; every slower candidate costs
    more, and every faster one asks MG1 for more torque than it has somewhere on the grid (MG1's
    torque (A·α + T_f)/(1+i) at its speed (1+i)·ω − i·ω4). A value in the parameters overrides it."""
    from hybrid_sim.control import allocation as alloc

    p, lim = plant
    al = Allocator(p, lim, AllocationParams())
    chosen = al.spin_down_accel_rad_s2
    assert chosen in alloc.SPIN_DOWN_CANDIDATES_RAD_S2
    g, e, kp = p.gear, p.engine, al.a.spin_down_kp_per_s
    w_crank = e.firing_speed_rad_s * al.a.crank_overshoot
    w4_max = p.mg1.max_speed_rad_s * LimitParams().mg1_speed_margin / g.i
    grid = [(s * w4_max, f * w_crank) for s in alloc.STOP_RING_SPEEDS for f in alloc.STOP_ENGINE_SPEEDS]

    def total(accel):
        return sum(al.event_energy_j(w4, w_run, al.engine_off_speed(w4), spin_down_accel=accel)
                   for w4, w_run in grid if w_run > al.engine_off_speed(w4))

    def mg1_exceeded(accel):
        for w4, w_run in grid:
            w_off = al.engine_off_speed(w4)
            for w in np.linspace(w_off + al.a.engine_stopped_rad_s, w_run, 400):
                m3 = (-al.j_carrier * min(accel, kp * (w - w_off)) + e.friction_torque_nm(w)) / (1 + g.i)
                if m3 < ck.mg_limits(lim.LK, ck.L_M1, float((1 + g.i) * w - g.i * w4))[0]:
                    return True
        return False

    best = total(chosen)
    assert not mg1_exceeded(chosen)
    for accel in alloc.SPIN_DOWN_CANDIDATES_RAD_S2:
        if accel < chosen:
            assert total(accel) > best
        elif accel > chosen:
            assert mg1_exceeded(accel)
    fixed = Allocator(p, lim, AllocationParams(spin_down_accel_rad_s2=120.0))
    assert fixed.spin_down_accel_rad_s2 == 120.0


@pytest.mark.parametrize("omega_ring", [0.0, 120.0, 300.0])
def test_event_losses_are_the_energies_less_the_kinetic_state_function(plant, omega_ring):
    """start_loss_j and stop_loss_j (the DP's event costs) are the events' energies less eq. 30's
    kinetic change, which cancels over a start and a stop at one ring speed; both are costs (> 0:
    friction's work and the machines' losses), less than the energies' magnitudes where the kinetic
    part is given back."""
    p, lim = plant
    al = Allocator(p, lim, AllocationParams())
    start, stop = al.start_loss_j(omega_ring), al.stop_loss_j(omega_ring)
    round_trip = al.start_energy_j(omega_ring) + al.stop_energy_j(omega_ring)
    assert start + stop == pytest.approx(round_trip, rel=1e-9)
    assert start > 0.0 and stop > 0.0
    assert start < al.start_energy_j(omega_ring) or stop < al.stop_energy_j(omega_ring)

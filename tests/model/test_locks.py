"""Locks as constraints with reactions (erratum 7): engine hold, sun lock, wheel brake; stick/slip events."""

import math

import pytest

from hybrid_sim.model import Command, Powertrain


def test_ev_launch_holds_the_engine_while_the_reaction_is_within_capacity(gen2):
    pt = Powertrain(gen2, dt_s=1e-3)
    pt.reset(speed_mps=0.0, soc=0.6)
    for _ in range(300):
        s = pt.advance(Command(0.0, 0.0, 150.0), 10)
        assert s.omega_engine == 0.0 and s.engine_held
        assert abs(s.engine_hold_reaction_nm) <= gen2.engine.hold_capacity_nm
        # MG1 free, turning backwards: ω3 = −i·ω4
        assert s.omega_mg1 == pytest.approx(-gen2.gear.i * s.omega_ring, rel=1e-12)
    assert s.speed_mps > 3.0
    # reaction from Gauss' principle: λ1 = −B·θ̈4 with θ̈4 = Q4 / C
    m = gen2.mass
    g = gen2.gear
    transaxle_nm = (1.0 - g.transaxle_mesh_efficiency) * abs(s.mg2_nm * g.mg2_ratio) + g.transaxle_spin_loss_nm_per_rad_s * s.omega_ring
    q4 = s.mg2_nm * g.mg2_ratio - gen2.vehicle.wheel_radius_m / g.final_ratio * gen2.vehicle.road_load_n(s.speed_mps) - transaxle_nm
    assert s.engine_hold_reaction_nm == pytest.approx(-m.b * q4 / m.c, rel=1e-9)


def test_engine_slips_when_the_hold_reaction_exceeds_capacity(make_params):
    p = make_params(**{"engine.hold_capacity_nm": 9.0})  # = kinetic friction at rest
    pt = Powertrain(p, dt_s=1e-3)
    pt.reset(speed_mps=0.0, soc=0.6)
    s = pt.step(Command(0.0, 0.0, 400.0))  # needs |λ1| = B·Q4/C ≈ 11 N·m > 9 N·m
    assert not s.engine_held
    s = pt.advance(Command(0.0, 0.0, 400.0), 100)
    assert s.omega_engine > 0.0  # dragged forward by the inertial coupling, against kinetic friction
    assert s.engine_nm == pytest.approx(-p.engine.friction_torque_nm(s.omega_engine), rel=1e-12)


def test_mg1_cranks_the_engine_which_fires_only_above_firing_speed(gen2):
    pt = Powertrain(gen2, dt_s=1e-3)
    pt.reset(speed_mps=15.0, soc=0.6)
    s = pt.advance(Command(50.0, 0.0, 0.0), 100)  # fuel asked for, engine at rest: it cannot start itself
    assert s.omega_engine == 0.0 and not s.engine_fuelled and s.fuel_g == 0.0
    while s.omega_engine < gen2.engine.firing_speed_rad_s:
        s = pt.advance(Command(50.0, 40.0, 0.0), 10)  # MG1 motors the sun: the carrier spins up
        assert not s.engine_fuelled or s.omega_engine >= gen2.engine.firing_speed_rad_s
        assert s.t_s < 5.0
    s = pt.advance(Command(50.0, -10.0, 0.0), 10)
    assert s.engine_fuelled and s.fuel_rate_g_per_s > 0.0


def test_engine_speed_returning_to_zero_sticks_with_no_chatter(gen2):
    pt = Powertrain(gen2, dt_s=1e-3)
    pt.reset(speed_mps=10.0, soc=0.6, omega_engine=30.0)
    history = [pt.advance(Command(0.0, 0.0, 0.0), 10) for _ in range(200)]
    stuck_from = next(k for k, s in enumerate(history) if s.engine_held)
    assert all(s.engine_held and s.omega_engine == 0.0 for s in history[stuck_from:])
    assert all(s.omega_engine > 0.0 for s in history[:stuck_from])


def test_one_way_clutch_forbids_negative_engine_speed(make_params):
    p = make_params(**{"engine.one_way_clutch": True})
    pt = Powertrain(p, dt_s=1e-3)
    pt.reset(speed_mps=5.0, soc=0.6)
    s = pt.advance(Command(0.0, -60.0, 0.0), 500)  # MG1 pushes the carrier backwards with 3.6 × 60 N·m
    assert s.omega_engine == 0.0 and s.engine_held
    assert s.engine_hold_reaction_nm > p.engine.hold_capacity_nm  # more than static friction could hold
    p2 = make_params()  # without the clutch the same command turns the engine backwards
    pt2 = Powertrain(p2, dt_s=1e-3)
    pt2.reset(speed_mps=5.0, soc=0.6)
    assert pt2.advance(Command(0.0, -60.0, 0.0), 500).omega_engine < 0.0


def test_sun_lock_keeps_mg1_at_rest_with_the_fixed_engine_ratio(gen2):
    i = gen2.gear.i
    pt = Powertrain(gen2, dt_s=1e-3)
    w4 = 30.0 / gen2.vehicle.wheel_radius_m * gen2.gear.final_ratio
    pt.reset(speed_mps=30.0, soc=0.7, omega_engine=i * w4 / (1 + i))
    for _ in range(200):
        s = pt.advance(Command(60.0, 0.0, 10.0, mg1_lock=True), 10)
        assert s.mg1_locked and s.engine_fuelled
        assert abs(s.omega_mg1) <= 1e-9
        assert s.omega_engine == pytest.approx(i * s.omega_ring / (1 + i), abs=1e-9)
    # the lock reacts the engine torque on the sun: quasi-static λ3 ≈ −M1/(1 + i)
    assert s.mg1_lock_reaction_nm == pytest.approx(-60.0 / (1 + i), rel=0.05)
    assert s.ledger["lock_friction_j"] == 0.0


def test_sun_lock_engaged_while_slipping_dissipates_then_sticks(gen2):
    pt = Powertrain(gen2, dt_s=1e-3)
    s = pt.reset(speed_mps=30.0, soc=0.7, omega_engine=150.0)
    assert s.omega_mg1 < -100.0
    for _ in range(500):
        s = pt.advance(Command(0.0, 0.0, 0.0, mg1_lock=True), 10)
        if s.mg1_locked:
            break
    assert s.mg1_locked and abs(s.omega_mg1) <= 1e-9
    assert s.ledger["lock_friction_j"] > 0.0
    assert s.ledger["residual_j"] == pytest.approx(0.0, abs=1e-6 * s.ledger["lock_friction_j"])


def test_brake_holds_the_car_on_a_ten_percent_grade(make_params):
    p = make_params(**{"vehicle.grade_rad": math.atan(0.10)})
    v = p.vehicle
    hold_nm = v.mass_kg * 9.80665 * math.sin(v.grade_rad) * v.wheel_radius_m
    pt = Powertrain(p, dt_s=1e-3)
    pt.reset(speed_mps=0.0, soc=0.6)
    for _ in range(100):
        s = pt.advance(Command(0.0, 0.0, 0.0, brake_nm=1.5 * hold_nm), 100)
        assert s.wheel_held and s.speed_mps == 0.0
    # the reaction at the wheels holds the grade force (rolling resistance is zero at rest)
    assert s.brake_reaction_nm == pytest.approx(hold_nm, rel=1e-9)  # pushes forward, against rolling back
    pt.reset(speed_mps=0.0, soc=0.6)
    s = pt.advance(Command(0.0, 0.0, 0.0, brake_nm=0.5 * hold_nm), 1000)
    assert not s.wheel_held and s.speed_mps < 0.0  # too little brake: it rolls back
    assert s.ledger["brake_j"] > 0.0


def test_braking_to_rest_sticks_exactly_and_stays(gen2):
    pt = Powertrain(gen2, dt_s=1e-3)
    pt.reset(speed_mps=5.0, soc=0.6)
    states = [pt.advance(Command(0.0, 0.0, 0.0, brake_nm=3000.0), 10) for _ in range(300)]
    stop = next(k for k, s in enumerate(states) if s.wheel_held)
    assert all(s.speed_mps == 0.0 and s.wheel_held for s in states[stop:])
    # stopping time of the brake + rolling resistance + drag: within the 10 ms of the first held sample
    assert 0.5 < states[stop].t_s < 1.0
    assert states[-1].ledger["residual_j"] == pytest.approx(0.0, abs=1e-6)


def test_rolling_resistance_holds_a_car_at_rest_against_a_small_push(gen2):
    pt = Powertrain(gen2, dt_s=1e-3)
    pt.reset(speed_mps=0.0, soc=0.6)
    v, g = gen2.vehicle, gen2.gear
    small_nm = 0.5 * v.rolling_force_n() * v.wheel_radius_m / g.final_ratio
    s = pt.advance(Command(0.0, 0.0, small_nm), 1000)
    assert s.wheel_held and s.speed_mps == 0.0
    s = pt.advance(Command(0.0, 0.0, 3.0 * small_nm), 1000)
    assert s.speed_mps > 0.0

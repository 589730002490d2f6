"""Energy conservation, steady cruise (factor 3 gone), coast-down vs solve_ivp, integrator order."""


import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hybrid_sim.model import Command, Powertrain, ledger_residual_rel

LOSSLESS = {
    "vehicle.rolling_coefficient": 0.0,
    "vehicle.air_density_kg_m3": 0.0,
    "vehicle.grade_rad": 0.0,
    "engine.friction_nm": 0.0,
    "engine.friction_nm_per_rad_s2": 0.0,
    "engine.hold_capacity_nm": 0.0,
    "gear.transaxle_mesh_efficiency": 1.0,
    "gear.transaxle_spin_loss_nm_per_rad_s": 0.0,
}


def test_lossless_random_torques_power_integral_equals_kinetic_energy_change(make_params):
    p = make_params(overrides=LOSSLESS)
    pt = Powertrain(p, dt_s=1e-3)
    s = pt.reset(speed_mps=15.0, soc=0.6, omega_engine=200.0)
    ke0 = pt.kinetic_energy_j(s.omega_engine, s.omega_ring)
    rng = np.random.default_rng(7)
    work_trapezoid = 0.0
    for _ in range(6000):  # 60 s, a new random command every 10 ms
        cmd = Command(float(rng.uniform(0, 90)), float(rng.uniform(-30, 30)), float(rng.uniform(-60, 60)))
        for _ in range(10):
            before = s
            s = pt.step(cmd)
            # the applied torques are constant over a step and the speeds affine in time: trapezoid is exact
            p0 = s.engine_nm * before.omega_engine + s.mg1_nm * before.omega_mg1 + s.mg2_nm * before.omega_mg2
            p1 = s.engine_nm * s.omega_engine + s.mg1_nm * s.omega_mg1 + s.mg2_nm * s.omega_mg2
            work_trapezoid += 0.5 * (p0 + p1) * pt.dt_s
    d_ke = pt.kinetic_energy_j(s.omega_engine, s.omega_ring) - ke0
    assert abs(d_ke) > 1e4  # the run does something
    assert work_trapezoid == pytest.approx(d_ke, rel=1e-6)
    ledger_work = s.ledger["engine_shaft_j"] + s.ledger["mg1_shaft_j"] + s.ledger["mg2_shaft_j"]
    assert ledger_work == pytest.approx(d_ke, rel=1e-9)


@pytest.mark.parametrize("speed_mps", [10.0, 25.0, 32.0])  # 35 m/s would need more than the battery's 21 kW
def test_steady_cruise_ring_torque_is_road_load_without_factor_three(make_params, speed_mps):
    gen2 = make_params(**{"gear.transaxle_mesh_efficiency": 1.0, "gear.transaxle_spin_loss_nm_per_rad_s": 0.0})
    v = gen2.vehicle
    it, r, k = gen2.gear.final_ratio, v.wheel_radius_m, gen2.gear.mg2_ratio
    road_load_n = v.rolling_coefficient * v.mass_kg * 9.80665 + 0.5 * v.air_density_kg_m3 * v.drag_coefficient * v.frontal_area_m2 * speed_mps**2
    ring_nm = r / it * road_load_n
    pt = Powertrain(gen2, dt_s=1e-3)
    pt.reset(speed_mps=speed_mps, soc=0.6)
    s = pt.advance(Command(0.0, 0.0, ring_nm / k), 5000)
    assert s.engine_held
    assert s.speed_mps == pytest.approx(speed_mps, rel=1e-9)
    # with the paper's factor 3 on drag the same torque decelerates the car measurably
    aero_n = 0.5 * v.air_density_kg_m3 * v.drag_coefficient * v.frontal_area_m2 * speed_mps**2
    assert 2.0 * aero_n * r / it > 1.0  # N·m missing with the factor 3: not negligible


def test_coast_down_from_100_kmh_matches_solve_ivp(gen2):
    v, g, m = gen2.vehicle, gen2.gear, gen2.mass
    it, r = g.final_ratio, v.wheel_radius_m
    w0 = 100 / 3.6 / r * it

    def ring_accel(_t, y):
        speed = y[0] / it * r
        force = v.rolling_coefficient * v.mass_kg * 9.80665 + 0.5 * v.air_density_kg_m3 * v.drag_coefficient * v.frontal_area_m2 * speed * abs(speed)
        spin_nm = g.transaxle_spin_loss_nm_per_rad_s * y[0]  # transaxle drag at the ring (no machine torque: no mesh loss)
        return [(-(r / it) * force - spin_nm) / m.c]  # engine held: ω1 = 0, C·θ̈4 = Q4

    times = [5.0, 15.0, 30.0]
    ref = solve_ivp(ring_accel, (0, 30.0), [w0], t_eval=times, rtol=1e-12, atol=1e-12, method="DOP853")
    pt = Powertrain(gen2, dt_s=1e-3)
    s = pt.reset(speed_mps=100 / 3.6, soc=0.6)
    got = []
    for t_end in times:
        s = pt.advance(Command(0.0, 0.0, 0.0), int(round((t_end - s.t_s) / 1e-3)))
        assert s.engine_held
        got.append(s.omega_ring)
    np.testing.assert_allclose(got, ref.y[0], rtol=1e-6)
    assert got[-1] < 0.8 * w0  # it really decelerated


def _smooth_run(params, dt_s, t_end=4.0):
    pt = Powertrain(params, dt_s=dt_s)
    pt.reset(speed_mps=30.0, soc=0.6, omega_engine=250.0)
    s = pt.advance(Command(60.0, -16.0, 0.0), int(round(t_end / dt_s)))
    assert not s.clamped and s.engine_fuelled  # smooth: no limit or event inside the run
    return np.array([s.omega_engine, s.omega_ring])


def test_integration_error_shrinks_at_fourth_order(make_params):
    # a dense atmosphere makes the drag nonlinearity strong enough to measure the truncation error
    p = make_params(**{"vehicle.air_density_kg_m3": 60.0})
    ref = _smooth_run(p, 1e-3)
    errors = [np.max(np.abs(_smooth_run(p, dt) - ref)) for dt in (0.04, 0.02, 0.01)]
    assert errors[-1] > 1e-11  # above round-off
    for coarse, fine in zip(errors, errors[1:]):
        assert 14.0 < coarse / fine < 18.0  # 2**4 = 16 for RK4


def test_fuelled_engine_spins_up_and_burns_fuel(gen2):
    pt = Powertrain(gen2, dt_s=1e-3)
    pt.reset(speed_mps=15.0, soc=0.6, omega_engine=200.0)
    s = pt.advance(Command(60.0, -10.0, 0.0), 2000)
    assert s.engine_fuelled
    assert s.fuel_g > 0.0
    expected_rate = gen2.engine.fuel_rate_g_per_s(s.omega_engine, 60.0)
    assert s.fuel_rate_g_per_s == pytest.approx(expected_rate, rel=1e-12)
    assert ledger_residual_rel(s.ledger) < 1e-9


@pytest.mark.parametrize(
    "speed_mps, omega_engine, cmd",
    [
        (10.0, 200.0, Command(50.0, -15.0, 30.0)),
        (25.0, 0.0, Command(0.0, 0.0, -40.0, brake_nm=500.0)),
        (5.0, 40.0, Command(0.0, 20.0, 60.0, mg1_lock=True)),
        (-3.0, 0.0, Command(0.0, 0.0, -80.0)),
    ],
)
def test_inlined_rates_agree_with_generalized_forces_of_eq_28(gen2, speed_mps, omega_engine, cmd):
    """kernel.rates inlines eq. (28) with per-interval constants; kernel.solve uses
    generalized_forces: both must give the same accelerations."""
    from hybrid_sim.model import kernel

    pt = Powertrain(gen2, dt_s=1e-3)
    pt.reset(speed_mps=speed_mps, soc=0.6, omega_engine=omega_engine)
    P, S, eng_w, eng_t, ocv_s, ocv_v, Y, dirs, _, wk, c, out = pt.kernel_arrays()
    y = Y[0]
    fuelled, _ = kernel.applied_torques(P, eng_w, eng_t, y, False, cmd.engine_nm, cmd.mg1_nm, cmd.mg2_nm, cmd.brake_nm, out)
    engine_nm, mg1_nm, mg2_nm, brake_nm = out[0], out[1], out[2], out[3]
    cap_w = kernel.wheel_capacity(P, brake_nm)
    mask = kernel.resolve_contacts(P, S, y, dirs, engine_nm, mg1_nm, mg2_nm, fuelled, cmd.mg1_lock, cap_w, out)
    kernel.interval_constants(P, S, ocv_s, ocv_v, y, dirs, engine_nm, mg1_nm, mg2_nm, brake_nm, fuelled,
                              cmd.mg1_lock, cap_w, mask, -1.0, -1.0, c)
    a1, a4 = kernel.solve(P, S, y, dirs, engine_nm, mg1_nm, mg2_nm, fuelled, cmd.mg1_lock, cap_w, mask, out)
    got = wk
    kernel.rates(P, c, y[2], y[3], got, 0, (-1, -1, -1, -1, -1, -1), False)
    assert abs(a1) + abs(a4) > 0.0  # something accelerates in each case
    assert got[0] == pytest.approx(a1, rel=1e-12, abs=1e-12)
    assert got[1] == pytest.approx(a4, rel=1e-12, abs=1e-12)

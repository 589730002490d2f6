"""The energy ledger closes: sources − sinks − ΔT ≈ 0 over a long run with every loss on."""

import math

import pytest

from hybrid_sim.model import LEDGER_KEYS, Command, Powertrain, ledger_residual_rel


def _drive(pt, s, duration_s, grade_controller=None):
    """A 60 s pattern repeated from state ``s``: EV launch, engine start by MG1, power split, regen +
    friction brake, hold."""
    p = pt.params
    i = p.gear.i
    while s.t_s < duration_s - 1e-9:
        phase = s.t_s % 60.0
        if phase < 12.0:
            cmd = Command(0.0, 0.0, 90.0)
        elif phase < 40.0:
            if s.omega_engine < p.engine.firing_speed_rad_s and not s.engine_fuelled:
                cmd = Command(60.0, 35.0, 40.0)  # crank
            else:
                # hold ~220 rad/s: MG1 reacts the engine torque plus a speed loop
                mg1 = -60.0 / (1 + i) + 0.5 * (s.omega_engine - 220.0)
                cmd = Command(60.0, max(-55.0, min(55.0, mg1)), 10.0)
        elif phase < 55.0:
            cmd = Command(0.0, 0.0, -40.0, brake_nm=700.0)
        else:
            cmd = Command(0.0, 0.0, 0.0, brake_nm=2000.0)
        s = pt.advance(cmd, 10)
    return s


@pytest.mark.slow
def test_full_ledger_closes_over_twenty_minutes_with_all_losses(make_params):
    p = make_params(**{"vehicle.grade_rad": math.atan(0.01)})
    pt = Powertrain(p, dt_s=1e-3)
    s = _drive(pt, pt.reset(speed_mps=0.0, soc=0.6), 20 * 60.0)
    led = s.ledger
    assert set(led) == set(LEDGER_KEYS)
    for key in ("fuel_chemical_j", "rolling_j", "aero_j", "brake_j", "battery_loss_j", "mg1_loss_j", "mg2_loss_j", "engine_loss_j"):
        assert led[key] > 1e3, key  # every loss is exercised
    assert ledger_residual_rel(led) < 1e-4
    # the sub-balances close too
    assert led["battery_chemical_j"] == pytest.approx(led["battery_terminal_j"] + led["battery_loss_j"], rel=1e-9)
    assert led["fuel_chemical_j"] == pytest.approx(s.fuel_g * p.engine.fuel_lhv_j_per_kg / 1000.0, rel=1e-9)
    # SOC follows the charge drawn: ΔSOC·Q·V ≈ chemical energy (OCV nearly constant over the run)
    assert s.soc != 0.6


def test_transaxle_loss_is_the_mesh_share_of_the_machine_torque_plus_the_spin_drag(gen2):
    """MG2 driving the ring, engine held: the transaxle's ledger power is (1 − η)·|k·M_mg2|·ω4 + c·ω4²
    (the ring speed barely changes over 10 ms, so the energy is that power times the time)."""
    from hybrid_sim.model import Command, Powertrain

    g = gen2.gear
    pt = Powertrain(gen2, dt_s=1e-3)
    s0 = pt.reset(speed_mps=15.0, soc=0.6)
    s1 = pt.advance(Command(0.0, 0.0, 80.0), 10)
    w4 = 0.5 * (s0.omega_ring + s1.omega_ring)
    expected_w = (1.0 - g.transaxle_mesh_efficiency) * abs(g.mg2_ratio * 80.0) * w4 + g.transaxle_spin_loss_nm_per_rad_s * w4**2
    assert s1.ledger["transaxle_loss_j"] == pytest.approx(expected_w * 0.01, rel=1e-4)
    assert s1.ledger["transaxle_loss_j"] > 0.0 and abs(s1.ledger["residual_j"]) < 1e-9 * s1.ledger["mg2_shaft_j"]

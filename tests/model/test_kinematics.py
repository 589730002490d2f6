"""Willis relations, eq. (1)-(6), and the paper's worked example (erratum 5)."""

import numpy as np
import pytest

from hybrid_sim.model import Command, GearSet, Powertrain


def test_paper_worked_example_gear_set_turns_as_a_block(gen2):
    # i = z4/z3 = 2.3 for the paper's example; carrier and ring at one speed ⇒ the sun and the
    # pinions turn with them, eq. (4) and (6) (here at Gen 2's i = 2.6)
    assert GearSet(10, 5, 23, 0, 0, 0, 0, 0, 0, 1.0, 1.0).i == pytest.approx(2.3, abs=0)
    g = gen2.gear
    s = Powertrain(gen2, dt_s=1e-3).reset(speed_mps=150.0 / g.final_ratio * gen2.vehicle.wheel_radius_m,
                                          omega_engine=150.0)
    assert s.omega_ring == pytest.approx(150.0, rel=1e-12)
    assert s.omega_mg1 == pytest.approx(150.0, rel=1e-12)
    assert s.omega_planet == pytest.approx(150.0, rel=1e-12)


def test_ev_launch_kinematics_mg1_turns_backwards(gen2):
    # engine stopped: ω3 = −i·ω4
    s = Powertrain(gen2, dt_s=1e-3).reset(speed_mps=10.0)
    assert s.omega_mg1 == pytest.approx(-2.6 * s.omega_ring, rel=1e-15)


def test_willis_relations_hold_at_every_step(gen2):
    g = gen2.gear
    z2, z3, z4 = g.planet_teeth, g.sun_teeth, g.ring_teeth
    pt = Powertrain(gen2, dt_s=1e-3)
    pt.reset(speed_mps=10.0, soc=0.6, omega_engine=150.0)
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(3000):
        cmd = Command(float(rng.uniform(0, 80)), float(rng.uniform(-40, 40)), float(rng.uniform(-100, 100)))
        s = pt.step(cmd)
        w1, w2, w3, w4 = s.omega_engine, s.omega_planet, s.omega_mg1, s.omega_ring
        # eq. (1) multiplied out: z3(ω3 − ω1) = −z2(ω2 − ω1) and z2(ω2 − ω1) = z4(ω4 − ω1)
        worst = max(worst, abs(z3 * (w3 - w1) + z2 * (w2 - w1)) / z3, abs(z2 * (w2 - w1) - z4 * (w4 - w1)) / z2)
        assert s.omega_mg2 == pytest.approx(g.mg2_ratio * w4, rel=1e-15)
        assert s.omega_wheel == pytest.approx(w4 / g.final_ratio, rel=1e-15)
    assert worst <= 1e-9

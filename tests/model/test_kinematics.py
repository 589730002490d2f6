"""Willis relations, eq. (1)-(6), and the paper's worked example (erratum 5)."""

import numpy as np
import pytest

from hybrid_sim.model import Command, GearSet, Powertrain


def test_paper_worked_example_gear_set_turns_as_a_block():
    # i = 2.3, ω1 = ω4 = 150 rad/s ⇒ ω3 = 150 rad/s
    gear = GearSet(10, 5, 23, 0, 0, 0, 0, 0, 0, 1.0, 1.0)
    assert gear.i == pytest.approx(2.3, abs=0)
    assert gear.omega_sun(150.0, 150.0) == pytest.approx(150.0, abs=1e-12)
    assert gear.omega_planet(150.0, 150.0) == pytest.approx(150.0, abs=1e-12)


def test_ev_launch_kinematics_mg1_turns_backwards(gen2):
    # engine stopped: ω3 = −i·ω4
    assert gen2.gear.omega_sun(0.0, 100.0) == pytest.approx(-2.6 * 100.0, rel=1e-15)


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

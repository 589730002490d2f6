"""Strategies against the one-way contract: each returns an EngineSetpoint from the observation
(rule, A-ECMS, DP replay); the allocation takes it as an argument. Steady-state answers only."""

from __future__ import annotations


from dataclasses import replace

import numpy as np
import pytest

from hybrid_sim.control.controller import ControlError, Controller, ControllerSettings, equivalent_mass_kg
from hybrid_sim.control.ecms import EcmsStrategy
from hybrid_sim.control.energy import EnergyParams, RuleStrategy
from hybrid_sim.control.limits import LimitParams, Limits
from hybrid_sim.control.observation import Observation
from hybrid_sim.control import kernel as ck
from hybrid_sim.control.regimes import Regime
from hybrid_sim.control.replay import CRANK_LEAD_S, DpReplayStrategy
from hybrid_sim.cycles import load_cycle
from strategy_calls import dp_setpoint, engine_wanted, learn_recovery, operating_point, power_request_w, soc_target_at

pytestmark = pytest.mark.filterwarnings("ignore::hybrid_sim.model.params.ParameterWarning")  # plausibility notes
from hybrid_sim.model import load_params  # noqa: E402

DT = 0.01


def equivalence_factor(st: EcmsStrategy, obs: Observation) -> float:
    """The adapted equivalence factor at ``obs`` (kernel.ecms_equivalence)."""
    return ck.ecms_equivalence(st.SK, st.SX, st.EK, st.EX, obs.t_s, obs.speed_mps, obs.soc)


def decide(st: EcmsStrategy, obs: Observation, wheel_nm: float):
    """(engine on is cheaper, ω, T of the best running point, cost off − cost on in W) at the adapted
    equivalence factor (kernel.ecms_compare)."""
    return ck.ecms_compare(st.lim.LK, st.EK, equivalence_factor(st, obs), obs.omega_mg2, obs.soc, wheel_nm)


@pytest.fixture(scope="module", params=["prius_gen2", "prius_gen4"])
def plant(request):
    p = load_params(request.param)
    return p, Limits(p, LimitParams())


def obs_at(p, v_mps, omega_engine=0.0, soc=0.6, t_s=0.0):
    g = p.gear
    w4 = v_mps / p.vehicle.wheel_radius_m * g.final_ratio
    w2, w3 = omega_engine * (1.0 - g.i24) + g.i24 * w4, omega_engine * (1.0 + g.i) - g.i * w4  # eq. (6), (4)
    return Observation(int(t_s * 1e9), omega_engine, w2, w3, w4 * g.mg2_ratio, w4 / g.final_ratio, 0.0, 0.0, 0.0, 0.0, v_mps, soc, 201.6, 0.0)


def braking_energy_j(p, m_eq: float, v: float, decel: float) -> float:
    """A stop from v at ``decel``: kinetic energy less the road-load work ∫F(u)·u du / a, with the
    coast-down force F = rolling + grade + B·u (the transaxle's spin drag at the wheels) + aero."""
    veh, g = p.vehicle, p.gear
    f0 = veh.rolling_force_n() + veh.grade_force_n()
    b = g.transaxle_spin_loss_nm_per_rad_s * (g.final_ratio / veh.wheel_radius_m) ** 2
    c = 0.5 * veh.air_density_kg_m3 * veh.drag_coefficient * veh.frontal_area_m2
    return max(0.0, 0.5 * m_eq * v * v - (f0 * v**2 / 2 + b * v**3 / 3 + c * v**4 / 4) / decel)


def test_soc_target_leaves_room_for_what_a_stop_brings_back_and_learns_the_share(plant):
    p, lim = plant
    prm = EnergyParams()
    m_eq = equivalent_mass_kg(p)
    st = RuleStrategy(p, lim, prm, mass_eq_kg=m_eq, dt_s=DT)
    assert soc_target_at(st, 0.0) == pytest.approx(0.60)
    v = 20.0
    j_per_soc = p.battery.capacity_c * p.battery.ocv_v(0.60)
    w20 = braking_energy_j(p, m_eq, v, prm.stop_deceleration_mps2)
    assert 0.0 < w20 < 0.5 * m_eq * v * v  # the road takes part of the kinetic energy
    assert soc_target_at(st, v) == pytest.approx(0.60 - prm.braking_recovery_fraction * w20 / j_per_soc)
    # the drop grows less than v² at speed: aerodynamic drag takes a larger share of a faster stop
    w35 = braking_energy_j(p, m_eq, 35.0, prm.stop_deceleration_mps2)
    assert (0.60 - soc_target_at(st, 35.0)) / (0.60 - soc_target_at(st, v)) == pytest.approx(w35 / w20)
    assert w35 / w20 < (35.0 / v) ** 2
    # a braking from 20 m/s to 5 m/s that gave back 0.03 SOC: the share moves toward what it measured
    measured = 0.03 * j_per_soc / (w20 - braking_energy_j(p, m_eq, 5.0, prm.stop_deceleration_mps2))
    learn_recovery(st, obs_at(p, v, soc=0.55), 1000.0)
    learn_recovery(st, obs_at(p, 19.0, soc=0.55), -20000.0)
    learn_recovery(st, obs_at(p, 5.0, soc=0.58), -5000.0)
    learn_recovery(st, obs_at(p, 5.0, soc=0.58), 1000.0)
    want = prm.braking_recovery_fraction + prm.recovery_learning_rate * (measured - prm.braking_recovery_fraction)
    assert st.SX[ck.SX_RECOVERY] == pytest.approx(want, rel=1e-6)


def test_soc_target_leaves_room_for_the_traces_next_stop_at_its_own_deceleration(plant):
    """A trace that cruises at 25 m/s and stops at a uniform 0.8 m/s², then at 1.5 m/s²: the
    deceleration whose braking-energy model gives each stop's braking energy is that stop's own
    (the braking takes KE − R(v0)/a exactly when the wheel power stays negative); the target leaves
    room for the next stop, and past the last stop for the assumed one."""
    from hybrid_sim.cycles import Cycle

    p, lim = plant
    prm = EnergyParams()
    m_eq = equivalent_mass_kg(p)
    v0 = 25.0
    t1, t2 = v0 / 0.8, v0 / 1.5
    s1, s2 = np.linspace(0.0, t1, 401), np.linspace(0.0, t2, 401)
    t = np.concatenate([[0.0], 30.0 + s1, [100.0, 120.0], 130.0 + s2, [200.0]])
    v = np.concatenate([[v0], v0 - 0.8 * s1, [0.0, v0], v0 - 1.5 * s2, [0.0]])
    cycle = Cycle("two stops", t, np.maximum(v, 0.0))
    st = RuleStrategy(p, lim, prm, mass_eq_kg=m_eq, dt_s=DT, cycle=cycle)
    ends, decels = st.stops(cycle)
    assert ends == pytest.approx((30.0 + t1, 130.0 + t2))
    assert decels == pytest.approx((0.8, 1.5), rel=1e-3)
    j_per_soc = p.battery.capacity_c * p.battery.ocv_v(0.60)
    expected = {10.0: decels[0], 120.0: decels[1], 190.0: prm.stop_deceleration_mps2}
    for t_s, decel in expected.items():
        power_request_w(st, obs_at(p, v0, soc=0.6, t_s=t_s), 1000.0)
        want = 0.60 - prm.braking_recovery_fraction * braking_energy_j(p, m_eq, v0, decel) / j_per_soc
        assert soc_target_at(st, v0) == pytest.approx(want, rel=1e-9), t_s
    # a later, harder stop leaves more room: the road takes less of its kinetic energy
    assert braking_energy_j(p, m_eq, v0, 1.5) > braking_energy_j(p, m_eq, v0, 0.8)
    # without the preview the assumed deceleration holds everywhere
    off = RuleStrategy(p, lim, replace(prm, stop_preview=False), mass_eq_kg=m_eq, dt_s=DT, cycle=cycle)
    power_request_w(off, obs_at(p, v0, soc=0.6, t_s=10.0), 1000.0)
    assert soc_target_at(off, v0) == pytest.approx(
        0.60 - prm.braking_recovery_fraction * braking_energy_j(p, m_eq, v0, prm.stop_deceleration_mps2) / j_per_soc)


def test_ecms_without_a_plan_shares_the_rule_strategys_soc_target_with_its_stop_preview(plant):
    """Without the SOC plan, ECMS's SOC target follows the trace's next stop as the rule strategy's
    does: at every time of UDDS, after each strategy's own call for that period, the same
    deceleration and target."""
    p, lim = plant
    cycle = load_cycle("udds")
    rule = Controller(p, cycle, ControllerSettings(energy=EnergyParams(strategy="rule"))).strategy
    ecms = Controller(p, cycle, ControllerSettings(energy=EnergyParams(strategy="ecms", ecms_soc_plan=False))).strategy
    decels = set()
    for t_s in (0.0, 20.0, 100.0, 180.0, 400.0, 800.0, 1360.0, 1369.0):
        v = cycle.speed_at(t_s)
        o = obs_at(p, v, soc=0.6, t_s=t_s)
        power_request_w(rule, o, 0.0)
        engine_wanted(ecms, o, 0.0, False)
        assert ecms.SX[ck.SX_STOP_DECEL] == rule.SX[ck.SX_STOP_DECEL], t_s
        assert soc_target_at(ecms, 20.0) == soc_target_at(rule, 20.0)
        assert ck.ecms_soc_target(ecms.SK, ecms.SX, ecms.EK, t_s, 20.0) == soc_target_at(rule, 20.0)
        decels.add(float(ecms.SX[ck.SX_STOP_DECEL]))
    assert len(decels) > 3  # the stops differ, and the target follows them


def test_ecms_soc_plan_balances_the_trace_and_is_the_target(plant):
    """The plan: the steady-state ECMS over the trace at a constant factor; its end SOC rises with
    the factor, the strategy's factor s0 ends it at its start (within the bisection's step), and the
    SOC target is the target at rest plus the plan's change; a reverse manoeuvre, which no factor
    balances, has no plan and keeps the nominal factor and the rule's target."""
    p, lim = plant
    cycle = load_cycle("udds")
    st = Controller(p, cycle, ControllerSettings(energy=EnergyParams(strategy="ecms"))).strategy
    ek = st.EK.copy()
    s0 = float(st.EK[ck.E_S0])
    ends = [ck.ecms_plan(lim.LK, ek, s, 0.6) for s in (0.9 * s0, s0 - 1e-3, s0 + 1e-3, 1.1 * s0)]
    assert ends[0] < -0.02 and ends[1] < 0.0 < ends[2] and ends[3] > 0.02, ends
    assert abs(ck.ecms_plan(lim.LK, ek, s0, 0.6)) < 0.01
    b, n = int(st.EK[ck.E_PLAN]), len(cycle.time_s)
    plan = st.EK[b:b + n]
    assert plan[0] == 0.0 and np.ptp(plan) > 0.03  # the plan uses the battery
    for t_s in (0.0, 100.0, 333.5, 1369.0):
        want = 0.6 + np.interp(t_s, cycle.time_s, plan)
        assert ck.ecms_soc_target(st.SK, st.SX, st.EK, t_s, 10.0) == pytest.approx(want, abs=1e-12)
    assert equivalence_factor(st, obs_at(p, 0.0, soc=0.6, t_s=0.0)) == pytest.approx(s0)
    rev = Controller(p, load_cycle("reverse"), ControllerSettings(energy=EnergyParams(strategy="ecms"))).strategy
    assert rev.EK[ck.E_PLAN] == 0.0 and rev.EK[ck.E_S0] == EnergyParams().equivalence_factor


def charge_w(st: RuleStrategy, soc: float) -> float:
    """The SOC controller's charge power with the car at rest, W."""
    return ck.charge_power(st.SK, st.SX, soc, 0.0)


def test_soc_controller_integrates_the_error_and_does_not_wind_up(plant):
    p, lim = plant
    prm = EnergyParams()
    st = RuleStrategy(p, lim, prm, mass_eq_kg=equivalent_mass_kg(p), dt_s=DT)
    assert charge_w(st, 0.59) == pytest.approx(prm.soc_gain_w * 0.01)  # proportional at first
    wheel = 0.0
    for _ in range(100):  # 1 s at 0.01 below the target, car at rest
        power_request_w(st, obs_at(p, 0.0, soc=0.59), wheel)
    assert charge_w(st, 0.59) == pytest.approx(prm.soc_gain_w * 0.01 * (1.0 + 1.0 / prm.soc_integral_time_s), rel=1e-6)
    for _ in range(200000):  # far longer than the limit needs: the integral is held at the limit
        power_request_w(st, obs_at(p, 0.0, soc=0.50), wheel)
    assert charge_w(st, 0.60) == pytest.approx(prm.charge_power_max_w)
    for _ in range(100):  # back at the target: the integral was held at the limit, not beyond it,
        power_request_w(st, obs_at(p, 0.0, soc=0.60), wheel)  # so an error the other way acts at once
    assert charge_w(st, 0.60) == pytest.approx(prm.charge_power_max_w)
    assert charge_w(st, 0.61) == pytest.approx(prm.charge_power_max_w - prm.soc_gain_w * 0.01, rel=1e-3)


def test_the_supervisors_request_starts_at_the_start_power_at_the_target_and_at_any_demand_at_the_low_soc_start(plant):
    """The request the supervisor reads: wheel power × (1 + margin) + aux + P_start × (target − SOC)
    / (target − soc_start) within ± the charge-power limit; the engine's own request carries the SOC
    controller's charge power."""
    from hybrid_sim.control.supervisor import SupervisorParams

    p, lim = plant
    prm, sv = EnergyParams(), SupervisorParams()
    aux = p.battery.aux_load_w
    wheel = 5000.0
    drive = wheel * (1.0 + prm.drivetrain_loss_fraction) + aux
    cap = prm.charge_power_max_w  # the term is held within the SOC controller's limit
    for soc, term in ((0.60, 0.0), (0.55, 0.5 * sv.engine_start_power_w), (sv.soc_start, min(cap, sv.engine_start_power_w)),
                      (0.65, -0.5 * sv.engine_start_power_w), (0.40, cap), (0.80, -cap)):
        st = RuleStrategy(p, lim, prm, mass_eq_kg=equivalent_mass_kg(p), dt_s=DT, supervisor=sv)
        assert power_request_w(st, obs_at(p, 0.0, soc=soc), wheel) == pytest.approx(drive + term), soc
        assert st.SX[ck.SX_REQUEST] == pytest.approx(drive + charge_w(st, soc), rel=1e-12)
    # another supervisor's thresholds are read: half the start power, half the term
    half = replace(sv, engine_start_power_w=0.5 * sv.engine_start_power_w)
    st = RuleStrategy(p, lim, prm, mass_eq_kg=equivalent_mass_kg(p), dt_s=DT, supervisor=half)
    assert power_request_w(st, obs_at(p, 0.0, soc=0.55), wheel) == pytest.approx(drive + 0.25 * sv.engine_start_power_w)


def test_system_speed_is_never_worse_than_the_engine_alone_line(plant):
    p, lim = plant
    prm = EnergyParams()
    st = RuleStrategy(p, lim, prm, mass_eq_kg=equivalent_mass_kg(p), dt_s=DT)
    for v, power in ((8.0, 8000.0), (20.0, 15000.0), (30.0, 20000.0), (36.0, 25000.0)):
        w_r = v / p.vehicle.wheel_radius_m * p.gear.final_ratio
        ring = (p.vehicle.road_load_n(v) * p.vehicle.wheel_radius_m) / p.gear.final_ratio
        sp = operating_point(st, power, w_r, ring)
        lo, hi = ck.engine_speed_window(lim.LK, w_r)
        w_line = min(max(ck.line_speed(lim.LK, st.SK, power), lo), hi)
        c_sys = ck.system_cost(lim.LK, prm.equivalence_factor, sp.speed_rad_s, sp.torque_nm, w_r, ring)
        c_line = ck.system_cost(lim.LK, prm.equivalence_factor, w_line, power / w_line, w_r, ring)
        assert c_sys <= c_line + 1e-9
        assert sp.speed_rad_s * sp.torque_nm == pytest.approx(power, rel=1e-9)


def test_ecms_runs_the_engine_when_the_battery_is_low_and_not_when_it_is_high(plant):
    p, lim = plant
    st = EcmsStrategy(p, lim, EnergyParams(strategy="ecms"), mass_eq_kg=equivalent_mass_kg(p), dt_s=DT)
    v = 12.0
    wheel = p.vehicle.road_load_n(v) * p.vehicle.wheel_radius_m  # cruising at 43 km/h
    low = decide(st, obs_at(p, v, soc=p.battery.soc_min + 0.06), wheel)
    high = decide(st, obs_at(p, v, soc=p.battery.soc_max - 0.02), wheel)
    assert low[0] and low[1] * low[2] > 0.0
    assert not high[0]
    assert equivalence_factor(st, obs_at(p, v, soc=0.5)) > equivalence_factor(st, obs_at(p, v, soc=0.7))


def test_ecms_equivalence_factor_is_proportional_integral_on_the_soc_error(plant):
    """s = s0 · (1 + k · (e + ∫e dt / T_i)), e = SOC_target(v) − SOC: the integral advances by e·dt
    each period, its share held within ±cap; with T_i = 0 the factor is proportional only."""
    p, lim = plant
    prm = EnergyParams(strategy="ecms")
    st = EcmsStrategy(p, lim, prm, mass_eq_kg=equivalent_mass_kg(p), dt_s=DT)
    v, soc = 0.0, 0.58
    o = obs_at(p, v, soc=soc)
    e = soc_target_at(st, v) - soc
    assert e == pytest.approx(0.02)
    assert equivalence_factor(st, o) == pytest.approx(prm.equivalence_factor * (1.0 + prm.ecms_soc_gain * e))
    for k in range(1, 4):
        power_request_w(st, o, 0.0)
        assert st.EX[ck.EX_INTEGRAL] == pytest.approx(k * e * DT, rel=1e-12)
    i_share = st.EX[ck.EX_INTEGRAL] / prm.ecms_soc_integral_time_s
    assert equivalence_factor(st, o) == pytest.approx(prm.equivalence_factor * (1.0 + prm.ecms_soc_gain * (e + i_share)))
    bound = prm.ecms_soc_integral_cap * prm.ecms_soc_integral_time_s
    st.EX[ck.EX_INTEGRAL] = bound - 1e-6
    power_request_w(st, o, 0.0)
    assert st.EX[ck.EX_INTEGRAL] == bound
    power_request_w(st, obs_at(p, v, soc=0.9), 0.0)  # above the target: the integral comes back down
    assert st.EX[ck.EX_INTEGRAL] == pytest.approx(bound - 0.3 * DT)
    plain = EcmsStrategy(p, lim, EnergyParams(strategy="ecms", ecms_soc_integral_time_s=0.0), mass_eq_kg=equivalent_mass_kg(p),
                         dt_s=DT)
    power_request_w(plain, o, 0.0)
    assert plain.EX[ck.EX_INTEGRAL] == 0.0
    assert equivalence_factor(plain, o) == pytest.approx(prm.equivalence_factor * (1.0 + prm.ecms_soc_gain * e))


def test_dp_replay_follows_the_trajectory_with_the_crank_lead(plant):
    p, lim = plant
    t = np.arange(0.0, 11.0)
    on = (t >= 5.0) & (t < 8.0)
    traj = {"t_s": t, "engine_on": on.astype(float), "engine_speed_rad_s": np.where(on, 200.0, 0.0),
            "engine_torque_nm": np.where(on, 60.0, 0.0), "soc": np.full(t.size, 0.6)}
    st = DpReplayStrategy(p, lim, EnergyParams(strategy="dp"), traj, mass_eq_kg=equivalent_mass_kg(p), dt_s=DT)
    assert not engine_wanted(st, obs_at(p, 10.0, t_s=4.0), 100.0, False)
    assert engine_wanted(st, obs_at(p, 10.0, t_s=5.0 - CRANK_LEAD_S + 0.01), 100.0, False)
    assert engine_wanted(st, obs_at(p, 10.0, 200.0, t_s=7.5), 100.0, True)
    assert not engine_wanted(st, obs_at(p, 10.0, 200.0, t_s=8.2), 100.0, True)
    sp = dp_setpoint(st, Regime.POWER_SPLIT, obs_at(p, 10.0, 200.0, t_s=6.0), 100.0)
    assert sp.speed_rad_s == pytest.approx(200.0) and sp.torque_nm == pytest.approx(60.0)  # SOC on the reference


def test_unknown_strategy_and_dp_without_trajectory_are_one_line_errors():
    p = load_params("prius_gen2")
    c = load_cycle("udds")
    with pytest.raises(ControlError, match="strategy must be one of rule, ecms, dp"):
        Controller(p, c, ControllerSettings(energy=EnergyParams(strategy="fuzzy")))
    with pytest.raises(ControlError, match="needs an optimal trajectory"):
        Controller(p, c, ControllerSettings(energy=EnergyParams(strategy="dp")))


def test_ecms_costs_the_batterys_chemical_power(plant):
    from hybrid_sim.control import kernel as ck

    p, lim = plant
    st = EcmsStrategy(p, lim, EnergyParams(strategy="ecms"), mass_eq_kg=equivalent_mass_kg(p), dt_s=DT)
    b, soc = p.battery, 0.55
    for bus in (-20000.0, -3000.0, 0.0, 3000.0, 20000.0):
        chem = ck.ecms_chemical_w(st.EK, b.ocv_v(soc), bus)
        assert chem == pytest.approx(b.ocv_v(soc) * b.current_a(soc, bus), rel=1e-12, abs=1e-9)
        assert chem >= bus  # the I²R loss: more drawn from the SOC, less stored


def test_ecms_starts_the_engine_only_where_the_start_pays_for_itself(plant):
    """Without a preview the start's battery energy is spread over the minimum run: a start wants
    the instant's margin above the hysteresis plus s × E_start / min_dwell; a running engine stays
    on down to −hysteresis."""
    from hybrid_sim.control.allocation import AllocationParams, Allocator
    from hybrid_sim.control.supervisor import SupervisorParams

    p, lim = plant
    ctrl = Controller(p, load_cycle("udds"), ControllerSettings(energy=EnergyParams(strategy="ecms", ecms_preview_s=0.0)))
    st = ctrl.strategy
    start_j = Allocator(p, lim, AllocationParams()).start_energy_j()
    assert st.EK[ck.E_START_COST] == pytest.approx(start_j) and 2000.0 < start_j < 10000.0
    min_run = SupervisorParams().min_dwell_s
    assert st.EK[ck.E_MIN_RUN] == min_run
    v, soc = 12.0, 0.6
    o = obs_at(p, v, soc=soc)
    s = equivalence_factor(st, o)
    m = st.p.ecms_switch_margin_w
    for instant in (-0.5 * m, m + 0.5 * s * start_j / min_run, m + 1.5 * s * start_j / min_run):
        keep, start = ck.ecms_preview_margins(lim.LK, st.EK, s, 0.0, soc, instant)
        assert keep == instant and start == pytest.approx(instant - s * start_j / min_run, rel=1e-12)
    for keep, start, off_wants, on_wants in ((-0.5 * m, -2 * m, False, True), (-1.5 * m, 0.5 * m, False, False),
                                             (2 * m, 1.5 * m, True, True)):
        st.EX[ck.EX_AGE], st.EX[ck.EX_MARGIN], st.EX[ck.EX_START_MARGIN] = -1e9, keep, start  # not refreshed
        assert engine_wanted(st, o, 0.0, False) is off_wants
        assert engine_wanted(st, o, 0.0, True) is on_wants


def test_ecms_wants_the_engine_for_a_demand_beyond_the_battery_alone(plant):
    """Full demand (the wot scenario's 100 kN·m at the wheels): neither MG2 alone nor any running
    point meets it, and the engine is wanted (the battery alone had kept Gen 2 in EV)."""
    p, lim = plant
    st = EcmsStrategy(p, lim, EnergyParams(strategy="ecms"), mass_eq_kg=equivalent_mass_kg(p), dt_s=DT)
    for v in (3.0, 12.0, 30.0):
        on, _, _, margin = decide(st, obs_at(p, v, soc=0.6), 1.0e5)
        assert on and margin == np.inf
    on, _, _, _ = decide(st, obs_at(p, 12.0, soc=0.6), 0.0)  # coasting: no reason to run
    assert not on


def test_ecms_preview_reads_the_cycle_as_the_driver_does(plant):
    p, lim = plant
    cycle = load_cycle("udds")
    st = Controller(p, cycle, ControllerSettings(energy=EnergyParams(strategy="ecms"))).strategy
    for t in (0.0, 17.3, 20.0, 20.5, 100.25, 1369.0, 1369.9, 2000.0):
        speed, accel = ck.preview_trace(st.EK, t)
        assert speed == cycle.speed_at(t) and accel == cycle.accel_at(t)


def _launch_and_stop():
    """Standstill to 10 s, a 1.5 m/s² launch to 15 m/s, a cruise, a 1.5 m/s² stop at 40-50 s."""
    from hybrid_sim.cycles import Cycle

    return Cycle("launch_and_stop", np.array([0.0, 10.0, 20.0, 40.0, 50.0, 60.0]),
                 np.array([0.0, 0.0, 15.0, 15.0, 0.0, 0.0]))


def _preview_by_enumeration(lim, st, s, t_s, soc, instant):
    """(keep-on, start) margins by enumerating every on/off plan over the preview's samples: each
    sample's margin as ecms_compare gives it for the trace's wheel torque, held within ±E_MARGIN_CAP;
    a plan pays −margin·step for each running sample and s·E_start for each start."""
    import itertools

    ek, lk = st.EK, lim.LK
    step, cap, r = ek[ck.E_PREVIEW_STEP], ek[ck.E_MARGIN_CAP], ek[ck.E_R_WHEEL]
    n = int(ek[ck.E_PREVIEW_S] / step + 0.5)
    margins = [instant]
    for j in range(1, n + 1):
        speed, accel = ck.preview_trace(ek, t_s + j * step)
        wheel_nm = (ck.road_load(lk, speed) + ek[ck.E_MASS_EQ] * accel) * r
        margins.append(ck.ecms_compare(lk, ek, s, speed / r * lk[ck.L_IT] * lk[ck.L_K2], soc, wheel_nm)[3])
    margins = [min(cap, max(-cap, x)) for x in margins]
    start = s * ek[ck.E_START_COST]

    def cost(plan, engine_on):
        c, running = 0.0, engine_on
        for on, margin in zip(plan, margins):
            c += (start if on and not running else 0.0) - (margin * step if on else 0.0)
            running = on
        return c

    plans = list(itertools.product((False, True), repeat=n + 1))
    v_on = min(cost(q, True) for q in plans if q[0])
    v_off = min(cost(q, True) for q in plans if not q[0])
    return (v_off - v_on) / step, (v_off - start - v_on) / step


def test_ecms_preview_plan_is_the_cheapest_of_every_on_off_plan(plant):
    """The two-state programme over the preview gives the margins that enumerating all 2^(n+1)
    on/off plans gives, on a launch, a cruise before a stop and UDDS; before a launch from rest a
    running engine is kept on through a dip a restart would cost more than (at the nominal factor:
    no SOC plan)."""
    p, lim = plant
    for cycle, times in ((_launch_and_stop(), (8.0, 9.5, 12.0, 37.0, 45.0)), (load_cycle("udds"), (20.0, 180.0, 300.0))):
        st = Controller(p, cycle, ControllerSettings(energy=EnergyParams(strategy="ecms", ecms_soc_plan=False))).strategy
        assert int(st.EK[ck.E_PREVIEW_S] / st.EK[ck.E_PREVIEW_STEP] + 0.5) == 4
        for t in times:
            v = cycle.speed_at(t)
            o = obs_at(p, v, soc=0.6, t_s=t)
            wheel = (p.vehicle.road_load_n(v) + st.EK[ck.E_MASS_EQ] * cycle.accel_at(t)) * p.vehicle.wheel_radius_m
            s = equivalence_factor(st, o)
            instant = decide(st, o, wheel)[3]
            got = ck.ecms_preview_margins(lim.LK, st.EK, s, t, 0.6, instant)
            want = _preview_by_enumeration(lim, st, s, t, 0.6, instant)
            assert got == pytest.approx(want, rel=1e-9, abs=1e-6), (cycle.name, t)
            # a stop costs nothing now, a restart later costs the start: keeping on is never worth
            # less than the instant says (more where the plan runs on); a start pays the start
            cap = st.EK[ck.E_MARGIN_CAP]
            assert got[0] >= min(cap, max(-cap, instant)) - 1e-9
            assert got[1] == pytest.approx(got[0] - s * st.EK[ck.E_START_COST] / st.EK[ck.E_PREVIEW_STEP])
            if cycle.name == "launch_and_stop" and t == 9.5:
                assert got[0] > instant + 1000.0  # at rest, half a second before the launch

"""The strategies' kernel functions (``kernel.rule_*``, ``ecms_*``, ``dp_*``) called on an
Observation, as the control step calls them, for the tests of one strategy at a time."""

from __future__ import annotations

from typing import NamedTuple

from hybrid_sim.control import kernel as ck
from hybrid_sim.control.ecms import EcmsStrategy
from hybrid_sim.control.energy import RuleStrategy
from hybrid_sim.control.observation import Observation
from hybrid_sim.control.regimes import REGIME_CODE, Regime
from hybrid_sim.control.replay import DpReplayStrategy


class EngineSetpoint(NamedTuple):
    """The engine operating point a strategy's set point gives: speed rad/s, brake torque N·m (>= 0)."""

    speed_rad_s: float
    torque_nm: float


def power_request_w(st: RuleStrategy, obs: Observation, wheel_power_w: float) -> float:
    """The engine power the strategy asks for now, W (the supervisor's thresholds read it)."""
    t, speed, soc = float(obs.t_s), float(obs.speed_mps), float(obs.soc)
    if isinstance(st, EcmsStrategy):
        return ck.ecms_power_request(st.SK, st.SX, st.EK, st.EX, t, speed, soc, float(wheel_power_w))
    if isinstance(st, DpReplayStrategy):
        return ck.dp_power_request(st.RK, st.SX, t)
    return ck.rule_power_request(st.lim.LK, st.SK, st.SX, t, speed, soc, float(wheel_power_w))


def engine_wanted(st: EcmsStrategy | DpReplayStrategy, obs: Observation, wheel_nm: float, engine_on: bool) -> bool:
    """The on/off decision of ``ecms`` or ``dp``."""
    if isinstance(st, DpReplayStrategy):
        return bool(ck.dp_engine_wanted(st.RK, float(obs.t_s), bool(engine_on)))
    return bool(ck.ecms_engine_wanted(st.lim.LK, st.SK, st.SX, st.EK, st.EX, float(obs.t_s), float(obs.omega_mg2),
                                      float(obs.speed_mps), float(obs.soc), float(wheel_nm), bool(engine_on)))


def dp_setpoint(st: DpReplayStrategy, regime: Regime, obs: Observation, wheel_nm: float) -> EngineSetpoint:
    """The ``dp`` strategy's engine set point for an engine-on regime."""
    return EngineSetpoint(*ck.dp_setpoint(st.lim.LK, st.SK, st.RK, REGIME_CODE[regime], float(obs.t_s),
                                          float(obs.omega_mg2), float(obs.omega_engine), float(obs.soc), float(wheel_nm)))


def soc_target_at(st: RuleStrategy, speed_mps: float) -> float:
    """The rule strategy's SOC target at this speed (kernel.soc_target_at)."""
    return ck.soc_target_at(st.SK, st.SX, float(speed_mps))


def learn_recovery(st: RuleStrategy, obs: Observation, wheel_power_w: float) -> None:
    ck.learn_recovery(st.SK, st.SX, float(obs.speed_mps), float(obs.soc), float(wheel_power_w))


def operating_point(st: RuleStrategy, power_w: float, omega_ring: float, ring_nm: float) -> EngineSetpoint:
    """The system-optimal set point for ``power_w`` at this ring speed and ring torque demand
    (kernel.system_speed, kept in MG1's window and capped to what MG1 can react)."""
    omega = ck.system_speed(st.lim.LK, st.SK, float(power_w), float(omega_ring), float(ring_nm))
    return EngineSetpoint(*ck.capped(st.lim.LK, omega, float(power_w), float(omega_ring)))

"""The ``dp`` strategy: follow an optimal trajectory (``hybrid_sim.optimal``) through the normal
controller path, the engine wanted ``CRANK_LEAD_S`` ahead of the trajectory's, the SOC held on its
SOC (docs/control.md, "Energy management").
"""

from __future__ import annotations

import numpy as np

from hybrid_sim.control.energy import EngineSetpoint, EnergyParams, RuleStrategy
from hybrid_sim.control.limits import Limits
from hybrid_sim.control.observation import Observation
from hybrid_sim.control import kernel as ck
from hybrid_sim.control.regimes import REGIME_CODE, Regime

CRANK_LEAD_S = 0.5  # the engine start sequence takes about this long (cranking to firing speed)


class DpReplayStrategy(RuleStrategy):
    """Replays ``trajectory`` (a ``hybrid_sim.optimal.Trajectory`` or anything with the same columns).
    The arithmetic is :mod:`hybrid_sim.control.kernel`'s (``dp_*``); ``RK`` holds the trajectory."""

    name = "dp"

    def __init__(self, p, limits: Limits, params: EnergyParams, trajectory, *, mass_eq_kg: float, dt_s: float) -> None:
        super().__init__(p, limits, params, mass_eq_kg=mass_eq_kg, dt_s=dt_s)
        self.t = np.asarray(trajectory["t_s"], dtype=float)
        self.on = np.asarray(trajectory["engine_on"], dtype=float) > 0.5
        self.w = np.asarray(trajectory["engine_speed_rad_s"], dtype=float)
        self.tq = np.asarray(trajectory["engine_torque_nm"], dtype=float)
        self.soc_ref = np.asarray(trajectory["soc"], dtype=float)
        values = [0.0] * ck.N_RK
        values[ck.T_N] = float(len(self.t))
        values[ck.T_LEAD] = CRANK_LEAD_S
        for column in (self.t, self.on.astype(float), self.w, self.tq, self.soc_ref, np.diff(self.soc_ref) / np.diff(self.t)):
            values.extend(np.asarray(column, dtype=float).tolist())
        self.RK = ck.as_array(values)

    def power_request_w(self, obs: Observation, wheel_power_w: float) -> float:
        return ck.dp_power_request(self.RK, self.SX, float(obs.t_s))

    def engine_wanted(self, obs: Observation, wheel_nm: float, engine_on: bool) -> bool | None:
        return bool(ck.dp_engine_wanted(self.RK, float(obs.t_s), bool(engine_on)))

    def setpoint(self, regime: Regime, obs: Observation, wheel_nm: float, wheel_power_w: float, entered: bool) -> EngineSetpoint:
        return EngineSetpoint(*ck.dp_setpoint(self.lim.LK, self.SK, self.RK, REGIME_CODE[regime], float(obs.t_s),
                                              float(obs.omega_mg2), float(obs.omega_engine), float(obs.soc),
                                              float(wheel_nm)))

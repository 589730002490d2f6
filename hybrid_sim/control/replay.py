"""The ``dp`` strategy: follow an optimal trajectory (``hybrid_sim.optimal``) on the dynamic plant,
through the normal controller path (supervisor, engine start sequence, allocation and limits).

At time t the engine is wanted when the trajectory runs it at t + ``crank_lead_s`` (so that it is
fuelled when the trajectory fuels it), and runs at the trajectory's speed and torque. The SOC is
held on the trajectory's SOC by the rule strategy's charge-power gain on the difference (the
dynamic plant's transients and losses differ a little from the quasi-static ones).
"""

from __future__ import annotations

import math

import numpy as np

from hybrid_sim.control.energy import EngineSetpoint, EnergyParams, RuleStrategy
from hybrid_sim.control.limits import Limits
from hybrid_sim.control.observation import Observation
from hybrid_sim.control.regimes import Regime

CRANK_LEAD_S = 0.5  # the engine start sequence takes about this long (cranking to firing speed)


class DpReplayStrategy(RuleStrategy):
    """Replays ``trajectory`` (a ``hybrid_sim.optimal.Trajectory`` or anything with the same columns)."""

    name = "dp"

    def __init__(self, p, limits: Limits, params: EnergyParams, trajectory, *, mass_eq_kg: float, dt_s: float) -> None:
        super().__init__(p, limits, params, mass_eq_kg=mass_eq_kg, dt_s=dt_s)
        self.t = np.asarray(trajectory["t_s"], dtype=float)
        self.on = np.asarray(trajectory["engine_on"], dtype=float) > 0.5
        self.w = np.asarray(trajectory["engine_speed_rad_s"], dtype=float)
        self.tq = np.asarray(trajectory["engine_torque_nm"], dtype=float)
        self.soc_ref = np.asarray(trajectory["soc"], dtype=float)

    def _step(self, t_s: float) -> int:
        """Index of the trajectory step holding time t_s."""
        k = int(np.searchsorted(self.t, t_s, side="right")) - 1
        return min(max(k, 0), len(self.t) - 1)

    def _soc_ref(self, t_s: float) -> float:
        return float(np.interp(t_s, self.t, self.soc_ref))

    def power_request_w(self, obs: Observation, wheel_power_w: float) -> float:
        k = self._step(obs.t_s)
        self._request_w = float(self.w[k] * self.tq[k]) if self.on[k] else 0.0
        return self._request_w

    def engine_wanted(self, obs: Observation, wheel_nm: float, engine_on: bool) -> bool | None:
        t = obs.t_s
        if engine_on:
            return bool(self.on[self._step(t)])
        return bool(self.on[self._step(t + CRANK_LEAD_S)])

    def setpoint(self, regime: Regime, obs: Observation, wheel_nm: float, wheel_power_w: float, entered: bool) -> EngineSetpoint:
        omega_ring = obs.omega_mg2 / self.k2
        if regime is Regime.MAX_POWER:
            return EngineSetpoint(*self.lim.max_power_point(omega_ring))
        k = self._step(obs.t_s)
        w, t = (float(self.w[k]), float(self.tq[k])) if self.on[k] else (self.line_speed(self.p.engine_min_power_w), 0.0)
        p = self.p
        correction = min(p.charge_power_max_w, max(-p.charge_power_max_w, p.soc_gain_w * (self._soc_ref(obs.t_s) - obs.soc)))
        power = max(w * t + correction, 0.0)
        if regime is Regime.MG1_LOCKED:
            return EngineSetpoint(self.i / (1.0 + self.i) * omega_ring, power / max(obs.omega_engine, 1.0))
        if not math.isfinite(w) or w <= 0.0:
            return self.operating_point(power, omega_ring, wheel_nm / self.it)
        return self._capped(w, power, omega_ring)

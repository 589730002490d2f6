"""Adaptive equivalent-consumption minimisation (A-ECMS).

At each decision (every ``setpoint_period_s``) the strategy compares, in steady state, the engine
off (MG2 alone from the battery) with every engine operating point on a grid over MG1's speed
window and up to the torque MG1 can react, and picks the least equivalent fuel power

    P_eq = P_fuel(ω, T) + s · P_bus        (P_bus > 0 discharging, W)

with the equivalence factor adapted on the SOC error against the same speed-dependent target as
the rule strategy: s = s0 · (1 + k · (SOC_target(v) − SOC)) (Onori/Serrao's A-ECMS, proportional
form). The on/off choice goes to the supervisor (``engine_wanted``, with a hysteresis of
``ecms_switch_margin_w``), which keeps the engine start sequence and the dwell times; the operating
point goes to the allocation as an ``EngineSetpoint``.
"""

from __future__ import annotations

import math

import numpy as np

from hybrid_sim.control.energy import EngineSetpoint, EnergyParams, RuleStrategy
from hybrid_sim.control.limits import Limits
from hybrid_sim.control.observation import Observation
from hybrid_sim.control.regimes import Regime
from hybrid_sim.control.tables import EngineTable, MachineTable

_N_SPEED = 14
_N_TORQUE = 14


class EcmsStrategy(RuleStrategy):
    """A-ECMS; shares the rule strategy's SOC target (and its learnt recovery share)."""

    name = "ecms"

    def __init__(self, p, limits: Limits, params: EnergyParams, *, mass_eq_kg: float, dt_s: float) -> None:
        super().__init__(p, limits, params, mass_eq_kg=mass_eq_kg, dt_s=dt_s)
        m = limits.p.limit_margin
        self.engine_table = EngineTable(p.engine)
        self.mg1_table = MachineTable(p.mg1, m)
        self.mg2_table = MachineTable(p.mg2, m)
        self._frac = np.linspace(1.0 / _N_TORQUE, 1.0, _N_TORQUE)
        self._decision: tuple[bool, float, float, float] = (False, 0.0, 0.0, 0.0)  # on, ω, T, cost margin
        self._age_s = math.inf
        self._on = False

    def equivalence_factor(self, obs: Observation) -> float:
        p = self.p
        return max(0.5, p.equivalence_factor * (1.0 + p.ecms_soc_gain * (self.soc_target_at(obs.speed_mps) - obs.soc)))

    def decide(self, obs: Observation, wheel_nm: float) -> tuple[bool, float, float, float]:
        """(engine on is cheaper, ω, T of the best running point, cost off − cost on in W)."""
        s = self.equivalence_factor(obs)
        i, k2 = self.i, self.k2
        w_r = obs.omega_mg2 / k2
        t_r = wheel_nm / self.it
        w2 = obs.omega_mg2
        lo2, hi2 = self.mg2_table.torque_limits_nm(np.array(w2))
        lo2, hi2 = float(lo2), float(hi2)
        blo, bhi = self.lim.battery_limits_w(obs.soc)
        # engine off: MG2 alone (MG1 free, the engine held)
        m2_off = t_r / k2
        if m2_off < lo2:
            m2_off = lo2
        cost_off = math.inf
        if m2_off <= hi2:
            bus_off = float(self.mg2_table.electric_power_w(np.array(w2), np.array(m2_off))) + self.aux_w
            if bus_off <= bhi:
                cost_off = s * max(bus_off, blo)
        # engine on: a grid over MG1's speed window and the torque MG1 can react
        lo, hi = self.lim.engine_speed_window(w_r)
        if lo > hi:
            return False, 0.0, 0.0, -math.inf
        ws = np.linspace(lo, hi, _N_SPEED)
        caps = np.array([self.lim.engine_torque_cap_nm(float(w), w_r) for w in ws])
        W = np.repeat(ws, _N_TORQUE)
        T = (caps[:, None] * self._frac[None, :]).ravel()
        w3 = W * (1.0 + i) - i * w_r
        m3 = -T / (1.0 + i)
        m2 = (t_r + i * m3) / k2
        bus = self.mg1_table.electric_power_w(w3, m3) + self.mg2_table.electric_power_w(np.full(W.shape, w2), m2) + self.aux_w
        ok = (T > 0.0) & (m2 >= lo2) & (m2 <= hi2) & (bus >= blo) & (bus <= bhi)
        if not ok.any():
            return False, 0.0, 0.0, -math.inf
        cost = np.where(ok, self.engine_table.fuel_power_w(W, T) + s * bus, np.inf)
        k = int(np.argmin(cost))
        return bool(cost[k] < cost_off), float(W[k]), float(T[k]), float(cost_off - cost[k])

    def _refresh(self, obs: Observation, wheel_nm: float) -> None:
        self._age_s += self.dt
        if self._age_s >= self.p.setpoint_period_s - 1e-9:
            self._decision = self.decide(obs, wheel_nm)
            self._age_s = 0.0

    def power_request_w(self, obs: Observation, wheel_power_w: float) -> float:
        self.learn_recovery(obs, wheel_power_w)
        _, w, t, _ = self._decision
        self._request_w = w * t
        return self._request_w

    def engine_wanted(self, obs: Observation, wheel_nm: float, engine_on: bool) -> bool | None:
        self._refresh(obs, wheel_nm)
        margin = self._decision[3]
        m = self.p.ecms_switch_margin_w
        return margin > -m if engine_on else margin > m

    def setpoint(self, regime: Regime, obs: Observation, wheel_nm: float, wheel_power_w: float, entered: bool) -> EngineSetpoint:
        omega_ring = obs.omega_mg2 / self.k2
        if regime is Regime.MAX_POWER:
            return EngineSetpoint(*self.lim.max_power_point(omega_ring))
        _, w, t, _ = self._decision
        if regime is Regime.MG1_LOCKED:
            return EngineSetpoint(self.i / (1.0 + self.i) * omega_ring, w * t / max(obs.omega_engine, 1.0))
        if w <= 0.0:  # no running point was feasible at the last decision: the rule's
            return self.operating_point(max(wheel_power_w, 0.0) + self.aux_w, omega_ring, wheel_nm / self.it)
        return self._capped(w, w * t, omega_ring)

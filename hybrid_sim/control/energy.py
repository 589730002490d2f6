"""Energy management: the strategy that decides the engine operating point (on or off, speed,
torque). The allocation then turns that set point into torques within the limits; it never calls
back into a strategy (the contract is one-way: strategy -> EngineSetpoint -> allocation).

Strategies (``hybrid_sim.control.strategies.make_strategy``):

- ``rule``: charge-sustaining rules. The engine power is the wheel power plus a charge power that
  drives the SOC toward a speed-dependent target (lower at speed, to leave room for the kinetic
  energy that regeneration will bring back), and the engine speed for that power is chosen for the
  system: fuel power plus the equivalent fuel of the bus power (engine, MG1, MG2 and their losses
  together), so power recirculation (MG1 motoring, MG2 generating) is used only where it pays.
- ``ecms``: adaptive equivalent-consumption minimisation (A-ECMS): at each decision the engine
  state and operating point that minimise fuel power + s·battery power, with the equivalence
  factor s adapted on the SOC error.
- ``dp``: replays an optimal trajectory (``hybrid_sim.optimal``) through the same controller path.

The on/off decision of ``ecms`` and ``dp`` reaches the supervisor as ``engine_wanted``; the
supervisor keeps the sequencing (engine start, dwell, regeneration) for every strategy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from hybrid_sim.control.limits import Limits
from hybrid_sim.control.observation import Observation
from hybrid_sim.control.regimes import Regime
from hybrid_sim.cycles.interp import interp_scalar, segment_slopes

STRATEGY_NAMES: tuple[str, ...] = ("rule", "ecms", "dp")


class EngineSetpoint(NamedTuple):
    """The engine operating point a strategy asks for: speed rad/s, brake torque N·m (>= 0)."""

    speed_rad_s: float
    torque_nm: float


@dataclass(frozen=True)
class EnergyParams:
    """Energy-management parameters (declared; defaults assumed and calibrated, see docs/control.md)."""

    strategy: str = "rule"                   # rule | ecms | dp
    soc_target: float = 0.60                 # charge-sustaining target at rest (Prius window centred near 60 %)
    kinetic_recovery_fraction: float = 0.5   # share of the kinetic energy expected back in the battery at
                                             # first (assumed); then learnt from each braking (below)
    recovery_learning_rate: float = 0.5      # weight of the latest braking in the learnt share (assumed)
    soc_gain_w: float = 150000.0             # charge power per unit SOC error, W (5 % -> 7.5 kW)
    charge_power_max_w: float = 8000.0       # SOC controller output limit, W
    engine_min_power_w: float = 6000.0       # a running engine is loaded at least this much (efficiency)
    engine_power_tau_s: float = 0.5          # low-pass time constant of a rising engine power request, s
    engine_power_tau_down_s: float = 0.1     # ... and of a falling one (the battery absorbs the lag)
    drivetrain_loss_fraction: float = 0.08   # request margin for the electric path losses
    equivalence_factor: float = 2.6          # W of fuel per W of battery power (1 / (engine × electric path
                                             # marginal efficiency) ≈ 1 / (0.42 × 0.9), assumed)
    setpoint_period_s: float = 0.1           # the operating point is re-optimised this often, s
    ecms_soc_gain: float = 8.0               # A-ECMS: s = s0 · (1 + gain · (target − SOC)) (assumed)
    ecms_switch_margin_w: float = 1500.0     # A-ECMS: hysteresis on the on/off cost comparison, W (assumed)

    def validate(self) -> None:
        if self.strategy not in STRATEGY_NAMES:
            raise ValueError(f"energy parameter strategy must be one of {', '.join(STRATEGY_NAMES)}, got {self.strategy!r}")
        if not (0.0 < self.soc_target < 1.0):
            raise ValueError(f"energy parameter soc_target must be in (0, 1), got {self.soc_target!r}")
        for name in ("kinetic_recovery_fraction", "recovery_learning_rate", "soc_gain_w", "charge_power_max_w", "engine_min_power_w",
                     "engine_power_tau_s", "engine_power_tau_down_s", "drivetrain_loss_fraction",
                     "equivalence_factor", "setpoint_period_s", "ecms_soc_gain", "ecms_switch_margin_w"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"energy parameter {name} must be finite and >= 0, got {v!r}")


class Strategy(Protocol):
    """What the controller asks of a strategy once per control period."""

    name: str

    def power_request_w(self, obs: Observation, wheel_power_w: float) -> float:
        """Engine power the strategy asks for now, W (the supervisor's thresholds read it)."""

    def engine_wanted(self, obs: Observation, wheel_nm: float, engine_on: bool) -> bool | None:
        """The strategy's on/off decision, or None to leave it to the supervisor's rules."""

    def setpoint(self, regime: Regime, obs: Observation, wheel_nm: float, wheel_power_w: float, entered: bool) -> EngineSetpoint:
        """The engine operating point for an engine-on regime."""


class SystemCost:
    """Equivalent fuel power of an engine operating point in steady state, W: fuel power plus
    ``s`` × bus power, where MG1 reacts the engine (M3 = −T/(1+i)) and MG2 gives the rest of the
    ring torque (the allocation's steady-state split). Scalar component calls: few candidates."""

    def __init__(self, p, limits: Limits) -> None:
        self.eng = p.engine
        self.gear = p.gear
        self.mg1 = p.mg1
        self.mg2 = p.mg2
        self.aux_w = p.battery.aux_load_w
        self.lim = limits
        self.i = p.gear.i
        self.k2 = p.gear.mg2_ratio

    def bus_power_w(self, omega_engine: float, torque_nm: float, omega_ring: float, ring_nm: float) -> float:
        """Bus power, W, of the steady-state split, or inf if MG1 or MG2 cannot give it."""
        i = self.i
        w3 = self.gear.omega_sun(omega_engine, omega_ring)
        m3 = -torque_nm / (1.0 + i)
        lo, hi = self.lim.mg_limits(self.mg1, w3)
        if not (lo <= m3 <= hi):
            return math.inf
        m2 = (ring_nm + i * m3) / self.k2
        w2 = omega_ring * self.k2
        lo, hi = self.lim.mg_limits(self.mg2, w2)
        if not (lo <= m2 <= hi):
            return math.inf
        return self.mg1.electric_power_w(w3, m3) + self.mg2.electric_power_w(w2, m2) + self.aux_w

    def cost_w(self, s: float, omega_engine: float, torque_nm: float, omega_ring: float, ring_nm: float) -> float:
        bus = self.bus_power_w(omega_engine, torque_nm, omega_ring, ring_nm)
        if torque_nm > 0.0:
            return self.eng.fuel_power_w(omega_engine, torque_nm) + s * bus
        return s * bus


class RuleStrategy:
    """Charge-sustaining rules with a speed-dependent SOC target and a system-optimal engine speed."""

    name = "rule"

    def __init__(self, p, limits: Limits, params: EnergyParams, *, mass_eq_kg: float, dt_s: float) -> None:
        self.p = params
        self.lim = limits
        self.cost = SystemCost(p, limits)
        self.eng = p.engine
        self.bat = p.battery
        self.i = p.gear.i
        self.k2 = p.gear.mg2_ratio
        self.it = p.gear.final_ratio
        self.aux_w = p.battery.aux_load_w
        self.dt = dt_s
        self.mass_eq_kg = mass_eq_kg
        # stored energy per unit SOC at the target, J
        self.j_per_soc = p.battery.capacity_c * p.battery.ocv_v(params.soc_target)
        self.soc_floor = p.battery.soc_min + 0.05
        self._p_engine: float | None = None
        self._omega_choice: float | None = None
        self._choice_age_s = math.inf
        self._best_line(p.engine)
        self.recovery_fraction = params.kinetic_recovery_fraction
        self._braking: tuple[float, float] | None = None  # (kinetic energy J, SOC) where braking began
        self._last_kinetic: tuple[float, float] = (0.0, 0.0)
        self._request_w = 0.0  # the last power_request_w answer (the controller asks it first each period)

    def _best_line(self, e) -> None:
        """Engine-alone best-efficiency line: for each power the speed that burns the least fuel."""
        lim = self.lim
        ws = np.linspace(lim.omega_run_min, lim.omega_run_max, 160)
        tmax = np.array([e.max_torque_nm(w) for w in ws])
        powers = np.linspace(0.0, lim.max_power_w, 121)
        best_w = []
        for pw in powers:
            if pw <= 0.0:
                best_w.append(lim.omega_run_min)
                continue
            tq = pw / ws
            fuel = np.array([e.fuel_power_w(w, t) for w, t in zip(ws, tq)])
            fuel[tq > tmax * 0.999] = np.inf
            best_w.append(float(ws[int(np.argmin(fuel))]) if np.isfinite(fuel).any() else lim.max_power_omega)
        self.line_power_w = tuple(float(x) for x in powers)
        self.line_omega = tuple(float(x) for x in np.maximum.accumulate(np.array(best_w)))  # monotonic set point
        self._line_slopes = segment_slopes(self.line_power_w, self.line_omega)

    def reset(self) -> None:
        self._p_engine = None
        self._omega_choice = None
        self._choice_age_s = math.inf

    # ---- charge sustaining -------------------------------------------------------------------
    def soc_target_at(self, speed_mps: float) -> float:
        """SOC target at this speed: the target at rest less the share of the kinetic energy that
        regeneration is expected to return (½·m_eq·v² × recovery fraction)."""
        e_kin = 0.5 * self.mass_eq_kg * speed_mps * speed_mps
        return max(self.soc_floor, self.p.soc_target - self.recovery_fraction * e_kin / self.j_per_soc)

    def learn_recovery(self, obs: Observation, wheel_power_w: float) -> None:
        """Learn the share of the kinetic energy that a braking brings back to the battery: over
        each braking (negative wheel power), stored energy gained / kinetic energy lost."""
        e_kin = 0.5 * self.mass_eq_kg * obs.speed_mps * obs.speed_mps
        if wheel_power_w < 0.0 and obs.speed_mps > 0.5:
            if self._braking is None:
                self._braking = self._last_kinetic
        elif self._braking is not None:
            e0, soc0 = self._braking
            self._braking = None
            lost = e0 - e_kin
            if lost > 0.02 * self.j_per_soc:  # a braking worth 2 % SOC: enough to measure
                share = min(1.0, max(0.0, (obs.soc - soc0) * self.j_per_soc / lost))
                self.recovery_fraction += self.p.recovery_learning_rate * (share - self.recovery_fraction)
        self._last_kinetic = (e_kin, obs.soc)

    def charge_power_w(self, soc: float, speed_mps: float = 0.0) -> float:
        """Battery charge power asked of the engine, W (negative = discharge allowed)."""
        p = self.p
        return min(p.charge_power_max_w, max(-p.charge_power_max_w, p.soc_gain_w * (self.soc_target_at(speed_mps) - soc)))

    def power_request_w(self, obs: Observation, wheel_power_w: float) -> float:
        self.learn_recovery(obs, wheel_power_w)
        loss = self.p.drivetrain_loss_fraction
        self._request_w = max(wheel_power_w, 0.0) * (1.0 + loss) + self.charge_power_w(obs.soc, obs.speed_mps) + self.aux_w
        return self._request_w

    def engine_wanted(self, obs: Observation, wheel_nm: float, engine_on: bool) -> bool | None:
        return None

    # ---- operating point ---------------------------------------------------------------------
    def line_speed(self, power_w: float) -> float:
        """Engine speed, rad/s, of the engine-alone best-efficiency line at this power."""
        pw = min(max(power_w, 0.0), self.lim.max_power_w)
        return interp_scalar(pw, self.line_power_w, self.line_omega, self._line_slopes)  # = numpy.interp

    def system_speed(self, power_w: float, omega_ring: float, ring_nm: float) -> float:
        """The engine speed in MG1's window that delivers ``power_w`` at the least equivalent fuel
        power of the whole system (candidates spread over the window plus the line's own speed)."""
        lo, hi = self.lim.engine_speed_window(omega_ring)
        w_line = self.line_speed(power_w)
        if lo > hi:
            return w_line
        s = self.p.equivalence_factor
        cap = self.lim.engine_torque_cap_nm
        w_line_in = min(max(w_line, lo), hi)
        best_w, best_c = w_line_in, math.inf
        n = 16
        for k in range(n + 1):
            w = w_line_in if k == n else lo + (hi - lo) * k / (n - 1)  # the line's own speed last
            t = power_w / w
            if t > cap(w, omega_ring):
                continue
            c = self.cost.cost_w(s, w, t, omega_ring, ring_nm)
            if c < best_c:
                best_c, best_w = c, w
        return best_w

    def filtered_power_w(self, request_w: float, wheel_power_w: float, soc: float, entered: bool) -> float:
        """The engine follows a low-pass filtered power request (no speed hunting on pedal noise),
        never more than the wheels plus what the battery may absorb."""
        p = self.p
        p_req = max(request_w, p.engine_min_power_w)
        if entered and self._p_engine is None:
            self._p_engine = p.engine_min_power_w
        prev = p_req if self._p_engine is None else self._p_engine
        tau = p.engine_power_tau_s if p_req > prev else p.engine_power_tau_down_s
        k = min(1.0, self.dt / tau) if tau > 0 else 1.0
        pe = prev + k * (p_req - prev)
        blo, _ = self.lim.battery_limits_w(soc)
        self._p_engine = min(pe, max(max(wheel_power_w, 0.0) + 0.5 * (-blo), 0.0))
        return self._p_engine

    def setpoint(self, regime: Regime, obs: Observation, wheel_nm: float, wheel_power_w: float, entered: bool) -> EngineSetpoint:
        omega_ring = obs.omega_mg2 / self.k2
        if regime is Regime.MAX_POWER:
            self.filtered_power_w(self._request_w, wheel_power_w, obs.soc, entered)
            return EngineSetpoint(*self.lim.max_power_point(omega_ring))
        pe = self.filtered_power_w(self._request_w, wheel_power_w, obs.soc, entered)
        if regime is Regime.MG1_LOCKED:
            w_lock = self.i / (1.0 + self.i) * omega_ring
            return EngineSetpoint(w_lock, max(pe, 0.0) / max(obs.omega_engine, 1.0))
        self._choice_age_s += self.dt
        ring_nm = wheel_nm / self.it
        if entered or self._omega_choice is None or self._choice_age_s >= self.p.setpoint_period_s - 1e-9:
            self._omega_choice = self.system_speed(pe, omega_ring, ring_nm)
            self._choice_age_s = 0.0
        return self._capped(self._omega_choice, pe, omega_ring)

    def operating_point(self, power_w: float, omega_ring: float, ring_nm: float) -> EngineSetpoint:
        """The system-optimal set point for ``power_w`` at this ring speed and ring torque demand."""
        return self._capped(self.system_speed(power_w, omega_ring, ring_nm), power_w, omega_ring)

    def _capped(self, omega: float, power_w: float, omega_ring: float) -> EngineSetpoint:
        """Speed kept in MG1's window, torque = power / speed capped to what MG1 can react."""
        lo, hi = self.lim.engine_speed_window(omega_ring)
        w = min(max(omega, lo), hi) if lo <= hi else omega
        t = max(power_w, 0.0) / w if w > 0.0 else 0.0
        return EngineSetpoint(w, min(t, self.lim.engine_torque_cap_nm(w, omega_ring)))

"""Energy management: the strategy that decides the engine operating point (on or off, speed,
torque). The allocation then turns that set point into torques within the limits; it never calls
back into a strategy (the contract is one-way: strategy -> EngineSetpoint -> allocation).

Strategies (``hybrid_sim.control.strategies.make_strategy``):

- ``rule``: charge-sustaining rules. The engine starts and stops on the wheel power and the SOC
  (the supervisor's thresholds, with hysteresis); once running its power is the wheel power plus a
  charge power that drives the SOC toward a speed-dependent target (lower at speed, to leave room
  for what the trace's next stop will bring back), and the engine speed for that power is chosen for the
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
from hybrid_sim.control import kernel as ck
from hybrid_sim.control.regimes import REGIME_CODE, Regime
from hybrid_sim.control.supervisor import SupervisorParams
from hybrid_sim.cycles import Cycle
from hybrid_sim.cycles.interp import segment_slopes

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
    braking_recovery_fraction: float = 0.7   # share of a stop's braking energy expected back in the battery
                                             # at first (assumed: MG2 and battery ≈ 0.85 each way, less the
                                             # friction-braked end of a stop); then learnt from each braking
    recovery_learning_rate: float = 0.5      # weight of the latest braking in the learnt share (assumed)
    stop_deceleration_mps2: float = 0.5      # the stop the target leaves room for: the road load takes
                                             # ∫F_road·v dt of the kinetic energy at this deceleration
                                             # (assumed: a gentle stop from speed; see docs/control.md).
                                             # With stop_preview: only past the trace's last stop
    stop_preview: bool = True                # rule: the room is for the trace's next stop, at the
                                             # deceleration whose braking energy is that stop's
                                             # (RuleStrategy.stops; the controller follows a known trace)
    soc_gain_w: float = 500000.0             # charge power per unit SOC error, W (1 % -> 5 kW): the SOC
                                             # follows its target with Q·V_oc / gain ≈ 10 s on a 6.5 A*h
                                             # pack, quicker than a motorway acceleration (assumed)
    soc_integral_time_s: float = 100.0       # integral time of the SOC controller, s: removes the offset
                                             # the engine-off stretches leave (assumed)
    charge_power_max_w: float = 8000.0       # SOC controller output limit, W
    engine_min_power_w: float = 6000.0       # a running engine is loaded at least this much (efficiency)
    engine_power_tau_s: float = 0.5          # low-pass time constant of a rising engine power request, s
    engine_power_tau_down_s: float = 0.1     # ... and of a falling one (the battery absorbs the lag)
    drivetrain_loss_fraction: float = 0.08   # request margin for the electric path losses
    equivalence_factor: float = 2.6          # W of fuel per W of battery power (1 / (engine × electric path
                                             # marginal efficiency) ≈ 1 / (0.42 × 0.9), assumed)
    setpoint_period_s: float = 0.1           # the operating point is re-optimised this often, s
    ecms_soc_gain: float = 8.0               # A-ECMS: s = s0 · (1 + gain · (target − SOC)) (assumed)
    ecms_soc_integral_time_s: float = 100.0  # A-ECMS: s = s0 · (1 + gain · (e + ∫e dt / this)), s (0: none);
                                             # removes the offset the proportional term leaves (assumed:
                                             # the rule's soc_integral_time_s)
    ecms_soc_integral_cap: float = 0.05      # A-ECMS: |∫e dt / integral time| held within this, SOC (assumed:
                                             # against wind-up on a long stretch, above the ±0.02 of a cycle)
    ecms_soc_plan: bool = True               # A-ECMS: s0 and the SOC target from a plan over the known trace
                                             # (EcmsStrategy: the steady-state ECMS at the constant factor
                                             # that ends it at its start SOC); false: equivalence_factor
                                             # and the rule strategy's target
    ecms_switch_margin_w: float = 1500.0     # A-ECMS: hysteresis on the on/off cost comparison, W (assumed)
    ecms_preview_s: float = 4.0              # A-ECMS: the on/off decision averages the cost margin over
                                             # now and the cycle's next this many seconds, s (0: the
                                             # instant). Assumed: about the engine's minimum run (2 s)
                                             # and its start; 2-5 s give the same within 0.3 points of
                                             # the floor ratio on the 8 pairs, 8 s is worse
                                             # (benchmarks/README.md)

    def validate(self) -> None:
        if self.strategy not in STRATEGY_NAMES:
            raise ValueError(f"energy parameter strategy must be one of {', '.join(STRATEGY_NAMES)}, got {self.strategy!r}")
        if not (0.0 < self.soc_target < 1.0):
            raise ValueError(f"energy parameter soc_target must be in (0, 1), got {self.soc_target!r}")
        for name in ("stop_deceleration_mps2", "soc_gain_w", "soc_integral_time_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"energy parameter {name} must be finite and > 0, got {v!r}")
        for name in ("braking_recovery_fraction", "recovery_learning_rate", "soc_gain_w", "charge_power_max_w", "engine_min_power_w",
                     "engine_power_tau_s", "engine_power_tau_down_s", "drivetrain_loss_fraction",
                     "equivalence_factor", "setpoint_period_s", "ecms_soc_gain", "ecms_soc_integral_time_s",
                     "ecms_soc_integral_cap", "ecms_switch_margin_w", "ecms_preview_s"):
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

    def reset(self) -> None:
        """Forget the engine-on state: called in every period the engine is off."""


class SystemCost:
    """Equivalent fuel power of an engine operating point in steady state, W: fuel power plus
    ``s`` × bus power, where MG1 reacts the engine (M3 = −T/(1+i)) and MG2 gives the rest of the
    ring torque (the allocation's steady-state split); :mod:`hybrid_sim.control.kernel`'s arithmetic."""

    def __init__(self, p, limits: Limits) -> None:
        self.lim = limits
        self.i = p.gear.i
        self.k2 = p.gear.mg2_ratio

    def bus_power_w(self, omega_engine: float, torque_nm: float, omega_ring: float, ring_nm: float) -> float:
        """Bus power, W, of the steady-state split, or inf if MG1 or MG2 cannot give it."""
        return ck.system_bus_power(self.lim.LK, float(omega_engine), float(torque_nm), float(omega_ring), float(ring_nm))

    def cost_w(self, s: float, omega_engine: float, torque_nm: float, omega_ring: float, ring_nm: float) -> float:
        return ck.system_cost(self.lim.LK, float(s), float(omega_engine), float(torque_nm), float(omega_ring), float(ring_nm))


class RuleStrategy:
    """Charge-sustaining rules with a speed-dependent SOC target and a system-optimal engine speed.

    The arithmetic is :mod:`hybrid_sim.control.kernel`'s (``rule_*``); ``SK`` holds the parameters
    and the best-efficiency line in its layout, ``SX`` the strategy's state."""

    name = "rule"

    def __init__(self, p, limits: Limits, params: EnergyParams, *, mass_eq_kg: float, dt_s: float,
                 cycle: Cycle | None = None, supervisor: SupervisorParams | None = None) -> None:
        """``cycle``: the trace the controller follows; with ``params.stop_preview`` the SOC target
        leaves room for its next stop (:meth:`stops`); None: for the assumed stop everywhere.
        ``supervisor``: the supervisor's thresholds the power request is read against (its start
        power and low-SOC start; None: the defaults)."""
        sv = supervisor or SupervisorParams()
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
        self._best_line(p.engine)
        line = [*self.line_power_w, *self.line_omega, *segment_slopes(self.line_power_w, self.line_omega)]
        road_linear = p.gear.transaxle_spin_loss_nm_per_rad_s * (p.gear.final_ratio / p.vehicle.wheel_radius_m) ** 2
        self.road = (limits.LK[ck.L_V_ROLLING] + limits.LK[ck.L_V_GRADE], road_linear, limits.LK[ck.L_V_AERO])
        stop_ends, stop_decels = self.stops(cycle) if (cycle is not None and params.stop_preview) else ((), ())
        self.SK = ck.fields_array(params, ck.STRATEGY_FIELDS, dt_s, mass_eq_kg, self.j_per_soc, self.soc_floor,
                                  *self.road, sv.engine_start_power_w, sv.soc_start, ck.N_SK, len(self.line_power_w),
                                  ck.N_SK + len(line), len(stop_ends), *line, *stop_ends, *stop_decels)
        state = [0.0] * ck.N_SX
        state[ck.SX_AGE] = math.inf
        state[ck.SX_RECOVERY] = params.braking_recovery_fraction
        state[ck.SX_STOP_DECEL] = params.stop_deceleration_mps2
        self.SX = ck.as_array(state)

    def stops(self, cycle: Cycle) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The trace's stops: (end times s, decelerations m/s²). A stop is a run of non-increasing
        speed from v0 >= 1 m/s that ends at rest (<= 0.01 m/s); its deceleration is the one at which
        the braking-energy model (:func:`~hybrid_sim.control.kernel.braking_energy`) gives the
        stop's own braking energy E, the negative wheel power of the trace over the run
        ((m_eq·a + F(v))·v per segment, at its mean speed): a = R(v0) / (½·m_eq·v0² − E), R(v0) the
        road-load work factor F_0·v0²/2 + B·v0³/3 + c·v0⁴/4; held within 0.05-10 m/s²."""
        t, v = cycle.time_s, cycle.speed_mps
        f0, b, c = self.road
        m = self.mass_eq_kg
        ends: list[float] = []
        decels: list[float] = []
        for k in range(1, len(v)):
            if not (v[k] <= 0.01 < v[k - 1]):
                continue
            j = k
            while j > 0 and v[j - 1] >= v[j]:
                j -= 1
            v0 = float(v[j])
            if v0 < 1.0:
                continue
            e_brake = 0.0
            for q in range(j, k):
                dt = float(t[q + 1] - t[q])
                um = 0.5 * float(v[q] + v[q + 1])
                power = (m * float(v[q + 1] - v[q]) / dt + f0 + b * um + c * um * um) * um
                e_brake += max(0.0, -power) * dt
            road = f0 * v0**2 / 2.0 + b * v0**3 / 3.0 + c * v0**4 / 4.0
            spare = 0.5 * m * v0 * v0 - e_brake  # the road's share of the kinetic energy, J
            decel = road / spare if spare > road / 10.0 else 10.0
            ends.append(float(t[k]))
            decels.append(min(10.0, max(0.05, decel)))
        return tuple(ends), tuple(decels)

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
            fuel = np.asarray(e.fuel_power_w(ws, tq), dtype=float)  # the scalar calls' floats (kernel.map2_many)
            fuel[tq > tmax * 0.999] = np.inf
            best_w.append(float(ws[int(np.argmin(fuel))]) if np.isfinite(fuel).any() else lim.max_power_omega)
        self.line_power_w = tuple(float(x) for x in powers)
        self.line_omega = tuple(float(x) for x in np.maximum.accumulate(np.array(best_w)))  # monotonic set point

    def reset(self) -> None:
        ck.rule_reset(self.SX)

    @property
    def recovery_fraction(self) -> float:
        """The learnt share of the kinetic energy a braking brings back to the battery."""
        return float(self.SX[ck.SX_RECOVERY])

    @property
    def _request_w(self) -> float:
        """The last power request, W (the controller asks it first each period)."""
        return float(self.SX[ck.SX_REQUEST])

    @_request_w.setter
    def _request_w(self, value: float) -> None:
        self.SX[ck.SX_REQUEST] = float(value)

    # ---- charge sustaining -------------------------------------------------------------------
    def soc_target_at(self, speed_mps: float) -> float:
        """SOC target at this speed: the target at rest less the learnt share of the braking energy
        of a stop from this speed at the next stop's deceleration (the last period's)."""
        return ck.soc_target_at(self.SK, self.SX, float(speed_mps))

    def learn_recovery(self, obs: Observation, wheel_power_w: float) -> None:
        """Learn the share of the kinetic energy that a braking brings back to the battery: over
        each braking (negative wheel power), stored energy gained / kinetic energy lost (a braking
        worth 2 % SOC is enough to measure)."""
        ck.learn_recovery(self.SK, self.SX, float(obs.speed_mps), float(obs.soc), float(wheel_power_w))

    def power_request_w(self, obs: Observation, wheel_power_w: float) -> float:
        return ck.rule_power_request(self.lim.LK, self.SK, self.SX, float(obs.t_s), float(obs.speed_mps),
                                     float(obs.soc), float(wheel_power_w))

    def engine_wanted(self, obs: Observation, wheel_nm: float, engine_on: bool) -> bool | None:
        return None

    # ---- operating point ---------------------------------------------------------------------
    def line_speed(self, power_w: float) -> float:
        """Engine speed, rad/s, of the engine-alone best-efficiency line at this power (numpy.interp)."""
        return ck.line_speed(self.lim.LK, self.SK, float(power_w))

    def system_speed(self, power_w: float, omega_ring: float, ring_nm: float) -> float:
        """The engine speed in MG1's window that delivers ``power_w`` at the least equivalent fuel
        power of the whole system (candidates spread over the window plus the line's own speed)."""
        return ck.system_speed(self.lim.LK, self.SK, float(power_w), float(omega_ring), float(ring_nm))

    def filtered_power_w(self, request_w: float, wheel_power_w: float, soc: float, entered: bool) -> float:
        """The engine follows a low-pass filtered power request (no speed hunting on pedal noise),
        never more than the wheels plus what the battery may absorb."""
        return ck.filtered_power(self.lim.LK, self.SK, self.SX, float(request_w), float(wheel_power_w), float(soc),
                                 bool(entered))

    def setpoint(self, regime: Regime, obs: Observation, wheel_nm: float, wheel_power_w: float, entered: bool) -> EngineSetpoint:
        return EngineSetpoint(*ck.rule_setpoint(self.lim.LK, self.SK, self.SX, REGIME_CODE[regime], float(obs.omega_mg2),
                                                float(obs.omega_engine), float(obs.soc), float(wheel_nm),
                                                float(wheel_power_w), bool(entered)))

    def operating_point(self, power_w: float, omega_ring: float, ring_nm: float) -> EngineSetpoint:
        """The system-optimal set point for ``power_w`` at this ring speed and ring torque demand."""
        return self._capped(self.system_speed(power_w, omega_ring, ring_nm), power_w, omega_ring)

    def _capped(self, omega: float, power_w: float, omega_ring: float) -> EngineSetpoint:
        """Speed kept in MG1's window, torque = power / speed capped to what MG1 can react."""
        return EngineSetpoint(*ck.capped(self.lim.LK, float(omega), float(power_w), float(omega_ring)))

"""Energy management: the strategy decides the engine operating point, the allocation never calls
back into it; ``rule`` here, ``ecms`` and ``dp`` in ``control.ecms`` and ``control.replay``
(docs/control.md, "Energy management").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from hybrid_sim.control.limits import Limits
from hybrid_sim.control import kernel as ck
from hybrid_sim.control.supervisor import SupervisorParams
from hybrid_sim.cycles import Cycle
from hybrid_sim.cycles.interp import segment_slopes

STRATEGY_NAMES: tuple[str, ...] = ("rule", "ecms", "dp")


@dataclass(frozen=True)
class EnergyParams:
    """Energy-management parameters (declared; defaults assumed and calibrated, see docs/control.md)."""

    strategy: str = "rule"                   # rule | ecms | dp
    soc_target: float = 0.60                 # charge-sustaining target at rest (Prius window centred near 60 %)
    braking_recovery_fraction: float = 0.7   # share of a stop's braking energy expected back in the battery at
                                             # first, then learnt (assumed: MG2 and battery ≈ 0.85 each way)
    recovery_learning_rate: float = 0.5      # weight of the latest braking in the learnt share (assumed)
    stop_deceleration_mps2: float = 0.5      # the stop the SOC target leaves room for, m/s² (assumed; with
                                             # stop_preview: only past the trace's last stop)
    stop_preview: bool = True                # rule: the room is for the trace's next stop (RuleStrategy.stops)
    soc_gain_w: float = 500000.0             # charge power per unit SOC error, W (1 % -> 5 kW; assumed)
    soc_integral_time_s: float = 100.0       # integral time of the SOC controller, s (assumed)
    charge_power_max_w: float = 8000.0       # SOC controller output limit, W
    engine_min_power_w: float = 6000.0       # a running engine is loaded at least this much (efficiency)
    engine_power_tau_s: float = 0.5          # low-pass time constant of a rising engine power request, s
    engine_power_tau_down_s: float = 0.1     # ... and of a falling one (the battery absorbs the lag)
    drivetrain_loss_fraction: float = 0.08   # request margin for the electric path losses
    equivalence_factor: float = 2.6          # W of fuel per W of battery power (assumed: 1 / (0.42 × 0.9))
    setpoint_period_s: float = 0.1           # the operating point is re-optimised this often, s
    ecms_soc_gain: float = 8.0               # A-ECMS: s = s0 · (1 + gain · (e + ∫e dt / T_i)) (assumed)
    ecms_soc_integral_time_s: float = 100.0  # A-ECMS: T_i, s (0: none; assumed: the rule's soc_integral_time_s)
    ecms_soc_integral_cap: float = 0.05      # A-ECMS: |∫e dt / T_i| held within this, SOC (assumed)
    ecms_soc_plan: bool = True               # A-ECMS: s0 and the SOC target from a plan over the known trace
                                             # (false: equivalence_factor and the rule strategy's target)
    ecms_switch_margin_w: float = 1500.0     # A-ECMS: hysteresis on the on/off cost comparison, W (assumed)
    ecms_preview_s: float = 4.0              # A-ECMS: the on/off decision looks this far ahead on the cycle, s
                                             # (0: the instant; assumed: about the engine's minimum run)

    def validate(self) -> None:
        if self.strategy not in STRATEGY_NAMES:
            raise ValueError(f"energy parameter strategy must be one of {', '.join(STRATEGY_NAMES)}, got {self.strategy!r}")
        if not (0.0 < self.soc_target < 1.0):
            raise ValueError(f"energy parameter soc_target must be in (0, 1), got {self.soc_target!r}")
        for name in ("stop_deceleration_mps2", "soc_gain_w", "soc_integral_time_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"energy parameter {name} must be finite and > 0, got {v!r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type == "float" and not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"energy parameter {f.name} must be finite and >= 0, got {v!r}")


class RuleStrategy:
    """Charge-sustaining rules with a speed-dependent SOC target and a system-optimal engine speed.

    The arithmetic is :mod:`hybrid_sim.control.kernel`'s (``rule_*``); ``SK`` holds the parameters
    and the best-efficiency line in its layout, ``SX`` the strategy's state."""

    def __init__(self, p, limits: Limits, params: EnergyParams, *, mass_eq_kg: float, dt_s: float,
                 cycle: Cycle | None = None, supervisor: SupervisorParams | None = None) -> None:
        """``cycle``: the trace whose next stop the SOC target leaves room for (``params.stop_preview``;
        None: the assumed stop); ``supervisor``: whose start power and low-SOC start the power
        request is read against (None: the defaults)."""
        sv = supervisor or SupervisorParams()
        self.p = params
        self.lim = limits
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
        speed from v0 >= 1 m/s to rest (<= 0.01 m/s); its deceleration a = R(v0) / (½·m_eq·v0² − E)
        gives ``kernel.braking_energy`` its own braking energy E, held within 0.05-10 m/s²
        (docs/control.md, "Energy management")."""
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
        ws, tmax = lim.full_load_speeds, lim.full_load_nm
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

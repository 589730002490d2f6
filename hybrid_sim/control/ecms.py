"""Adaptive equivalent-consumption minimisation (A-ECMS), its tables and SOC plan (docs/control.md,
"Energy management").
"""

from __future__ import annotations

import math

import numpy as np

from hybrid_sim.control.energy import EnergyParams, RuleStrategy
from hybrid_sim.control.limits import Limits
from hybrid_sim.control import kernel as ck
from hybrid_sim.control.tables import MachineTable, engine_fuel_table
from hybrid_sim.cycles import Cycle

_N_SPEED = 14
_N_TORQUE = 14
PREVIEW_STEP_S = 1.0  # spacing of the preview's samples, s: the shipped cycles' own 1 Hz sampling
PLAN_TOLERANCE = 1e-3  # the plan's equivalence factor is bisected to this (a 0.04 % step of s)


class EcmsStrategy(RuleStrategy):
    """A-ECMS; its SOC target is the plan's, or the rule strategy's (with its learnt recovery share).
    The arithmetic is :mod:`hybrid_sim.control.kernel`'s (``ecms_*``); ``EK`` holds the tables and
    the plan, ``EX`` the last decision and its age."""

    def __init__(self, p, limits: Limits, params: EnergyParams, *, mass_eq_kg: float, dt_s: float,
                 start_energy_j: float = 0.0, min_run_s: float = 2.0, cycle: Cycle | None = None) -> None:
        """``start_energy_j``: the battery energy of one engine start, J (``Allocator.start_energy_j``);
        ``min_run_s``: the engine's minimum run, s (a start's cost is spread over it without a
        preview); ``cycle``: the trace the on/off decision previews and the SOC plan covers (None: no
        preview, no plan, the assumed stop)."""
        super().__init__(p, limits, params, mass_eq_kg=mass_eq_kg, dt_s=dt_s, cycle=cycle)
        m = limits.p.limit_margin
        fuel_table = engine_fuel_table(p.engine)
        mg1_table = MachineTable(p.mg1, m)
        mg2_table = MachineTable(p.mg2, m)
        values = [0.0] * ck.N_EK
        values[ck.E_N_SPEED] = float(_N_SPEED)
        values[ck.E_N_TORQUE] = float(_N_TORQUE)
        values[ck.E_SOC_GAIN] = params.ecms_soc_gain
        values[ck.E_SWITCH_MARGIN] = params.ecms_switch_margin_w
        values[ck.E_START_COST] = start_energy_j
        values[ck.E_MIN_RUN] = min_run_s
        values[ck.E_SOC_INTEGRAL_TIME] = params.ecms_soc_integral_time_s
        values[ck.E_SOC_INTEGRAL_CAP] = params.ecms_soc_integral_cap
        values[ck.E_PREVIEW_S] = params.ecms_preview_s
        values[ck.E_PREVIEW_STEP] = PREVIEW_STEP_S
        values[ck.E_MASS_EQ] = mass_eq_kg
        values[ck.E_R_WHEEL] = p.vehicle.wheel_radius_m
        values[ck.E_MARGIN_CAP] = float(np.max(fuel_table.values))
        ck.append_columns(values, ck.E_FRAC, np.linspace(1.0 / _N_TORQUE, 1.0, _N_TORQUE))
        for slot, table in ((ck.E_FUEL, fuel_table), (ck.E_MG1_POWER, mg1_table.power),
                            (ck.E_MG2_POWER, mg2_table.power)):
            ck.append_columns(values, slot, [table.x0, table.dx, table.nx, table.y0, table.dy, table.ny],
                              np.asarray(table.values, dtype=float).ravel())
        b = p.battery
        values[ck.E_R_DIS], values[ck.E_R_CHG] = b.resistance_discharge_ohm, b.resistance_charge_ohm
        values[ck.E_OCV_N] = float(len(b.ocv_soc))
        socs, volts = np.asarray(b.ocv_soc, dtype=float), np.asarray(b.ocv_v_table, dtype=float)
        ck.append_columns(values, ck.E_OCV, socs, volts, np.diff(volts) / np.diff(socs))
        w, lo, hi = mg2_table.limit_speeds, mg2_table.limit_lower_nm, mg2_table.limit_upper_nm
        values[ck.E_MG2_LIM_N] = float(len(w))
        ck.append_columns(values, ck.E_MG2_LIM, w, lo, hi, np.diff(lo) / np.diff(w), np.diff(hi) / np.diff(w))
        if cycle is not None and len(cycle.time_s) > 1:
            ts, vs = np.asarray(cycle.time_s, dtype=float), np.asarray(cycle.speed_mps, dtype=float)
            values[ck.E_PREVIEW_N] = float(len(ts))
            ck.append_columns(values, ck.E_PREVIEW, ts, vs, np.diff(vs) / np.diff(ts))
        values[ck.E_S0] = params.equivalence_factor
        values[ck.E_CAPACITY] = b.capacity_c
        n_trace = int(values[ck.E_PREVIEW_N])
        plan = params.ecms_soc_plan and n_trace > 0
        if plan:
            ck.append_columns(values, ck.E_PLAN, [0.0] * (2 * n_trace - 1))
        self.EK = ck.as_array(values)
        if plan:
            self.EK[ck.E_S0] = self._balanced_factor(limits.LK, params.equivalence_factor, params.soc_target)
        state = [0.0] * ck.N_EX
        state[ck.EX_AGE] = math.inf
        self.EX = ck.as_array(state)

    def _balanced_factor(self, LK, s_nominal: float, soc0: float) -> float:
        """The constant equivalence factor whose plan (``kernel.ecms_plan``) ends the trace at its
        start SOC: bisection over [s_nominal / 2, 2 s_nominal] to PLAN_TOLERANCE; the plan of that
        factor stays in EK. A trace that no factor in that range balances (one the engine cannot
        help on, a reverse manoeuvre) gets no plan: s_nominal and the rule strategy's target."""
        lo, hi = 0.5 * s_nominal, 2.0 * s_nominal
        if ck.ecms_plan(LK, self.EK, lo, soc0) > 0.0 or ck.ecms_plan(LK, self.EK, hi, soc0) < 0.0:
            self.EK[ck.E_PLAN] = 0.0
            return s_nominal
        while hi - lo > PLAN_TOLERANCE:
            mid = 0.5 * (lo + hi)
            if ck.ecms_plan(LK, self.EK, mid, soc0) > 0.0:
                hi = mid
            else:
                lo = mid
        s = 0.5 * (lo + hi)
        ck.ecms_plan(LK, self.EK, s, soc0)
        return s

"""The plant's limits as the controller applies them (MG1's speed window for the engine, the torque
MG1 can react, the machines' and the battery's envelopes with margins), read by both the strategy
and the allocation; the arithmetic is ``kernel``'s on ``Limits.LK``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybrid_sim.control import kernel as ck
from hybrid_sim.model import kernel as mk
from hybrid_sim.model.kernel import M_MAP


@dataclass(frozen=True)
class LimitParams:
    """Margins kept from the plant's limits (declared; defaults assumed)."""

    soc_taper: float = 0.01                  # battery limits taper to zero over this SOC at the window's edges
    limit_margin: float = 0.98               # commands stay at or below this fraction of each limit
    mg1_speed_margin: float = 0.95           # engine speeds keep |MG1| below this fraction of its max

    def validate(self) -> None:
        if not (math.isfinite(self.soc_taper) and self.soc_taper >= 0.0):
            raise ValueError(f"limit parameter soc_taper must be finite and >= 0, got {self.soc_taper!r}")
        if not (0.5 < self.limit_margin <= 1.0 and 0.5 < self.mg1_speed_margin <= 1.0):
            raise ValueError("limit parameters limit_margin and mg1_speed_margin must be in (0.5, 1]")


class Limits:
    """Limits for one parameter set ``p`` (a ``hybrid_sim.model`` parameter set). The arithmetic is
    :mod:`hybrid_sim.control.kernel`'s; ``LK`` holds the constants in its layout."""

    def __init__(self, p, params: LimitParams) -> None:
        params.validate()
        self.p = params
        self.mg1 = p.mg1
        self.mg2 = p.mg2
        e = p.engine
        self.omega_run_min = max(e.min_running_speed_rad_s, e.firing_speed_rad_s) * 1.05
        self.omega_run_max = e.max_speed_rad_s * 0.98
        self.full_load_speeds = ws = np.linspace(self.omega_run_min, self.omega_run_max, 160)  # rad/s
        self.full_load_nm = np.array([e.max_torque_nm(w) for w in ws])  # N·m at each
        power = ws * self.full_load_nm
        self.max_power_w = float(np.max(power))
        self.max_power_omega = float(ws[int(np.argmax(power))])
        self.LK = ck.as_array(self._pack(p))

    def _pack(self, p) -> list[float]:
        """The constants in the kernel's ``LK`` layout, then the packed maps and the full-load table."""
        e, m1, m2, b, v, g = p.engine, p.mg1, p.mg2, p.battery, p.vehicle, p.gear
        values = [0.0] * ck.N_LK
        values[ck.L_I] = g.i
        values[ck.L_K2] = g.mg2_ratio
        values[ck.L_IT] = g.final_ratio
        mk.pack_machine(values, ck.L_M1, m1)
        mk.pack_machine(values, ck.L_M2, m2)
        mk.pack_engine(values, ck.L_E, e)
        values[ck.L_E_HOLD_CAP] = e.hold_capacity_nm
        values[ck.L_E_LHV_G] = e.fuel_lhv_j_per_kg / 1000.0
        mk.pack_battery(values, ck.L_B, b)
        mk.pack_vehicle(values, ck.L_V, v)
        values[ck.L_SOC_TAPER] = self.p.soc_taper
        values[ck.L_MARGIN] = self.p.limit_margin
        values[ck.L_MG1_SPEED_MARGIN] = self.p.mg1_speed_margin
        values[ck.L_RUN_MIN] = self.omega_run_min
        values[ck.L_RUN_MAX] = self.omega_run_max
        values[ck.L_MAX_POWER_W] = self.max_power_w
        values[ck.L_MAX_POWER_OMEGA] = self.max_power_omega
        for slot, packed in ((ck.L_MAP_FUEL, e.fuel_map_packed), (ck.L_M1 + M_MAP, m1.loss_map_packed),
                             (ck.L_M2 + M_MAP, m2.loss_map_packed)):
            ck.append_columns(values, slot, packed)
        values[ck.L_E_FULL_N] = float(len(e.max_torque_speed_rad_s))
        ck.append_columns(values, ck.L_E_FULL, e.max_torque_speed_rad_s, e.max_torque_nm_table)
        mk.pack_power_curve(values, ck.L_M1, m1)
        mk.pack_power_curve(values, ck.L_M2, m2)
        return values

    def _machine_block(self, machine) -> int:
        """The offset of ``machine`` (this parameter set's MG1 or MG2) in the limits layout LK."""
        if machine is self.mg1 or machine == self.mg1:
            return ck.L_M1
        if machine is self.mg2 or machine == self.mg2:
            return ck.L_M2
        raise ValueError("mg_limits_many: the machine is neither MG1 nor MG2 of this parameter set")

    def mg_limits_many(self, machine, omegas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``kernel.mg_limits`` of ``machine`` (this parameter set's MG1 or MG2) at every speed of
        ``omegas`` (rad/s): arrays of (min, max) torque, N·m, with the margin."""
        w = np.ascontiguousarray(omegas, dtype=float)
        lo, hi = np.empty_like(w), np.empty_like(w)
        ck.mg_limits_many(self.LK, self._machine_block(machine), w, lo, hi)
        return lo, hi

    def battery_limits_w(self, soc: float) -> tuple[float, float]:
        """(min, max) bus power, W, the controller allows (negative = charging); margins applied,
        and tapered to zero over the last ``soc_taper`` of the SOC window so that the window is
        never crossed within a control period (the plant's limit drops to zero beyond it)."""
        return ck.battery_limits(self.LK, float(soc))

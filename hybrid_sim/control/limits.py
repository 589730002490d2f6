"""The plant's limits as the controller applies them: MG1's speed window for the engine, the torque
MG1 can react, the machines' and the battery's envelopes with margins, and the bus power of a pair of
machine torques.

Both sides of the strategy/allocation contract read these (a strategy to choose a feasible engine
operating point, the allocation to keep every command inside them); neither calls the other here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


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
    """Limits for one parameter set ``p`` (a ``hybrid_sim.model`` parameter set)."""

    def __init__(self, p, params: LimitParams) -> None:
        params.validate()
        self.p = params
        self.eng = p.engine
        self.gear = p.gear
        self.mg1 = p.mg1
        self.mg2 = p.mg2
        self.bat = p.battery
        self.i = p.gear.i
        e = p.engine
        self.omega_run_min = max(e.min_running_speed_rad_s, e.firing_speed_rad_s) * 1.05
        self.omega_run_max = e.max_speed_rad_s * 0.98
        ws = np.linspace(self.omega_run_min, self.omega_run_max, 160)
        power = ws * np.array([e.max_torque_nm(w) for w in ws])
        self.max_power_w = float(np.max(power))
        self.max_power_omega = float(ws[int(np.argmax(power))])
        # the last battery_limits_w answer (its inputs are soc and frozen parameters: never stale)
        self._battery_limits_soc = math.nan
        self._battery_limits = (0.0, 0.0)

    def engine_speed_window(self, omega_ring: float) -> tuple[float, float]:
        """Engine speeds (rad/s) that keep MG1 within its speed limit at this ring speed and the
        engine within its running range."""
        i = self.i
        w3 = self.mg1.max_speed_rad_s * self.p.mg1_speed_margin
        lo = (i * omega_ring - w3) / (1.0 + i)
        hi = (i * omega_ring + w3) / (1.0 + i)
        return max(lo, self.omega_run_min), min(hi, self.omega_run_max)

    def engine_off_speed_floor(self, omega_ring: float) -> float:
        """Lowest speed, rad/s, of an unfuelled engine that keeps MG1 within its speed limit (0 when
        the engine may stand still)."""
        return max(0.0, (self.i * omega_ring - self.mg1.max_speed_rad_s * self.p.mg1_speed_margin) / (1.0 + self.i))

    def engine_torque_cap_nm(self, omega_engine: float, omega_ring: float) -> float:
        """Largest engine torque at this speed that the engine gives (full load, with margin) and
        MG1 can react at the sun speed it implies (M3 = -M1/(1+i) within MG1's envelope)."""
        m = self.p.limit_margin
        lo = self.mg1.torque_limits_nm(self.gear.omega_sun(omega_engine, omega_ring))[0] * m  # as mg_limits
        return min(self.eng.max_torque_nm(omega_engine) * m, -(1.0 + self.i) * lo)

    def max_power_point(self, omega_ring: float) -> tuple[float, float]:
        """(speed, torque) of the largest engine power reachable at this ring speed (engine full
        load, MG1 speed window and MG1 reaction torque)."""
        lo, hi = self.engine_speed_window(omega_ring)
        if lo > hi:
            w = self.max_power_omega
            return w, self.engine_torque_cap_nm(w, omega_ring)
        best_p, best_w, best_t = 0.0, lo, 0.0
        cap = self.engine_torque_cap_nm
        for k in range(25):
            w = lo + (hi - lo) * k / 24.0
            t = cap(w, omega_ring)
            if t * w > best_p:
                best_p, best_w, best_t = t * w, w, t
        return best_w, best_t

    def mg_limits(self, machine, omega: float) -> tuple[float, float]:
        lo, hi = machine.torque_limits_nm(omega)
        m = self.p.limit_margin
        return lo * m, hi * m

    def battery_limits_w(self, soc: float) -> tuple[float, float]:
        """(min, max) bus power, W, the controller allows (negative = charging); margins applied,
        and tapered to zero over the last ``soc_taper`` of the SOC window so that the window is
        never crossed within a control period (the plant's limit drops to zero beyond it)."""
        if soc == self._battery_limits_soc:  # a pure function of soc, asked several times per period
            return self._battery_limits
        b = self.bat
        m = self.p.limit_margin
        w = self.p.soc_taper
        lo, hi = -b.max_charge_power_w * m, b.max_discharge_power_w * m
        if w > 0.0:
            lo *= min(1.0, max(0.0, (b.soc_max - soc) / w))
            hi *= min(1.0, max(0.0, (soc - b.soc_min) / w))
        plo, phi = b.power_limits_w(soc)
        self._battery_limits_soc, self._battery_limits = soc, (max(lo, plo), min(hi, phi))
        return self._battery_limits

    def bus_power_w(self, omega_mg1: float, mg1_nm: float, omega_mg2: float, mg2_nm: float) -> float:
        """Battery terminal power, W, for these machine torques (aux load included)."""
        return (
            self.mg1.electric_power_w(omega_mg1, mg1_nm)
            + self.mg2.electric_power_w(omega_mg2, mg2_nm)
            + self.bat.aux_load_w
        )

    def mg2_torque_for_bus_power(self, target_w: float, omega_mg1: float, mg1_nm: float, omega_mg2: float, mg2_nm: float) -> float:
        """The MG2 torque nearest ``mg2_nm`` (same sign side) at which the bus power equals ``target_w``
        (bisection on the monotonic P_e(T) of MG2)."""
        fixed = self.mg1.electric_power_w(omega_mg1, mg1_nm) + self.bat.aux_load_w
        lo, hi = (0.0, mg2_nm) if mg2_nm >= 0.0 else (mg2_nm, 0.0)
        f = lambda t: fixed + self.mg2.electric_power_w(omega_mg2, t) - target_w  # noqa: E731
        flo, fhi = f(lo), f(hi)
        if flo * fhi > 0.0:
            return lo if abs(flo) < abs(fhi) else hi
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            fm = f(mid)
            if (fm > 0.0) == (fhi > 0.0):
                hi, fhi = mid, fm
            else:
                lo, flo = mid, fm
        return lo if abs(flo) <= abs(fhi) else hi

"""The SOC correction (SAE J1711 style), one definition for ``run``, ``analyze`` and every report:
the fuel corrected by the stored-energy change at the run's own fuel cost of stored energy
c = (Σ P_fuel / Σ ω_e·T_e) / η_store, J/J (docs/control.md, "The SOC correction").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FLAG_SHARE = 0.01          # |stored energy change| / fuel energy above this: the run is flagged
BALANCE_TOLERANCE = 0.005  # --soc-balance iterates until |ΔSOC| <= this
_D_TORQUE_NM = 1.0         # the torque step of the marginal derivative


@dataclass(frozen=True)
class SocCorrection:
    """The corrected fuel of one run and how it was obtained."""

    fuel_g: float                      # corrected to zero net stored-energy change
    stored_energy_change_j: float      # battery chemical energy gained (> 0) or spent (< 0), J
    marginal_fuel_per_stored: float    # J of fuel per J stored (the run's cost of stored energy, above)
    energy_share: float                # |stored energy change| / fuel energy (inf without fuel)
    flagged: bool                      # energy_share > FLAG_SHARE

    def as_dict(self) -> dict[str, float | bool]:
        return {"fuel_g_soc_corrected": self.fuel_g, "stored_energy_change_j": self.stored_energy_change_j,
                "marginal_fuel_per_stored": self.marginal_fuel_per_stored, "soc_energy_share": self.energy_share,
                "soc_flagged": self.flagged}


def _storage_path_at(p, w_e, t_e, w3, m3, w2, m2, soc) -> np.ndarray:
    """Stored energy gained per unit of extra engine shaft energy, J/J, for one more N·m of engine
    torque at these operating points (arrays of equal length, SI; nan where the extra torque would
    not charge the battery), from the components' own functions on arrays."""
    g, b = p.gear, p.battery
    i, k2 = g.i, g.mg2_ratio
    dt = _D_TORQUE_NM
    d3 = -dt / (1.0 + i)
    d2 = i * d3 / k2
    pe3, pe2 = p.mg1.electric_power_w(w3, m3), p.mg2.electric_power_w(w2, m2)
    d_bus = (p.mg1.electric_power_w(w3, m3 + d3) - pe3 + p.mg2.electric_power_w(w2, m2 + d2) - pe2)
    bus = pe3 + pe2 + b.aux_load_w
    v_oc, current = b.ocv_v(soc), b.current_a(soc, bus)
    d_stored = d_bus * v_oc / np.maximum(v_oc - 2.0 * b.resistance_ohm(current) * current, 1e-6 * v_oc)
    d_shaft = w_e * dt
    ok = (d_stored < 0.0) & (d_shaft > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(ok, -d_stored / d_shaft, math.nan)


def _cost_of(fuel_j: float, shaft_j: float, path: np.ndarray, weights: np.ndarray) -> float:
    """J of fuel per J stored: the engine's mean fuel per shaft energy over the path's mean
    (weighted) share of extra shaft energy that reaches the store; nan if nothing charges."""
    finite = np.isfinite(path)
    if not finite.any() or shaft_j <= 0.0:
        return math.nan
    return float(fuel_j / shaft_j / np.average(path[finite], weights=weights[finite]))


def marginal_fuel_per_stored(p, omega_engine, engine_nm, omega_mg1, mg1_nm, omega_mg2, mg2_nm, soc) -> float:
    """The run's fuel cost of stored energy, J/J (arrays of equal length, SI): the engine's mean
    fuel per shaft energy over its fuelled samples, over the fuel-weighted mean share of extra
    shaft energy that the split stores at those operating points. A run that never fuels the
    engine is valued at its best-efficiency point, car at rest."""
    w_e, t_e = np.asarray(omega_engine, float), np.asarray(engine_nm, float)
    fired = (t_e > 0.0) & (w_e >= p.engine.firing_speed_rad_s)
    idx = np.flatnonzero(fired)
    if idx.size > 4000:  # the weighted mean of a long run: every k-th fuelled sample is plenty
        idx = idx[:: int(math.ceil(idx.size / 4000))]
    w, t = w_e[idx], t_e[idx]
    fuel = p.engine.fuel_power_w(w, t)
    path = _storage_path_at(p, w, t, np.asarray(omega_mg1, float)[idx], np.asarray(mg1_nm, float)[idx],
                            np.asarray(omega_mg2, float)[idx], np.asarray(mg2_nm, float)[idx], np.asarray(soc, float)[idx])
    cost = _cost_of(float(np.sum(fuel)), float(np.sum(w * t)), path, fuel)
    if math.isfinite(cost):
        return cost
    e, g = p.engine, p.gear
    ws = np.linspace(max(e.min_running_speed_rad_s, e.firing_speed_rad_s) * 1.05, e.max_speed_rad_s * 0.98, 40)
    best = min(ws, key=lambda x: e.bsfc_g_per_kwh(x, e.best_efficiency_torque_nm(x)))
    tq = e.best_efficiency_torque_nm(best)
    one = np.ones(1)
    path = _storage_path_at(p, best * one, tq * one, best * (1.0 + g.i) * one, -tq / (1.0 + g.i) * one, 0.0 * one,
                            0.0 * one, 0.5 * (p.battery.soc_min + p.battery.soc_max) * one)
    return _cost_of(float(e.fuel_power_w(best, tq)), best * tq, path, one)


def stored_energy_change_j(p, soc_start: float, soc_end: float) -> float:
    """Battery chemical energy gained from soc_start to soc_end, J: Q·∫V_oc dSOC."""
    socs = np.linspace(soc_start, soc_end, 33)
    v = p.battery.ocv_v(socs)
    return float(p.battery.capacity_c * np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(socs)))


def correct_series(p, series: dict[str, np.ndarray], fuel_g: float, stored_change_j: float | None = None) -> SocCorrection:
    """The correction of a run given as time series with the keys of ``hybrid_sim.sim.headless``
    (omega_engine, engine_nm, omega_mg1, mg1_nm, omega_mg2, mg2_nm, soc). ``stored_change_j``:
    from the energy ledger when known, else from the SOC change. The corrected fuel, g:
    fuel_g − 1000·stored_change_j·c/LHV, c the run's cost of stored energy (J/J)."""
    soc = series["soc"]
    if stored_change_j is None:
        stored_change_j = stored_energy_change_j(p, float(soc[0]), float(soc[-1]))
    marginal = marginal_fuel_per_stored(p, series["omega_engine"], series["engine_nm"], series["omega_mg1"],
                                        series["mg1_nm"], series["omega_mg2"], series["mg2_nm"], soc)
    lhv = p.engine.fuel_lhv_j_per_kg
    fuel_j = fuel_g * lhv / 1000.0
    share = abs(stored_change_j) / fuel_j if fuel_j > 0 else (0.0 if stored_change_j == 0 else math.inf)
    return SocCorrection(fuel_g - 1000.0 * stored_change_j * marginal / lhv, stored_change_j, marginal, share,
                         share > FLAG_SHARE)

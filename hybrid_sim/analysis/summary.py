"""The figures of a headless run (:func:`summarize`, ``run --json``) and that summary as an
:class:`~.metrics.AnalysisResult` for the one :func:`~.metrics.format_summary`."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np

from hybrid_sim.control.regimes import REGIME_CODE, REGIMES, Regime

from .metrics import (AnalysisResult, accumulated, fuel_economy, fuel_volume_l, ledger_figures, regime_times,
                      speed_error_figures)
from .performance import OVERSPEED_MEMBERS, max_speeds_rad_s, overspeed_seconds, performance_figures


def economy(p: Any, fuel_g: float, distance_m: float) -> tuple[float, float]:
    """(L/100 km, US mpg) of ``fuel_g`` grams of the vehicle ``p``'s fuel over ``|distance_m|``
    metres (inf where undefined)."""
    l100, mpg = fuel_economy(fuel_g, p.engine.fuel_density_kg_per_l, abs(distance_m))
    return (np.inf if l100 is None else l100), (np.inf if mpg is None else mpg)


def summarize(p: Any, cycle: Any, series: dict[str, np.ndarray], codes: np.ndarray, dt_s: float) -> dict[str, Any]:
    """Distance, fuel (g, L/100 km, US mpg), SOC start/end, time per regime (as a bag's, to the
    last sample), speed error, transitions of a run sampled every ``dt_s`` (the control period), s;
    ``codes``: each sample's regime, its index in ``control.regimes.REGIMES`` (int64)."""
    dist = accumulated(series["distance_m"])
    fuel_g = accumulated(series["fuel_g"])
    density = p.engine.fuel_density_kg_per_l
    l100, mpg = economy(p, fuel_g, dist)
    speed, target = series["speed_mps"], series["target_mps"]
    error_max, error_rms, _ = speed_error_figures(speed, target)
    sat = series["saturated"] > 0.5
    able = able_mask(sat, int(round(3.0 / dt_s)))
    names = [rg.value for rg in REGIMES]
    changed = codes[1:] != codes[:-1]
    changes = np.flatnonzero(np.concatenate(([True], changed))) if len(codes) else np.zeros(0, dtype=np.int64)
    t_s = series["t_s"]
    times, entries = regime_times(t_s[changes], [names[c] for c in codes[changes].tolist()], float(t_s[-1]))
    transitions = len(changes) - 1
    start = REGIME_CODE[Regime.ENGINE_START]
    short = short_stays(codes, changes, dt_s, start)
    speeds = {name: series[f"omega_{name}"] for name in OVERSPEED_MEMBERS}
    return {
        **performance_figures(series["t_s"], series["speed_mps"]),
        "overspeed_s": overspeed_seconds(series["t_s"], speeds, max_speeds_rad_s(p)),
        "vehicle": p.name,
        "cycle": cycle.name,
        "duration_s": float(series["t_s"][-1]),
        "distance_m": dist,
        "fuel_g": fuel_g,
        "fuel_l": fuel_volume_l(fuel_g, density),
        "fuel_density_kg_l": density,
        "fuel_l_per_100km": l100,
        "mpg_us": mpg,
        "soc_start": float(series["soc"][0]),
        "soc_end": float(series["soc"][-1]),
        "regime_time_s": {rg.value: times.get(rg.value, 0.0) for rg in Regime},
        "regime_count": entries,
        "transitions": transitions,
        "engine_starts": int(np.count_nonzero(changed & (codes[1:] == start))),
        "short_stays": short,  # stays under 1 s (engine start excepted): regime chatter
        "speed_error_max_mps": error_max,
        "speed_error_rms_mps": error_rms,
        "speed_error_max_able_mps": speed_error_figures(speed[able], target[able])[0] if able.any() else 0.0,
        "limited_time_s": float(np.sum(sat) * dt_s),
    }


def able_mask(saturated: np.ndarray, k: int) -> np.ndarray:
    """Where the speed error counts ("where physically able"): not while the powertrain is at its
    limits (``saturated``), nor for the ``k`` samples from a saturated one on (it included): the
    samples whose last ``k`` (at least 1) hold no saturated one."""
    so_far = np.concatenate(([0], np.cumsum(saturated, dtype=np.int64)))
    end = np.arange(1, len(saturated) + 1)
    return so_far[end] == so_far[np.maximum(end - max(k, 1), 0)]


def short_stays(codes: np.ndarray, changes: np.ndarray, dt_s: float, excepted: int) -> int:
    """Stays under 1 s of a regime sequence (``codes``, one per sample of ``dt_s`` s; a stay begins at
    each index of ``changes``), the first and last (cut by the run's ends) and those of regime
    ``excepted`` aside. A stay of n samples lasts dt_s added n times (in order, as a running total)."""
    if len(changes) < 3:
        return 0
    lengths = np.diff(np.concatenate((changes, [len(codes)])))[1:-1]
    durations = np.cumsum(np.full(int(lengths.max()), dt_s))  # durations[n - 1]: n samples
    return int(np.count_nonzero((durations[lengths - 1] < 1.0) & (codes[changes[1:-1]] != excepted)))


def result_from_summary(s: dict[str, Any]) -> AnalysisResult:
    """A headless run's summary (:func:`summarize`, with the SOC correction and the loop statistics
    ``run_headless`` adds) as an AnalysisResult without a bag: figures that need one stay None."""
    names = {f.name for f in fields(AnalysisResult)}
    res = AnalysisResult(bag="", vehicle_source="run", fuel_density_source=f"vehicle:{s['vehicle']}",
                         fuel_soc_balanced_g=s.get("fuel_g_corrected"), **{k: v for k, v in s.items() if k in names})
    duration = s["duration_s"]
    res.regime_time_s = {k: v for k, v in s["regime_time_s"].items() if v > 0.0}
    res.regime_share = {k: (v / duration if duration > 0 else 0.0) for k, v in res.regime_time_s.items()}
    res.clamped_steps = s.get("clamped_steps") or None
    ledger = s.get("ledger_j")
    if ledger is not None:
        ledger_figures(res, dict(ledger))
    if "fuel_g_soc_corrected" in s:
        res.battery_energy_change_j = -s["stored_energy_change_j"]
        res.battery_energy_source = "ledger" if ledger and "battery_chemical_j" in ledger else "soc"
        res.fuel_soc_corrected_g = s["fuel_g_soc_corrected"]
        res.fuel_soc_corrected_l_per_100km, res.mpg_us_soc_corrected = fuel_economy(
            s["fuel_g_soc_corrected"], s["fuel_density_kg_l"], s["distance_m"])
    loop = s.get("loop") or {}
    res.loop_overruns, res.loop_steps, res.loop_mode = loop.get("overruns"), loop.get("steps"), loop.get("mode")
    return res

"""Scoring a recorded run (its analysis) against the DP's fuel floor (``hybrid-sim analyze BAG
--optimal [FILE]``; docs/control.md, "Scoring a run")."""

from __future__ import annotations

from typing import Any

import numpy as np

from hybrid_sim.analysis.errors import AnalysisError
from hybrid_sim.analysis.metrics import AnalysisResult, load_vehicle, operating_points
from hybrid_sim.analysis.series import RunData
from hybrid_sim.analysis.soc import correct_series
from hybrid_sim.optimal.dp import solve
from hybrid_sim.optimal.trajectory import Trajectory, TrajectoryError


def driven_cycle(run: RunData):
    """The speed trace the car drove (odometry, 1 s samples from 0) as a ``hybrid_sim.cycles.Cycle``."""
    from hybrid_sim.cycles import Cycle

    od = run.odometry
    if od is None or len(od) < 2:
        raise AnalysisError(f"{run.path}: --optimal needs /odometry (the speed the car drove)")
    t = od.t_s - od.t_s[0]
    grid = np.arange(0.0, np.floor(t[-1]) + 1.0)
    if grid.size < 2:
        raise AnalysisError(f"{run.path}: --optimal needs at least 2 s of odometry")
    v = np.maximum(np.interp(grid, t, od["speed_mps"]), 0.0)
    return Cycle(f"{run.path.name} (driven)", grid, v)


def onsets(on: np.ndarray) -> int:
    """The rising edges of a boolean series, a first True counted."""
    return int(np.sum(on[1:] & ~on[:-1]) + (1 if on.size and on[0] else 0))


def score(run: RunData, res: AnalysisResult, file: str, vehicle: str | None = None) -> tuple[dict[str, Any], Any]:
    """(figures, trajectory) of ``analyze --optimal [FILE]``: the run scored against the trajectory FILE
    or, with an empty FILE, the DP computed for the driven trace, with the vehicle named in the bag
    (or ``vehicle``). AnalysisError when any of these is missing."""
    params = load_vehicle(vehicle or res.vehicle)
    if params is None:
        raise AnalysisError(f"{run.path}: --optimal needs the vehicle's parameters: "
                            + (f"cannot load {vehicle!r}" if vehicle else "none named in the bag (give --vehicle NAME)"))
    trajectory = None
    if file:
        try:
            trajectory = Trajectory.read(file)
        except TrajectoryError as exc:
            raise AnalysisError(str(exc)) from None
        trajectory.summary.setdefault("source", file)
    try:
        if res.fuel_g is None or res.soc_start is None:
            raise AnalysisError(f"{run.path}: --optimal needs the fuel and battery topics")
        driven = driven_cycle(run)
        if trajectory is None:
            soc0 = min(max(res.soc_start, params.battery.soc_min + 0.01), params.battery.soc_max - 0.01)
            trajectory = solve(params, driven, soc_start=soc0)
        elif abs(float(trajectory["t_s"][-1]) - driven.duration_s) > 2.0:
            raise AnalysisError(f"{run.path}: the optimal trajectory lasts {float(trajectory['t_s'][-1]):.0f} s, "
                                f"the run {driven.duration_s:.0f} s (compute it for the same cycle or window)")
        floor = float(trajectory.summary["fuel_g"])
        fuel = res.fuel_soc_corrected_g
        if fuel is None:  # the bag did not name the vehicle: the one SOC correction with the given one
            points = operating_points(run)
            if points is None or res.soc_end is None:
                raise AnalysisError(f"{run.path}: --optimal needs the joint states and the battery to correct the "
                                    "fuel for the SOC")
            fuel = correct_series(params, points, res.fuel_g).fuel_g
        km = (res.distance_m or 0.0) / 1000.0
        j = run.joints  # engine starts: onsets of positive engine torque (the joint states' effort)
        starts = onsets(np.nan_to_num(j["effort.engine"]) > 0.0) if j is not None and "effort.engine" in j.fields else None
        opt_starts = onsets(trajectory["engine_on"] > 0.5)
        opt_km = float(trajectory.summary.get("distance_m", 0.0)) / 1000.0
        return {
            "fuel_vs_optimal": fuel / floor if floor > 0 else None,
            "optimal_fuel_g": floor,
            "optimal_fuel_l_per_100km": trajectory.summary.get("fuel_l_per_100km"),
            "optimal_source": trajectory.summary.get("source", "computed for the driven trace"),
            "run_fuel_g_soc_corrected": fuel,
            "charge_balance_soc": (res.soc_end - res.soc_start) if res.soc_end is not None else None,
            "engine_starts": starts,
            "engine_starts_per_km": (starts / km) if (starts is not None and km > 0) else None,
            "optimal_engine_starts_per_km": (opt_starts / opt_km) if opt_km > 0 else None,
            "tracking_error_rms_mps": res.speed_error_rms_mps,
            "tracking_error_max_mps": res.speed_error_max_mps,
        }, trajectory
    except ValueError as exc:
        raise AnalysisError(f"{run.path}: {exc}") from None

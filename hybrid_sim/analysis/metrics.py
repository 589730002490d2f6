"""The figures of a recorded run (:class:`AnalysisResult`) from :class:`RunData`; definitions in
docs/analysis.md. A figure that needs a topic the bag lacks is ``None``, never a crash."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from hybrid_sim.bag.record import CONTROLLER_KEY, VEHICLE_KEY, VEHICLE_YAML_KEY
from hybrid_sim.interface.topics import LEDGER_STATUS, LOOP_STATUS

from .series import RunData
from .soc import correct_series, stored_energy_change_j

GASOLINE_DENSITY_KG_L = 0.745
"""Gasoline density (EPA test fuel), kg/L, used when the bag does not say otherwise (the fuel
topic's g/L ratio, then the vehicle's parameters, take precedence)."""

METRES_PER_MILE = 1609.344
LITRES_PER_US_GALLON = 3.785411784


def accumulated(samples: np.ndarray) -> float:
    """What a cumulative quantity (the odometer, m; the fuel used, g) gained over a run's samples:
    the last minus the first."""
    return float(samples[-1] - samples[0])


def fuel_volume_l(fuel_g: float, density_kg_l: float) -> float:
    """The volume, L, of ``fuel_g`` grams of a fuel of ``density_kg_l``."""
    return fuel_g / (density_kg_l * 1000.0)


def speed_error_figures(speed_mps: np.ndarray, target_mps: np.ndarray) -> tuple[float, float, float]:
    """(max |e|, rms e, mean e), m/s, of the speed error e = speed − target over samples taken at the
    same instants (at least one)."""
    e = speed_mps - target_mps
    return float(np.max(np.abs(e))), float(np.sqrt(np.mean(e * e))), float(np.mean(e))


def fuel_economy(fuel_g: float, density_kg_l: float, distance_m: float) -> tuple[float | None, float | None]:
    """(L/100 km, US mpg) of ``fuel_g`` grams of a fuel of ``density_kg_l`` over ``distance_m``
    metres: L/100 km None without distance, mpg None without fuel (infinite)."""
    fuel_l = fuel_volume_l(fuel_g, density_kg_l)
    l_per_100km = 100.0 * fuel_l / (distance_m / 1000.0) if distance_m > 0 else None
    mpg = (distance_m / METRES_PER_MILE) / (fuel_l / LITRES_PER_US_GALLON) if fuel_l > 0 else None
    return l_per_100km, mpg


@dataclass
class AnalysisResult:
    """The summary of one bag. SI units; SOC as a fraction 0–1; None = unavailable."""

    bag: str  # "" for a headless run that was not recorded
    cycle: str | None = None  # the cycle's name (headless runs; a bag does not record it)
    duration_s: float | None = None
    distance_m: float | None = None
    fuel_g: float | None = None
    fuel_l: float | None = None
    fuel_l_per_100km: float | None = None
    mpg_us: float | None = None
    fuel_density_kg_l: float | None = None
    fuel_density_source: str | None = None
    soc_start: float | None = None
    soc_end: float | None = None
    battery_energy_change_j: float | None = None  # net energy drawn from the battery (> 0 = discharged)
    battery_energy_source: str | None = None  # "ledger" (battery_chemical_j) or "soc" (ΔSOC·Ah·V)
    fuel_soc_corrected_g: float | None = None  # hybrid_sim.analysis.soc
    marginal_fuel_per_stored: float | None = None  # J of fuel per J stored, at the run's operating points
    soc_energy_share: float | None = None  # |stored energy change| / fuel energy
    soc_flagged: bool | None = None  # soc_energy_share > 1 % (SAE J1711 tolerance)
    fuel_soc_corrected_l_per_100km: float | None = None
    mpg_us_soc_corrected: float | None = None
    energy_j: dict[str, float] | None = None  # by component (see docs)
    ledger_j: dict[str, float] | None = None  # every ledger entry, change over the bag
    energy_residual_rel: float | None = None
    regime_time_s: dict[str, float] | None = None
    regime_share: dict[str, float] | None = None
    regime_count: dict[str, int] | None = None
    speed_error_max_mps: float | None = None
    speed_error_rms_mps: float | None = None
    speed_error_mean_mps: float | None = None
    # headless runs only (analysis.summary): from the controller's saturation flag and every period's regime
    speed_error_max_able_mps: float | None = None  # not while the powertrain is at its limits, nor 3 s after
    limited_time_s: float | None = None  # time at the powertrain's limits
    transitions: int | None = None
    engine_starts: int | None = None
    short_stays: int | None = None  # stays under 1 s (engine start excepted)
    clamped_steps: dict[str, int] | None = None  # steps the plant clamped a command, by limit
    soc_balance: str | None = None  # --soc-balance: "iterated" (re-run to |ΔSOC| <= 0.5 %) or "corrected"
    soc_runs: int | None = None
    fuel_soc_balanced_g: float | None = None
    kinematic_residual_max_rad_s: float | None = None
    kinematic_residual_rms_rad_s: float | None = None
    gear_ratio_i: float | None = None
    final_ratio: float | None = None
    gear_ratio_source: str | None = None  # "diagnostics", "bag record", "vehicle:<name>", "least_squares"
    vehicle: str | None = None
    vehicle_source: str | None = None  # "bag record" (its parameter set), "bag" (named in it) or "gear ratios" (inferred)
    strategy: str | None = None  # energy management of the bag's controller record ("rule", "ecms", "dp")
    soc_target: float | None = None  # the charge-sustaining SOC target of the bag's controller record, 0..1
    loop_period_mean_s: float | None = None
    loop_period_std_s: float | None = None
    loop_period_min_s: float | None = None
    loop_period_max_s: float | None = None
    log_period_mean_s: float | None = None
    log_period_std_s: float | None = None
    log_period_max_s: float | None = None
    publish_periods: dict[str, dict[str, float]] | None = None  # topic -> mean/std/min/max of stamp diffs, s
    loop_overruns: int | None = None
    loop_steps: int | None = None
    loop_mode: str | None = None
    # performance and speed limits (performance.py): km/h, s; overspeed_s = seconds above the maximum
    # speed per member {"engine", "mg1", "mg2"}, from the recorded shaft speeds and the vehicle's limits
    top_speed_kmh: float | None = None
    accel_0_60mph_s: float | None = None
    accel_0_100kmh_s: float | None = None
    overspeed_s: dict[str, float] | None = None
    truncated: bool = False  # read with allow_truncated from a file without a summary
    message_counts: dict[str, int] = field(default_factory=dict)
    unavailable: dict[str, str] = field(default_factory=dict)  # figure -> why

    def to_json_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (non-finite floats become None)."""
        return jsonable(asdict(self))


def jsonable(x: Any) -> Any:
    """A JSON-safe copy of ``x``: dict keys as strings, tuples as lists, numpy scalars as Python
    numbers, non-finite floats as None."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _custom_data(run: RunData, key: str) -> Any:
    """The value of ``key`` in the ``custom_data`` of the bag's metadata.yaml, or None."""
    custom = (run.metadata or {}).get("custom_data")
    return custom.get(key) if isinstance(custom, dict) else None


def _statuses(run: RunData, name: str) -> list[dict[str, str]]:
    """The diagnostics status ``name`` ({key: value}) of each sampled message that has it, in time order."""
    return [statuses[name] for _, statuses in run.diagnostics if name in statuses]


def _vehicle_name(run: RunData) -> str | None:
    """The vehicle named in the bag: a ``powertrain/params`` status's ``vehicle``, else the
    metadata's ``custom_data`` ``hybrid_sim/vehicle`` (docs/analysis.md)."""
    for st in _statuses(run, "powertrain/params"):
        if st.get("vehicle"):
            return st["vehicle"]
    name = _custom_data(run, VEHICLE_KEY)
    return str(name) if name else None


def recorded_vehicle(run: RunData):
    """The parameter set the bag records (``custom_data`` ``hybrid_sim/vehicle_yaml`` of its
    metadata.yaml: the run's ``/powertrain/vehicle``), or None (older bags, or a record that does not load)."""
    text = _custom_data(run, VEHICLE_YAML_KEY)
    if not isinstance(text, str) or not text:
        return None
    from hybrid_sim.model.errors import ModelError
    from hybrid_sim.model.params import parameter_warnings_ignored, params_from_mapping
    from hybrid_sim.safe_yaml import YamlError, load_yaml

    try:
        with parameter_warnings_ignored():  # the model's business, not the analysis'
            return params_from_mapping(load_yaml(text, "the bag's vehicle record"), source_path=f"{run.path} (custom_data)")
    except (ModelError, YamlError, ValueError):
        return None


def recorded_controller(run: RunData) -> dict[str, Any] | None:
    """The controller settings the bag records (``custom_data`` ``hybrid_sim/controller``: the run's
    ``/controller/config``, the fields of ``ControllerSettings``), or None (older bags, or a record
    that is not a mapping)."""
    text = _custom_data(run, CONTROLLER_KEY)
    if not isinstance(text, str) or not text:
        return None
    from hybrid_sim.safe_yaml import YamlError, load_yaml

    try:
        settings = load_yaml(text, "the bag's controller record")
    except YamlError:
        return None
    return settings if isinstance(settings, dict) else None


def load_vehicle(name: str | None):
    """The parameter set named ``name`` (shipped name or YAML path), or None if it cannot be loaded."""
    if not name:
        return None
    from hybrid_sim.model import load_params
    from hybrid_sim.model.params import parameter_warnings_ignored

    try:
        with parameter_warnings_ignored():
            return load_params(name)
    except Exception:  # noqa: BLE001 - unknown vehicle name or a model error: figures fall back to the bag's data
        return None


def gear_from_bag(run: RunData, p: Any, vehicle_source: str) -> tuple[float | None, float | None, str | None]:
    """(i, i_t, source) of the bag: its ``powertrain/params`` status (docs/analysis.md, ``gear_ratio_i``),
    else those of ``p``, the bag's vehicle (source ``vehicle_source``), if known."""
    for st in _statuses(run, "powertrain/params"):
        if "gear_ratio" in st:
            try:
                i = float(st["gear_ratio"])
                it = st.get("final_ratio", st.get("final_drive"))
                return i, (float(it) if it is not None else None), "diagnostics"
            except ValueError:
                break
    if p is not None:
        return float(p.gear.i), float(p.gear.final_ratio), vehicle_source
    return None, None, None


def infer_vehicle(i: float | None, i_t: float | None, rel_tol: float = 1e-6):
    """The shipped vehicle whose (i, i_t) equal the estimated ones (to ``rel_tol``), if exactly one does."""
    if i is None or i_t is None:
        return None
    from hybrid_sim.model.params import SHIPPED_VEHICLES

    found = []
    for name in SHIPPED_VEHICLES:
        p = load_vehicle(name)
        if p is None:
            continue
        if abs(p.gear.i - i) <= rel_tol * abs(p.gear.i) and abs(p.gear.final_ratio - i_t) <= rel_tol * abs(p.gear.final_ratio):
            found.append(p)
    return found[0] if len(found) == 1 else None


def _least_squares_gear(w1: np.ndarray, w3: np.ndarray, ww: np.ndarray) -> tuple[float | None, float | None, np.ndarray]:
    """(i, i_t, residuals) of ω3 = (1+i)·ω1 − (i·i_t)·ω_wheel (eq. 4, ω4 = i_t·ω_wheel) fitted by least
    squares, trimmed once (docs/analysis.md, ``gear_ratio_i``); i, i_t None where not identifiable."""
    A = np.column_stack([w1, -ww])
    b = w3
    coef, *_ = np.linalg.lstsq(A, b, rcond=None)
    r = b - A @ coef
    thr = max(10.0 * float(np.median(np.abs(r))), 1e-9)
    keep = np.abs(r) <= thr
    if 2 <= keep.sum() < r.size:
        coef, *_ = np.linalg.lstsq(A[keep], b[keep], rcond=None)
        r = b - A @ coef
    sv = np.linalg.svd(A[keep] if keep.sum() >= 2 else A, compute_uv=False)
    alpha, beta = float(coef[0]), float(coef[1])
    identifiable = sv.size == 2 and sv[0] > 0 and sv[1] / sv[0] > 1e-9
    if not identifiable:
        return None, None, r
    i = alpha - 1.0
    it = beta / i if abs(i) > 1e-12 else None
    return i, it, r


def regime_stays(t: Any, names: list[str], end_s: float) -> list[tuple[float, float, str]]:
    """(start s, stop s, regime) of each stay of a run whose regime became ``names[k]`` at ``t[k]``
    s: each stay ends at the next change, the last at ``end_s``; clipped to [0, end_s]."""
    out = []
    for k, name in enumerate(names):
        start = max(float(t[k]), 0.0)
        stop = float(t[k + 1]) if k + 1 < len(names) else end_s
        out.append((start, min(max(stop, start), end_s) if end_s >= start else start, name))
    return out


def regime_times(t: Any, names: list[str], end_s: float) -> tuple[dict[str, float], dict[str, int]]:
    """(time in each regime s, entries into each) of the stays of :func:`regime_stays`."""
    times: dict[str, float] = {}
    counts: dict[str, int] = {}
    prev = None
    for start, stop, name in regime_stays(t, names, end_s):
        times[name] = times.get(name, 0.0) + (stop - start)
        if name != prev:
            counts[name] = counts.get(name, 0) + 1
        prev = name
    return times, counts


def _ledger(run: RunData) -> tuple[dict[str, float], dict[str, float]] | None:
    """The first and the last energy ledger of the bag: /powertrain/ledger (numeric, every state),
    else the ``powertrain/ledger`` status of the diagnostics (bags before that topic)."""
    if run.ledger:
        return run.ledger[0][1], run.ledger[-1][1]
    ledgers = []
    for st in _statuses(run, LEDGER_STATUS):
        vals = {}
        for k, v in st.items():
            try:
                vals[k] = float(v)
            except ValueError:
                continue
        if st:
            ledgers.append(vals)
    return (ledgers[0], ledgers[-1]) if ledgers else None


def operating_points(run: RunData) -> dict[str, np.ndarray] | None:
    """Engine and machine speeds and torques from the joint states, with the SOC at their stamps
    (the inputs of ``hybrid_sim.analysis.soc.correct_series``), or None if the bag lacks them."""
    j, b = run.joints, run.battery
    names = ("engine", "mg1", "mg2")
    if j is None or b is None or len(j) == 0 or len(b) == 0:
        return None
    if not all(f"velocity.{n}" in j.fields and f"effort.{n}" in j.fields for n in names):
        return None
    soc = np.interp(j.t_s, b.t_s, b["soc"])
    out = {"soc": soc}
    for n in names:
        out[f"omega_{n}"] = np.nan_to_num(j[f"velocity.{n}"])
        out[f"{n}_nm"] = np.nan_to_num(j[f"effort.{n}"])
    return out


def ledger_figures(res: AnalysisResult, delta: dict[str, float]) -> None:
    """Set ``res.ledger_j`` to ``delta``, the energy ledger's change over the run (J by entry), and
    from it the energy by component (``energy_j``) and the ledger's relative closure."""
    res.ledger_j = delta
    g = lambda *ks: sum(delta.get(k, 0.0) for k in ks) if any(k in delta for k in ks) else None  # noqa: E731
    energy = {
        "fuel": g("fuel_chemical_j"),
        "engine": g("engine_shaft_j"),
        "mg1": g("mg1_shaft_j"),
        "mg1_electric": g("mg1_electric_j"),
        "mg2": g("mg2_shaft_j"),
        "mg2_electric": g("mg2_electric_j"),
        "battery": g("battery_chemical_j"),
        "battery_terminal": g("battery_terminal_j"),
        "road_loads": g("rolling_j", "aero_j", "grade_j"),
        "brakes": g("brake_j"),
        "losses": g("engine_loss_j", "mg1_loss_j", "mg2_loss_j", "battery_loss_j", "lock_friction_j", "transaxle_loss_j"),
        "aux": g("aux_load_j"),
        "kinetic_change": g("kinetic_change_j"),
        "residual": g("residual_j"),
    }
    res.energy_j = {k: v for k, v in energy.items() if v is not None}
    if "residual_j" in delta:
        scale_keys = ("engine_shaft_j", "mg1_shaft_j", "mg2_shaft_j", "rolling_j", "aero_j", "grade_j",
                      "brake_j", "lock_friction_j", "transaxle_loss_j", "kinetic_change_j")
        scale = sum(abs(delta.get(k, 0.0)) for k in scale_keys)
        if scale == 0.0:  # a ledger without the mechanical terms: relative to the energy sources
            scale = abs(delta.get("fuel_chemical_j", 0.0)) + abs(delta.get("battery_chemical_j", 0.0))
        res.energy_residual_rel = abs(delta["residual_j"]) / scale if scale > 0 else 0.0
    else:
        res.unavailable["energy_residual_rel"] = "the ledger has no residual_j entry"


def compute(run: RunData) -> AnalysisResult:
    """All figures of :class:`AnalysisResult` from a loaded run."""
    res = AnalysisResult(bag=str(run.path), message_counts=dict(run.message_counts), truncated=run.truncated)
    na = res.unavailable
    controller = recorded_controller(run)
    energy = controller.get("energy") if controller is not None else None
    if isinstance(energy, dict):
        strategy, soc_target = energy.get("strategy"), energy.get("soc_target")
        res.strategy = strategy if isinstance(strategy, str) else None
        res.soc_target = float(soc_target) if isinstance(soc_target, (int, float)) else None
    p = recorded_vehicle(run)
    if p is not None:
        res.vehicle, res.vehicle_source = p.name, "bag record"
        gear_source = "bag record"  # the recorded set, not one of that name
    else:
        named = _vehicle_name(run)
        p = load_vehicle(named)
        res.vehicle = p.name if p is not None else named
        res.vehicle_source = "bag" if named else None
        gear_source = f"vehicle:{named}"

    # kinematic residual of eq. (4) from the recorded shaft speeds
    j = run.joints
    if j is not None and all(f"velocity.{n}" in j.fields for n in ("engine", "mg1", "wheel")):
        w1, w3, ww = j["velocity.engine"], j["velocity.mg1"], j["velocity.wheel"]
        ok = np.isfinite(w1) & np.isfinite(w3) & np.isfinite(ww)
        w1, w3, ww = w1[ok], w3[ok], ww[ok]
        i, it, src = gear_from_bag(run, p, gear_source)
        if w1.size == 0:
            r = w1
        elif i is not None and it is not None:
            r = w3 - (w1 * (1.0 + i) - i * it * ww)
        else:
            i, it, r = _least_squares_gear(w1, w3, ww)
            src = "least_squares"
        res.gear_ratio_i, res.final_ratio, res.gear_ratio_source = i, it, src
        if p is None and src == "least_squares":
            p = infer_vehicle(i, it)
            if p is not None:
                res.vehicle, res.vehicle_source = p.name, "gear ratios"
        if r.size:
            res.kinematic_residual_max_rad_s = float(np.max(np.abs(r)))
            res.kinematic_residual_rms_rad_s = float(np.sqrt(np.mean(r * r)))
    else:
        na["kinematic_residual_max_rad_s"] = "needs /powertrain/joint_states with engine, mg1, wheel velocities"

    # duration: first to last stamp of the state topics
    spans = [s for s in (run.joints, run.odometry, run.battery, run.fuel) if s is not None and len(s)]
    if spans:
        res.duration_s = float(max(s.t_s[-1] for s in spans) - min(s.t_s[0] for s in spans))
    else:
        na["duration_s"] = "no state topics"
    end_s = res.duration_s if res.duration_s is not None else 0.0

    if run.odometry is not None:
        res.distance_m = accumulated(run.odometry["distance_m"])
    else:
        na["distance_m"] = "no /powertrain/odometry"

    if run.fuel is not None:
        res.fuel_g = accumulated(run.fuel["fuel_g"])
        dl = accumulated(run.fuel["fuel_l"])
        if dl > 0 and res.fuel_g > 0:
            res.fuel_density_kg_l, res.fuel_density_source = res.fuel_g / dl / 1000.0, "bag (fuel g / L)"
        elif p is not None:
            res.fuel_density_kg_l, res.fuel_density_source = float(p.engine.fuel_density_kg_per_l), f"vehicle:{p.name}"
        else:
            res.fuel_density_kg_l, res.fuel_density_source = GASOLINE_DENSITY_KG_L, "default"
        res.fuel_l = fuel_volume_l(res.fuel_g, res.fuel_density_kg_l)
        if res.distance_m is not None and res.distance_m > 0:
            res.fuel_l_per_100km, res.mpg_us = fuel_economy(res.fuel_g, res.fuel_density_kg_l, res.distance_m)
            if res.mpg_us is None:
                na["mpg_us"] = "no fuel used (infinite)"
        else:
            na["fuel_l_per_100km"] = na["mpg_us"] = "no distance travelled"
    else:
        na["fuel_g"] = "no /powertrain/fuel"

    if run.battery is not None:
        soc = run.battery["soc"]
        res.soc_start, res.soc_end = float(soc[0]), float(soc[-1])
    else:
        na["soc_start"] = na["soc_end"] = "no /powertrain/battery"

    # energy ledger: change over the bag (the ledger accumulates since the model's reset)
    led = _ledger(run)
    if led is not None:
        first, last = led
        delta = {k: last[k] - first.get(k, 0.0) for k in last}
        if "kinetic_j" in last:
            delta["kinetic_j"] = last["kinetic_j"]  # a state, not an accumulator: its value at the end
        ledger_figures(res, delta)
    else:
        na["energy_j"] = na["energy_residual_rel"] = "no /powertrain/ledger and no powertrain/ledger diagnostics status"

    # SOC-corrected fuel: one definition, hybrid_sim.analysis.soc
    if res.ledger_j is not None and "battery_chemical_j" in res.ledger_j:
        res.battery_energy_change_j, res.battery_energy_source = res.ledger_j["battery_chemical_j"], "ledger"
    elif p is not None and res.soc_start is not None and res.soc_end is not None:
        res.battery_energy_change_j = -stored_energy_change_j(p, res.soc_start, res.soc_end)
        res.battery_energy_source = "soc"
    elif run.battery is not None and res.soc_start is not None and res.soc_end is not None:
        cap = run.battery["capacity_ah"]
        cap_ah = float(np.nanmedian(cap)) if np.any(np.isfinite(cap)) else float("nan")
        v_mean = float(np.nanmean(run.battery["voltage_v"]))
        if math.isfinite(cap_ah) and cap_ah > 0 and math.isfinite(v_mean):
            res.battery_energy_change_j = (res.soc_start - res.soc_end) * cap_ah * 3600.0 * v_mean
            res.battery_energy_source = "soc"
    series = operating_points(run)
    if res.fuel_g is not None and res.battery_energy_change_j is not None and p is not None and series is not None:
        corr = correct_series(p, series, res.fuel_g, -res.battery_energy_change_j)
        res.fuel_soc_corrected_g = corr.fuel_g
        res.marginal_fuel_per_stored = corr.marginal_fuel_per_stored
        res.soc_energy_share = float(corr.energy_share)
        res.soc_flagged = corr.flagged
        if res.distance_m and res.distance_m > 0 and res.fuel_density_kg_l:
            res.fuel_soc_corrected_l_per_100km, res.mpg_us_soc_corrected = fuel_economy(
                res.fuel_soc_corrected_g, res.fuel_density_kg_l, res.distance_m)
    else:
        na["fuel_soc_corrected_g"] = ("needs fuel, the battery (ledger or SOC), the vehicle's parameters and the "
                                      "joint states (the plant's marginal cost at the run's operating points)")

    # regimes
    if run.regime_names:
        times, counts = regime_times(run.regime_t_s, run.regime_names, end_s)
        res.regime_time_s, res.regime_count = times, counts
        res.regime_share = {k: (v / end_s if end_s > 0 else 0.0) for k, v in times.items()}
    else:
        na["regime_time_s"] = "no /controller/regime"

    # speed tracking: odometry speed vs the target, target held (zero-order) at the odometry stamps
    if run.odometry is not None and run.target is not None:
        ts, v = run.odometry.stamp_ns, run.odometry["speed_mps"]
        tt, vt = run.target.stamp_ns, run.target["speed_mps"]
        k = np.searchsorted(tt, ts, side="right") - 1
        ok = k >= 0
        if ok.any():
            res.speed_error_max_mps, res.speed_error_rms_mps, res.speed_error_mean_mps = speed_error_figures(v[ok], vt[k[ok]])
    else:
        na["speed_error_max_mps"] = na["speed_error_rms_mps"] = "needs /powertrain/odometry and /controller/target_speed"

    # loop timing
    if j is not None and len(j) > 1:
        per = np.diff(j.stamp_ns) / 1e9
        lp = np.diff(j.log_ns) / 1e9
        res.loop_period_mean_s, res.loop_period_std_s = float(per.mean()), float(per.std())
        res.loop_period_min_s, res.loop_period_max_s = float(per.min()), float(per.max())
        res.log_period_mean_s, res.log_period_std_s, res.log_period_max_s = float(lp.mean()), float(lp.std()), float(lp.max())
    if run.stamp_periods:
        res.publish_periods = {
            t: {"mean_s": float(d.mean()), "std_s": float(d.std()), "min_s": float(d.min()), "max_s": float(d.max()), "count": int(d.size + 1)}
            for t, d in sorted(run.stamp_periods.items()) if d.size}
    loops = _statuses(run, LOOP_STATUS)
    if loops:
        loop = loops[-1]
        for key, attr in (("overruns", "loop_overruns"), ("steps", "loop_steps")):
            try:
                setattr(res, attr, int(float(loop[key])))
            except (KeyError, ValueError):
                pass
        res.loop_mode = loop.get("mode")
    else:
        na["loop_overruns"] = "no powertrain/loop status in /diagnostics"
    _speed_figures(run, p, res)
    return res


def number_text(v, fmt: str = ".3f", unit: str = "") -> str:
    """``v`` formatted with ``fmt`` and its unit, or "n/a" for None (the summary tables' cells)."""
    if v is None:
        return "n/a"
    return f"{v:{fmt}}{(' ' + unit) if unit else ''}"


def format_summary(res: AnalysisResult, more: list[tuple[str, str]] | None = None) -> str:
    """The human-readable table of an AnalysisResult (what ``hybrid-sim analyze`` and ``run``
    print), with the rows ``more`` (label, text) at the end."""
    rows = summary_rows(res) + (more or [])
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def summary_rows(res: AnalysisResult) -> list[tuple[str, str]]:
    """The (label, text) rows of :func:`format_summary`'s table (and the report's); the rows of
    figures a run or a bag cannot have (analysis.summary) are left out."""
    rows: list[tuple[str, str]] = []
    add = rows.append
    if res.bag:
        add(("bag", res.bag))
    if res.vehicle:
        add(("vehicle", res.vehicle))
    if res.bag and res.vehicle_source:
        add(("vehicle source", res.vehicle_source))
    if res.strategy is not None:
        add(("strategy", res.strategy + (f"  (SOC target {res.soc_target:g})" if res.soc_target is not None else "")))
    if res.cycle:
        add(("cycle", res.cycle))
    add(("duration", number_text(res.duration_s, ".2f", "s")))
    add(("distance", number_text(res.distance_m / 1000.0 if res.distance_m is not None else None, ".4f", "km")))
    add(("fuel", f"{number_text(res.fuel_g, '.2f', 'g')}  ({number_text(res.fuel_l, '.4f', 'L')}, "
                 f"density {number_text(res.fuel_density_kg_l, '.3f', 'kg/L')})"))
    add(("fuel economy", f"{number_text(res.fuel_l_per_100km, '.2f', 'L/100 km')}  {number_text(res.mpg_us, '.1f', 'mpg (US)')}"))
    add(("SOC start / end", f"{number_text(res.soc_start, '.4f')} / {number_text(res.soc_end, '.4f')}"))
    add(("battery energy out", f"{number_text(res.battery_energy_change_j / 1e3 if res.battery_energy_change_j is not None else None, '.1f', 'kJ')}"
                               f" ({res.battery_energy_source or 'n/a'})"))
    add(("SOC-corrected fuel", f"{number_text(res.fuel_soc_corrected_g, '.2f', 'g')}  "
                               f"{number_text(res.fuel_soc_corrected_l_per_100km, '.2f', 'L/100 km')}  "
                               f"{number_text(res.mpg_us_soc_corrected, '.1f', 'mpg (US)')}"
                               + (f"  ({number_text(res.soc_energy_share * 100.0, '.2f', '%')} of the fuel energy"
                                  + (", over 1 %: flagged)" if res.soc_flagged else ")")
                                  if res.soc_energy_share is not None else "")))
    if res.soc_balance is not None:
        add(("SOC-balanced fuel", f"{number_text(res.fuel_soc_balanced_g, '.2f', 'g')}  ({res.soc_balance}, {res.soc_runs} run(s))"))
    if res.energy_j:
        for k, v in res.energy_j.items():
            add((f"energy: {k}", number_text(v / 1e3, ".2f", "kJ")))
    if res.bag or res.energy_residual_rel is not None:
        add(("ledger closure (rel)", number_text(res.energy_residual_rel, ".3e")))
    if res.regime_time_s:
        for k, v in sorted(res.regime_time_s.items(), key=lambda kv: -kv[1]):
            share = (res.regime_share or {}).get(k)
            count = (res.regime_count or {}).get(k, 0)
            add((f"regime: {k}", f"{v:.2f} s  ({100 * share:.1f} %, {count}x)" if share is not None else f"{v:.2f} s"))
    else:
        add(("regimes", "n/a"))
    add(("speed error max / rms", f"{number_text(res.speed_error_max_mps, '.4f')} / {number_text(res.speed_error_rms_mps, '.4f', 'm/s')}"))
    if res.speed_error_max_able_mps is not None:
        add(("speed error where able", f"max {number_text(res.speed_error_max_able_mps, '.4f', 'm/s')}  "
                                       f"(at limits {number_text(res.limited_time_s, '.1f', 's')})"))
    add(("top speed", number_text(res.top_speed_kmh, ".1f", "km/h")))
    add(("0-60 mph / 0-100 km/h", f"{number_text(res.accel_0_60mph_s, '.2f', 's')} / {number_text(res.accel_0_100kmh_s, '.2f', 's')}"))
    add(("overspeed", ", ".join(f"{k} {v:.2f} s" for k, v in res.overspeed_s.items()) if res.overspeed_s else "n/a"))
    if res.transitions is not None:
        add(("transitions", f"{res.transitions} ({res.engine_starts} engine starts, {res.short_stays} stays under 1 s)"))
    if res.clamped_steps:
        add(("clamped by plant", ", ".join(f"{k} {n}" for k, n in res.clamped_steps.items())))
    if not res.bag:  # a headless run: no recorded shaft speeds nor publication stamps
        add(("loop", f"overruns {res.loop_overruns}, steps {res.loop_steps}, mode {res.loop_mode}"))
    else:
        add(("kinematic residual eq.(4)", f"max {number_text(res.kinematic_residual_max_rad_s, '.3e', 'rad/s')}, "
                                          f"rms {number_text(res.kinematic_residual_rms_rad_s, '.3e')}  "
                                          f"(i = {number_text(res.gear_ratio_i, '.6g')}, i_t = {number_text(res.final_ratio, '.6g')}, "
                                          f"{res.gear_ratio_source or 'n/a'})"))
        add(("publish period (stamps)", f"mean {number_text(res.loop_period_mean_s, '.6f', 's')}, "
                                        f"std {number_text(res.loop_period_std_s, '.2e')}, "
                                        f"min {number_text(res.loop_period_min_s, '.6f')}, max {number_text(res.loop_period_max_s, '.6f')}"))
        add(("publish period (log time)", f"mean {number_text(res.log_period_mean_s, '.6f', 's')}, "
                                          f"std {number_text(res.log_period_std_s, '.2e')}, max {number_text(res.log_period_max_s, '.6f')}"))
        add(("loop", f"overruns {res.loop_overruns if res.loop_overruns is not None else 'n/a'}, "
                     f"steps {res.loop_steps if res.loop_steps is not None else 'n/a'}, mode {res.loop_mode or 'n/a'}"))
        add(("messages", ", ".join(f"{t} {n}" for t, n in sorted(res.message_counts.items())) or "none"))
    return rows


def _speed_figures(run: RunData, p: Any, res: AnalysisResult) -> None:
    """Top speed, 0–60 mph, 0–100 km/h (from the odometry speed) and overspeed_s (from the joint
    velocities and the vehicle's maximum speeds)."""
    from .performance import OVERSPEED_MEMBERS, max_speeds_rad_s, overspeed_seconds, performance_figures

    na = res.unavailable
    if run.odometry is not None and len(run.odometry):
        figures = performance_figures(run.odometry.t_s, run.odometry["speed_mps"])
        for key, value in figures.items():
            setattr(res, key, value)
            if value is None:
                na[key] = "the run does not reach that speed from rest"
    else:
        na["top_speed_kmh"] = na["accel_0_60mph_s"] = na["accel_0_100kmh_s"] = "no /powertrain/odometry"
    j = run.joints
    if j is None or not all(f"velocity.{n}" in j.fields for n in OVERSPEED_MEMBERS):
        na["overspeed_s"] = "needs /powertrain/joint_states with engine, mg1, mg2 velocities"
    elif p is None:
        na["overspeed_s"] = "needs the vehicle's maximum speeds (vehicle not known)"
    else:
        res.overspeed_s = overspeed_seconds(j.t_s, {n: j[f"velocity.{n}"] for n in OVERSPEED_MEMBERS},
                                            max_speeds_rad_s(p))

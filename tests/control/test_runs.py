"""Whole runs, headless: fuel economy against the references (one full UDDS per vehicle; HWFET
on a window), tracking, limits, every regime visited, bounded transitions, the engine start sequence.

The full-cycle runs take about a minute each (1 kHz physics in pure Python): marked ``slow``.
"""

from __future__ import annotations


import numpy as np
import pytest

from hybrid_sim.control.regimes import Regime
from hybrid_sim.cycles import load_cycle
from hybrid_sim.analysis.summary import economy
from hybrid_sim.sim.headless import run_headless

pytestmark = pytest.mark.filterwarnings("ignore::hybrid_sim.model.params.ParameterWarning")  # plausibility notes
from hybrid_sim.model import load_params  # noqa: E402

TRACK_MPS = 0.894  # ±2 mph
EPA_GEN2_MPG = {"udds": 66.7, "hwfet": 65.4}      # EPA unadjusted (dyno), 2004-09 Prius (prius.md §4)
EPA_GEN4_MPG = {"udds": 78.0, "hwfet": 71.2}      # EPA unadjusted (dyno), XW50 Prius (prius.md §4)


_RUNS: dict[tuple[str, str], object] = {}


def run(vehicle: str, cycle: str):
    key = (vehicle, cycle)
    if key not in _RUNS:
        _RUNS[key] = run_headless(vehicle, cycle)
    return _RUNS[key]


def corrected_l100(vehicle: str, cycle: str) -> float:
    r = run(vehicle, cycle)
    p = load_params(vehicle)
    l100, _ = economy(p, r.summary["fuel_g_soc_corrected"], r.summary["distance_m"])
    return l100


def check_common(r, *, max_transitions_per_min: float = 12.0) -> None:
    s = r.summary
    assert s["clamped_steps"] == {}, "the plant had to clamp a command"
    assert s["overspeed_s"] == {"engine": 0.0, "mg1": 0.0, "mg2": 0.0}, "a member ran above its maximum speed"
    for name, ratio in s["limit_ratio_max"].items():
        assert ratio <= 1.0, f"limit {name} exceeded: {ratio:.4f}"
    assert s["speed_error_max_able_mps"] <= TRACK_MPS
    assert s["short_stays"] <= 3
    assert s["transitions"] <= max_transitions_per_min * s["duration_s"] / 60.0
    # the engine is only fuelled after MG1 has cranked it: every entry into an engine-on regime
    # comes from ENGINE_START or from regen with the engine still spinning above its firing speed
    p = load_params(s["vehicle"])
    rg, we = r.regimes, r.series["omega_engine"]
    on = {Regime.POWER_SPLIT.value, Regime.MG1_LOCKED.value, Regime.MAX_POWER.value}
    for k in range(1, len(rg)):
        if rg[k] in on and rg[k - 1] not in on:
            assert rg[k - 1] == Regime.ENGINE_START.value or we[k] >= p.engine.firing_speed_rad_s
        if rg[k] == Regime.ENGINE_START.value:
            assert r.commands[k][1][0] == 0.0  # no fuel while cranking


def corrected_mpg(vehicle: str, cycle: str) -> float:
    r = run(vehicle, cycle)
    p = load_params(vehicle)
    return economy(p, r.summary["fuel_g_soc_corrected"], r.summary["distance_m"])[1]


@pytest.mark.slow
def test_gen4_udds_within_10_percent_of_epa():
    """Hot UDDS against EPA's FTP (which has a cold start: the hot cycle is the better one)."""
    r = run("prius_gen4", "udds")
    s = r.summary
    assert abs(s["soc_end"] - s["soc_start"]) < 0.03  # charge sustaining: the correction stays small
    assert corrected_mpg("prius_gen4", "udds") == pytest.approx(EPA_GEN4_MPG["udds"], rel=0.10)
    check_common(r)
    assert s["distance_m"] == pytest.approx(11990.2, rel=0.005)


def test_gen4_hwfet_window_tracking_and_limits():
    """The first 300 s of HWFET (the whole cycle's economy is in docs/control.md, from
    examples/fuel_economy_table.py: one full UDDS per vehicle is what CI affords)."""
    r = run_headless("prius_gen4", load_cycle("hwfet").window(0.0, 300.0))
    check_common(r)
    assert r.summary["speed_error_rms_mps"] < 0.15
    regimes = r.summary["regime_time_s"]
    engine_on_s = sum(regimes.get(name, 0.0) for name in ("POWER_SPLIT", "MG1_LOCKED", "MAX_POWER"))
    assert engine_on_s > 150.0  # highway: the engine runs most of the window (started on power, not speed)
    assert regimes["EV_LAUNCH"] > 0.0  # ... and not all of it


@pytest.mark.slow
def test_gen2_udds_within_10_percent_of_epa():
    r = run("prius_gen2", "udds")
    assert abs(r.summary["soc_end"] - r.summary["soc_start"]) < 0.03
    assert corrected_mpg("prius_gen2", "udds") == pytest.approx(EPA_GEN2_MPG["udds"], rel=0.10)
    check_common(r)


@pytest.mark.slow
def test_gen4_over_gen2_city_economy_is_epas_ratio_within_5_percent():
    """EPA: 78.0 vs 66.7 mpg, the newer car 1.17 times as economical in the city."""
    ratio = corrected_mpg("prius_gen4", "udds") / corrected_mpg("prius_gen2", "udds")
    assert ratio == pytest.approx(EPA_GEN4_MPG["udds"] / EPA_GEN2_MPG["udds"], rel=0.05)


@pytest.mark.parametrize("vehicle", ["prius_gen2", "prius_gen4"])
def test_scenarios_visit_their_regimes(vehicle):
    seen: set[str] = set()
    for name, regime in (("accel_0_100", Regime.MAX_POWER), ("cruise_120", Regime.MG1_LOCKED), ("reverse", Regime.REVERSE)):
        r = run(vehicle, name)
        assert r.summary["regime_time_s"][regime.value] > 2.0, name
        check_common(r)
        seen |= set(r.regimes)
    assert seen == {rg.value for rg in Regime}  # every regime across the scenarios


@pytest.mark.parametrize("vehicle", ["prius_gen2", "prius_gen4"])
def test_wot_keeps_every_member_within_its_speed_limit_and_governs_the_top_speed(vehicle):
    """Wide-open throttle to the governor: no overspeed anywhere; the car levels off at (never above)
    its published top speed (vehicle.max_speed_mps; how close it gets is in docs/model.md)."""
    s = run(vehicle, "wot").summary
    assert s["overspeed_s"] == {"engine": 0.0, "mg1": 0.0, "mg2": 0.0}
    top = load_params(vehicle).vehicle.max_speed_mps * 3.6
    assert s["top_speed_kmh"] <= top + 1.0
    assert s["accel_0_60mph_s"] is not None and s["accel_0_100kmh_s"] > s["accel_0_60mph_s"]


def test_gen2_wot_reaches_its_published_top_speed():
    assert run("prius_gen2", "wot").summary["top_speed_kmh"] == pytest.approx(170.0, abs=3.0)


@pytest.mark.parametrize("vehicle", ["prius_gen2", "prius_gen4"])
def test_full_throttle_0_100(vehicle):
    """0–100 km/h at full demand, from the wot scenario (accel_0_100's target is 100 km/h itself, so
    the last 0.5 m/s there is the driver's PI settling, not the car's acceleration)."""
    t100 = run(vehicle, "wot").summary["accel_0_100kmh_s"]
    assert 8.0 < t100 < 16.0


@pytest.mark.parametrize("vehicle", ["prius_gen2", "prius_gen4"])
def test_cruise_120_locks_mg1_and_holds_speed(vehicle):
    r = run(vehicle, "cruise_120")
    rg = np.array(r.regimes)
    t, v = r.series["t_s"], r.series["speed_mps"]
    locked = np.flatnonzero(rg == Regime.MG1_LOCKED.value)
    w3 = np.abs(r.series["omega_mg1"][locked])
    k_sync = int(np.argmax(w3 < 4.0))  # MG1 is first brought to rest (synchronised), then locked
    assert w3[k_sync] < 4.0 and k_sync * 0.01 < 5.0
    assert np.all(w3[k_sync + 10:] < 1e-6)  # the sun stands still while locked
    assert r.commands[locked[k_sync + 10]][1][4] == 1.0  # mg1_lock commanded
    assert np.all(np.abs(v[locked] - 120 / 3.6) < TRACK_MPS)


def test_reverse_backs_up():
    r = run("prius_gen2", "reverse")
    assert r.series["speed_mps"].min() == pytest.approx(-2.5, abs=0.3)
    assert r.summary["fuel_g"] == 0.0


def test_the_assumed_stop_deceleration_does_not_enter_a_trace_that_ends_at_rest():
    """With the stop preview the SOC target's deceleration is the trace's next stop's: on a window
    that ends at rest (UDDS to 140 s: two stops) the assumed one changes nothing, to the bit; without
    the preview it moves the SOC target, and the run."""
    from dataclasses import replace

    from hybrid_sim.control.controller import ControllerSettings

    window = load_cycle("udds").window(0.0, 140.0)
    assert window.speed_mps[-1] == 0.0
    base = ControllerSettings()

    def summary(decel: float, preview: bool) -> dict:
        energy = replace(base.energy, stop_deceleration_mps2=decel, stop_preview=preview)
        return run_headless("prius_gen2", window, settings=replace(base, energy=energy), dt_s=0.01).summary

    a, b = summary(0.3, True), summary(1.5, True)
    assert (a["fuel_g"], a["soc_end"]) == (b["fuel_g"], b["soc_end"])
    c, d = summary(0.3, False), summary(1.5, False)
    assert (c["fuel_g"], c["soc_end"]) != (d["fuel_g"], d["soc_end"])

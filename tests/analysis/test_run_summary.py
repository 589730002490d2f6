"""A headless run's figures (analysis.summary) are the analysis of its own bag (analysis.metrics):
``hybrid-sim run`` and ``hybrid-sim analyze`` print them through the one format_summary."""

from __future__ import annotations

import pytest

from hybrid_sim.analysis import analyze_bag, format_summary
from hybrid_sim.analysis.summary import result_from_summary
from hybrid_sim.cycles import load_cycle
from hybrid_sim.sim.headless import BagSink, run_headless


@pytest.fixture(scope="module")
def run_and_bag(tmp_path_factory):
    from hybrid_sim.model import load_params

    p = load_params("prius_gen2")
    bag = tmp_path_factory.mktemp("summary") / "run"
    sink = BagSink(bag, p)
    try:
        r = run_headless(p, load_cycle("udds").window(0.0, 60.0), dt_s=0.01, sink=sink.write)
    finally:
        sink.close()
    return result_from_summary(r.summary), analyze_bag(bag)


FIGURES = ("duration_s", "distance_m", "fuel_g", "fuel_l", "fuel_l_per_100km", "mpg_us", "soc_start", "soc_end",
           "battery_energy_change_j", "fuel_soc_corrected_g", "marginal_fuel_per_stored", "soc_energy_share",
           "fuel_soc_corrected_l_per_100km", "mpg_us_soc_corrected", "energy_residual_rel", "speed_error_max_mps",
           "speed_error_rms_mps", "top_speed_kmh")


@pytest.mark.parametrize("name", FIGURES)
def test_the_run_and_its_bag_give_the_same_figure(run_and_bag, name):
    run, bag = run_and_bag
    assert getattr(run, name) is not None
    rel = 1e-7 if name in ("soc_start", "soc_end") else 1e-9  # the bag's SOC is BatteryState's float32
    assert getattr(run, name) == pytest.approx(getattr(bag, name), rel=rel, abs=1e-12)


def test_the_run_and_its_bag_give_the_same_energy_and_regimes(run_and_bag):
    run, bag = run_and_bag
    assert run.energy_j.keys() == bag.energy_j.keys()
    for key, value in run.energy_j.items():
        assert value == pytest.approx(bag.energy_j[key], rel=1e-9, abs=1e-6), key
    assert run.regime_count == bag.regime_count
    assert run.regime_time_s == pytest.approx(bag.regime_time_s, abs=1e-9)
    assert run.soc_flagged == bag.soc_flagged


def test_the_printed_rows_they_share_are_the_same(run_and_bag):
    run, bag = run_and_bag
    rows = lambda res: {k.strip(): v.strip() for k, v in (line.split("  ", 1) for line in format_summary(res).splitlines())}  # noqa: E731
    ran, recorded = rows(run), rows(bag)
    shared = ran.keys() & recorded.keys()
    assert {"fuel", "fuel economy", "SOC-corrected fuel", "regime: EV_LAUNCH", "energy: fuel", "loop"} <= shared
    assert {k: ran[k] for k in shared} == {k: recorded[k] for k in shared}
    assert "transitions" in ran and "messages" in recorded


def test_the_shared_figure_definitions() -> None:
    """The definitions both summaries call: a cumulative quantity's gain, the fuel's volume, the speed error's figures."""
    import numpy as np

    from hybrid_sim.analysis.metrics import accumulated, fuel_volume_l, speed_error_figures

    assert accumulated(np.array([2.5, 3.0, 7.5])) == 5.0
    assert fuel_volume_l(74.5, 0.745) == 0.1
    assert speed_error_figures(np.array([1.0, 2.0, 6.0]), np.array([2.0, 2.0, 2.0])) == (4.0, np.sqrt(17.0 / 3.0), 1.0)

"""The analysis figures of foreign bags (rosbags' writer) equal the analytic answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid_sim.interface import topics as T
from hybrid_sim.analysis import analyze_bag, load_run
from hybrid_sim.model import load_params

REQUIRED_KEYS = ("duration_s", "distance_m", "fuel_g", "fuel_l_per_100km", "mpg_us", "soc_start", "soc_end",
                 "regime_time_s", "speed_error_max_mps", "speed_error_rms_mps", "kinematic_residual_max_rad_s",
                 "energy_residual_rel")


def test_figures_equal_the_analytic_answers(synthetic):
    path, exp = synthetic
    res = analyze_bag(path)
    assert res.duration_s == pytest.approx(exp.duration_s, rel=1e-12)
    assert res.distance_m == pytest.approx(exp.distance_m, rel=1e-9)
    assert res.fuel_g == pytest.approx(exp.fuel_g, rel=1e-12)
    assert res.fuel_l == pytest.approx(exp.fuel_l, rel=1e-12)
    assert res.fuel_l_per_100km == pytest.approx(exp.fuel_l / (exp.distance_m / 1e5), rel=1e-9)
    mpg = (exp.distance_m / 1609.344) / (exp.fuel_l / 3.785411784)
    assert res.mpg_us == pytest.approx(mpg, rel=1e-9)
    # BatteryState.percentage is float32
    assert res.soc_start == pytest.approx(exp.soc_start, abs=1e-7)
    assert res.soc_end == pytest.approx(exp.soc_end, abs=1e-7)
    assert res.speed_error_max_mps == pytest.approx(exp.speed_error_max_mps, abs=1e-12)
    assert res.speed_error_rms_mps == pytest.approx(exp.speed_error_rms_mps, rel=1e-9)
    assert res.kinematic_residual_max_rad_s == pytest.approx(0.01, abs=1e-9)
    assert res.gear_ratio_i == 2.6 and res.final_ratio == 4.113 and res.gear_ratio_source == "diagnostics"
    assert res.energy_residual_rel == pytest.approx(exp.energy_residual_rel, rel=1e-9)
    assert res.loop_overruns == exp.overruns
    assert res.regime_count == exp.regime_count
    assert res.regime_time_s.keys() == exp.regime_time_s.keys()
    for name, t in exp.regime_time_s.items():
        assert res.regime_time_s[name] == pytest.approx(t, abs=1e-9), name
    assert sum(res.regime_share.values()) == pytest.approx(1.0, abs=1e-9)
    assert res.loop_period_mean_s == pytest.approx(0.01, rel=1e-9)
    assert res.loop_period_max_s == pytest.approx(0.01, rel=1e-6)


def test_energy_by_component_and_soc_correction(synthetic):
    path, exp = synthetic
    res = analyze_bag(path)
    led = exp.ledger_end_j
    assert res.energy_j["fuel"] == pytest.approx(led["fuel_chemical_j"], rel=1e-12)
    assert res.energy_j["road_loads"] == pytest.approx(led["rolling_j"] + led["aero_j"] + led["grade_j"], rel=1e-12)
    assert res.energy_j["brakes"] == pytest.approx(led["brake_j"], rel=1e-12)
    losses = led["engine_loss_j"] + led["mg1_loss_j"] + led["mg2_loss_j"] + led["battery_loss_j"] + led["lock_friction_j"]
    assert res.energy_j["losses"] == pytest.approx(losses, rel=1e-12)
    assert res.energy_j["residual"] == pytest.approx(123.0, rel=1e-9)
    assert res.battery_energy_source == "ledger"
    # the plant's marginal cost at the run's operating points: a physical fuel-to-storage chain
    # (engine ~0.35-0.42 marginal, MG1/MG2/battery ~0.8-0.95) between 2 and 4.5 J of fuel per J stored
    c = res.marginal_fuel_per_stored
    assert 2.0 < c < 4.5
    want = exp.fuel_g + 1000.0 * led["battery_chemical_j"] * c / load_params("prius_gen2").engine.fuel_lhv_j_per_kg
    assert res.fuel_soc_corrected_g == pytest.approx(want, rel=1e-12)
    assert res.soc_flagged == (abs(led["battery_chemical_j"]) > 0.01 * led["fuel_chemical_j"])


def test_json_has_the_required_keys_and_is_finite(synthetic):
    import json

    path, _ = synthetic
    d = analyze_bag(path).to_json_dict()
    for key in REQUIRED_KEYS:
        assert key in d and d[key] is not None, key
    assert isinstance(d["regime_time_s"], dict)
    json.dumps(d, allow_nan=False)  # strict JSON


def test_gear_ratio_by_least_squares_when_the_bag_does_not_publish_it(make_bag):
    path, exp = make_bag(duration_s=10.0, publish_params=False, residual_rad_s=0.05, gear_ratio=2.6)
    res = analyze_bag(path)
    assert res.gear_ratio_source == "least_squares"
    assert res.gear_ratio_i == pytest.approx(2.6, rel=1e-9)
    assert res.final_ratio == pytest.approx(4.113, rel=1e-9)
    assert res.kinematic_residual_max_rad_s == pytest.approx(0.05, rel=1e-6)


def test_kinematic_residual_zero_for_exact_kinematics(make_bag):
    path, _ = make_bag(duration_s=5.0, residual_rad_s=0.0)
    assert analyze_bag(path).kinematic_residual_max_rad_s < 1e-9


def test_density_from_the_bag_overrides_the_default(make_bag):
    path, exp = make_bag(duration_s=4.0, density_kg_l=0.72)
    res = analyze_bag(path)
    assert res.fuel_density_kg_l == pytest.approx(0.72, rel=1e-9)
    assert res.fuel_l == pytest.approx(exp.fuel_g / 720.0, rel=1e-9)


@pytest.mark.parametrize("missing, none_keys, kept", [
    ((T.FUEL,), ("fuel_g", "fuel_l_per_100km", "mpg_us"), ("distance_m", "soc_start")),
    ((T.REGIME,), ("regime_time_s",), ("fuel_g",)),
    ((T.TARGET_SPEED,), ("speed_error_max_mps", "speed_error_rms_mps"), ("distance_m",)),
    ((T.DIAGNOSTICS, T.LEDGER), ("energy_residual_rel", "loop_overruns"), ("kinematic_residual_max_rad_s",)),
    ((T.DIAGNOSTICS,), ("loop_overruns",), ("energy_residual_rel", "kinematic_residual_max_rad_s")),
    ((T.JOINT_STATES,), ("kinematic_residual_max_rad_s", "loop_period_mean_s"), ("fuel_g", "duration_s")),
    ((T.ODOMETRY,), ("distance_m", "fuel_l_per_100km", "speed_error_max_mps"), ("fuel_g",)),
    ((T.BATTERY,), ("soc_start", "soc_end"), ("fuel_g",)),
])
def test_missing_topics_make_their_figures_unavailable(make_bag, missing, none_keys, kept):
    path, _ = make_bag(duration_s=3.0, topics=tuple(t for t in T.TOPIC_TYPES if t not in missing))
    d = analyze_bag(path).to_json_dict()
    for key in REQUIRED_KEYS:
        assert key in d
    for key in none_keys:
        assert d[key] is None, key
    for key in kept:
        assert d[key] is not None, key


def test_series_are_numpy_arrays_in_time_order(synthetic):
    path, exp = synthetic
    run = load_run(path)
    j = run.joints
    assert len(j) == exp.n_samples
    assert run.joint_names == T.JOINT_NAMES
    assert np.all(np.diff(j.t_s) > 0) and j.t_s[0] == 0.0
    # mg2 = ring = i_t * wheel in the synthetic Gen 2 data
    np.testing.assert_allclose(j["velocity.mg2"], 4.113 * j["velocity.wheel"], rtol=1e-12)
    assert math.isclose(run.odometry["distance_m"][-1], exp.distance_m, rel_tol=1e-9)

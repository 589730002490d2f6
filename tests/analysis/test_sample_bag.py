"""The tracked sample bag (bags/sample, a headless launch-cruise-braking run written by this
project's recorder path): its analysis reproduces the figures the run printed
(tests/analysis/data/sample_expected.json, regenerate both with make_sample_bag.py), and its report
renders."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import pytest

from hybrid_sim.analysis import analyze_bag, load_run
from hybrid_sim.interface import topics as T
from hybrid_sim.analysis.report import PLOTS, write_report

REPO = Path(__file__).resolve().parents[2]
BAG = REPO / "bags" / "sample"
EXPECTED = json.loads((REPO / "tests" / "analysis" / "data" / "sample_expected.json").read_text())
PERIOD_S = 0.01  # control period of the run


@pytest.fixture(scope="module")
def result():
    return analyze_bag(BAG)


def test_sample_bag_is_small():
    size = sum(f.stat().st_size for f in BAG.iterdir())
    assert size < 1_000_000


def test_fuel_distance_soc_equal_the_run(result):
    assert result.fuel_g == pytest.approx(EXPECTED["fuel_g"], rel=1e-6)
    assert result.distance_m == pytest.approx(EXPECTED["distance_m"], rel=1e-6)
    assert result.fuel_l == pytest.approx(EXPECTED["fuel_l"], rel=1e-6)
    assert result.fuel_l_per_100km == pytest.approx(EXPECTED["fuel_l_per_100km"], rel=1e-6)
    assert result.mpg_us == pytest.approx(EXPECTED["mpg_us"], rel=1e-6)
    # BatteryState.percentage is float32: 1e-6 relative is within its resolution
    assert result.soc_start == pytest.approx(EXPECTED["soc_start"], rel=1e-6)
    assert result.soc_end == pytest.approx(EXPECTED["soc_end"], rel=1e-6)
    assert result.duration_s == pytest.approx(EXPECTED["duration_s"], abs=1e-9)


def test_tracking_and_regimes_equal_the_run(result):
    assert result.speed_error_max_mps == pytest.approx(EXPECTED["speed_error_max_mps"], rel=1e-9)
    assert result.speed_error_rms_mps == pytest.approx(EXPECTED["speed_error_rms_mps"], rel=1e-9)
    ran = {k: v for k, v in EXPECTED["regime_time_s"].items() if v > 0}
    assert set(result.regime_time_s) == set(ran)
    # the run counts control periods (N + 1 samples), the analysis intervals between regime messages
    # up to the last sample: they agree to one control period
    for name, t in ran.items():
        assert result.regime_time_s[name] == pytest.approx(t, abs=PERIOD_S + 1e-9), name
    assert sum(result.regime_time_s.values()) == pytest.approx(result.duration_s, abs=1e-9)


def test_ledger_equals_the_models(result):
    """Energy by component: the recorded ledger's change over the bag is the model's ledger."""
    want = EXPECTED.get("ledger_j")
    assert want, "the run printed no ledger_j (regenerate with make_sample_bag.py)"
    for key, value in want.items():
        assert result.ledger_j[key] == pytest.approx(value, rel=1e-9, abs=1e-6), key
    assert result.energy_j["fuel"] == pytest.approx(want["fuel_chemical_j"], rel=1e-12)
    assert result.energy_j["road_loads"] == pytest.approx(want["rolling_j"] + want["aero_j"] + want["grade_j"], rel=1e-12)


def test_physics_checks(result):
    assert result.kinematic_residual_max_rad_s <= 1e-6
    assert result.gear_ratio_i == pytest.approx(78 / 30, rel=1e-9)
    assert result.vehicle == "prius_gen2"
    assert result.energy_residual_rel < 1e-9
    assert result.loop_period_mean_s == pytest.approx(PERIOD_S, rel=1e-9)
    assert result.loop_mode == "headless" and result.loop_overruns == 0
    assert result.loop_steps == round(EXPECTED["duration_s"] / PERIOD_S) * 10  # 1 kHz physics


def test_sample_report_renders(tmp_path, result):
    page = write_report(load_run(BAG, extra_topics=(T.TORQUE_CMD,)), tmp_path / "rep", result)
    assert page.is_file() and page.stat().st_size > 50_000
    for name in PLOTS:
        data = (tmp_path / "rep" / f"{name}.png").read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        w, h = struct.unpack(">II", data[16:24])
        assert w >= 600 and h >= 250 and len(data) > 10_000, name


def test_truncated_sample_reads_to_its_last_chunk(tmp_path):
    """This project's writer bounds chunks in time: a cut file is readable up to its last complete
    chunk with allow_truncated, and what is read equals the full bag's data up to that time."""
    import numpy as np

    from hybrid_sim.analysis import load_run

    data = next(BAG.glob("*.mcap")).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    part = load_run(cut, allow_truncated=True)
    full = load_run(BAG)
    assert part.truncated and 2.0 < part.odometry.t_s[-1] < 0.8 * full.odometry.t_s[-1]
    n = len(part.odometry)
    np.testing.assert_array_equal(part.odometry["distance_m"], full.odometry["distance_m"][:n])
    np.testing.assert_array_equal(part.joints["velocity.mg1"], full.joints["velocity.mg1"][: len(part.joints)])

"""``analyze BAG --optimal [FILE]``: a run scored against the fuel floor (headless bag of a UDDS
window; the external-controller bag is in tests/nodes)."""

from __future__ import annotations

import json

import pytest

from hybrid_sim.cli import main


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    out = tmp_path_factory.mktemp("opt") / "bag"
    assert main(["run", "--headless", "--vehicle", "prius_gen4", "--cycle", "udds", "--window", "0", "200",
                 "--dt", "0.01", "--quiet", "--out", str(out)]) == 0
    return out


def test_score_against_the_floor_of_the_driven_trace(bag, capsys, tmp_path):
    capsys.readouterr()
    assert main(["analyze", str(bag), "--optimal", "--json", "--report", str(tmp_path / "rep")]) == 0
    d = json.loads(capsys.readouterr().out.split("report:")[0])
    assert d["fuel_vs_optimal"] >= 1.0          # no controller below the floor
    assert d["fuel_vs_optimal"] < 1.5
    assert d["optimal_fuel_g"] > 0.0 and d["engine_starts_per_km"] > 0.0
    assert abs(d["charge_balance_soc"]) < 0.1 and d["tracking_error_rms_mps"] < 0.5
    page = (tmp_path / "rep" / "report.html").read_text()
    assert "vs optimum (DP)" in page and "fuel vs optimal" in page
    assert (tmp_path / "rep" / "optimal.png").stat().st_size > 1000


def test_score_against_a_trajectory_file_and_bad_files(bag, capsys, tmp_path):
    traj = tmp_path / "t.json"
    assert main(["optimal", "--vehicle", "prius_gen4", "--cycle", "udds", "--window", "0", "200", "--soc-step", "0.004",
                 "--n-speed", "20", "--n-torque", "20", "--out", str(traj)]) == 0
    capsys.readouterr()
    assert main(["analyze", str(bag), "--optimal", str(traj), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["optimal_source"] == str(traj) and d["fuel_vs_optimal"] >= 1.0
    whole = tmp_path / "whole.json"
    assert main(["optimal", "--vehicle", "prius_gen4", "--cycle", "hwfet", "--soc-step", "0.004", "--n-speed", "20",
                 "--n-torque", "20", "--out", str(whole)]) == 0
    capsys.readouterr()
    assert main(["analyze", str(bag), "--optimal", str(whole)]) == 2
    assert "the optimal trajectory lasts 765 s, the run 200 s" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("[1, 2]")
    assert main(["analyze", str(bag), "--optimal", str(tmp_path / "bad.json")]) == 2
    assert "lacks its 'summary' and 'columns'" in capsys.readouterr().err


def test_run_and_analyze_print_the_same_soc_corrected_fuel(capsys, tmp_path):
    """One SOC correction: the headless run's figure and the analysis of its bag agree."""
    out = tmp_path / "b"
    capsys.readouterr()
    assert main(["run", "--headless", "--vehicle", "prius_gen4", "--cycle", "udds", "--window", "0", "120", "--dt", "0.01",
                 "--quiet", "--json", "--out", str(out)]) == 0
    run = json.loads(capsys.readouterr().out)
    assert main(["analyze", str(out), "--json"]) == 0
    ana = json.loads(capsys.readouterr().out)
    assert run["fuel_g_soc_corrected"] != run["fuel_g"]  # the window ends with a SOC change to correct
    assert ana["fuel_soc_corrected_g"] == pytest.approx(run["fuel_g_soc_corrected"], rel=1e-9)
    assert ana["marginal_fuel_per_stored"] == pytest.approx(run["marginal_fuel_per_stored"], rel=1e-9)
    assert ana["soc_flagged"] == run["soc_flagged"]

"""The DP fuel floor: grid convergence, no controller below it, the trajectory it writes and reads
back, the CLI's JSON, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from hybrid_sim.cycles import load_cycle
from hybrid_sim.optimal import DpGrid, Trajectory, TrajectoryError, solve

pytestmark = pytest.mark.filterwarnings("ignore::hybrid_sim.model.params.ParameterWarning")  # plausibility notes
from hybrid_sim.model import load_params  # noqa: E402

CLI = [sys.executable, "-c", "import sys; from hybrid_sim.cli import main; sys.exit(main())", "optimal"]
WINDOW = (0.0, 400.0)  # the first UDDS hills: stops, starts, 90 km/h


@pytest.fixture(scope="module")
def gen4():
    return load_params("prius_gen4")


@pytest.fixture(scope="module")
def window_cycle():
    return load_cycle("udds").window(*WINDOW)


@pytest.fixture(scope="module")
def base(gen4, window_cycle):
    return solve(gen4, window_cycle, grid=DpGrid())


def test_refining_the_grid_changes_the_floor_by_less_than_half_a_percent(gen4, window_cycle, base):
    fine = solve(gen4, window_cycle, grid=DpGrid(soc_step=0.001, n_speed=80, n_torque=80))  # twice as fine
    assert fine.summary["fuel_g"] == pytest.approx(base.summary["fuel_g"], rel=0.005)
    assert fine.summary["fuel_g"] > 0.0


def test_end_soc_is_the_start_soc_and_the_trajectory_is_consistent(gen4, base):
    s = base.summary
    assert abs(s["soc_end"] - s["soc_start"]) < 0.002
    assert s["fuel_g"] == pytest.approx(float(np.sum(base["fuel_g"])) + s["marginal_g_per_soc"] * (s["soc_end"] - s["soc_start"]))
    on = base["engine_on"] > 0.5
    assert np.all(base["fuel_g"][~on] == 0.0) and np.all(base["fuel_g"][on] > 0.0)
    # every running point within the engine's full load and speed range
    e = gen4.engine
    for w, t in zip(base["engine_speed_rad_s"][on], base["engine_torque_nm"][on]):
        assert e.min_running_speed_rad_s <= w <= e.max_speed_rad_s and 0.0 < t <= e.max_torque_nm(w)
    assert s["engine_starts"] == int(np.sum(on[1:] & ~on[:-1]) + on[0])
    assert 0.0 < s["marginal_g_per_soc"] < 1000.0
    from hybrid_sim.control.allocation import AllocationParams, Allocator
    from hybrid_sim.control.limits import LimitParams, Limits

    al = Allocator(gen4, Limits(gen4, LimitParams()), AllocationParams())
    assert (s["start_loss_j"], s["stop_loss_j"]) == (al.start_loss_j(0.0), al.stop_loss_j(0.0))


@pytest.mark.parametrize("strategy", ["rule", "ecms"])
def test_no_controller_burns_less_than_the_floor(gen4, window_cycle, base, strategy):
    from hybrid_sim.control.controller import ControllerSettings
    from hybrid_sim.control.energy import EnergyParams
    from hybrid_sim.sim.headless import run_headless

    settings = ControllerSettings(energy=EnergyParams(strategy=strategy))
    r = run_headless(gen4, window_cycle, settings=settings, dt_s=0.01)
    s = r.summary
    # the run's fuel with its SOC change valued at the DP's own marginal cost
    corrected = s["fuel_g"] - base.summary["marginal_g_per_soc"] * (s["soc_end"] - s["soc_start"])
    assert corrected >= base.summary["fuel_g"]


def test_the_quasi_static_ring_torque_carries_the_plants_transaxle_losses(gen4):
    from hybrid_sim.optimal.dp import _Plant

    plant = _Plant(gen4, DpGrid(), np.array([0.5, 0.6]))
    g, veh = gen4.gear, gen4.vehicle
    v = 20.0
    w_r = v / veh.wheel_radius_m * g.final_ratio
    road = veh.road_load_n(v) * veh.wheel_radius_m / g.final_ratio
    _, w, t = plant.ring_demand(v, v, 1.0)  # cruising: the machines give road + spin drag, through the mesh
    assert w == pytest.approx(w_r)
    assert t == pytest.approx((road + g.transaxle_spin_loss_nm_per_rad_s * w_r) / g.transaxle_mesh_efficiency)
    assert t > road * 1.05  # the shipped Gen 4: spin drag and mesh loss are several % of the road's torque
    _, _, t_brake = plant.ring_demand(v + 2.0, v - 2.0, 1.0)  # braking: the mesh loss takes some of it
    need = (plant.m_eq * -4.0 + veh.road_load_n(v)) * veh.wheel_radius_m / g.final_ratio + g.transaxle_spin_loss_nm_per_rad_s * w_r
    assert t_brake == pytest.approx(need / (2.0 - g.transaxle_mesh_efficiency))


def test_the_dp_strategy_reaches_the_floor_on_the_dynamic_plant(gen4, window_cycle, base):
    from hybrid_sim.control.controller import ControllerSettings
    from hybrid_sim.control.energy import EnergyParams
    from hybrid_sim.sim.headless import run_headless

    settings = ControllerSettings(energy=EnergyParams(strategy="dp"))
    s = run_headless(gen4, window_cycle, settings=settings, soc0=base.summary["soc_start"], dt_s=0.01,
                     trajectory=base).summary
    corrected = s["fuel_g"] - base.summary["marginal_g_per_soc"] * (s["soc_end"] - s["soc_start"])
    assert corrected == pytest.approx(base.summary["fuel_g"], rel=0.02)


def test_trajectory_round_trip_and_bad_files(tmp_path, base):
    path = tmp_path / "opt.json"
    base.write(path)
    back = Trajectory.read(path)
    assert back.summary["fuel_g"] == pytest.approx(base.summary["fuel_g"])
    for name, column in base.columns.items():
        np.testing.assert_array_equal(back[name], column)
    bad = tmp_path / "bad.json"
    for text, words in (("{", "is not JSON"), ('{"summary": {}}', "lacks its 'summary' and 'columns'"),
                        ('{"summary": {}, "columns": {"t_s": [0, 1]}}', "column 'speed_mps' is missing")):
        bad.write_text(text)
        with pytest.raises(TrajectoryError, match=words):
            Trajectory.read(bad)
    with pytest.raises(TrajectoryError, match="cannot read"):
        Trajectory.read(tmp_path / "missing.json")


def test_cli_json_holds_the_figures(tmp_path):
    out = tmp_path / "t.json"
    proc = subprocess.run([*CLI, "--cycle", "hwfet", "--vehicle", "prius_gen2",
                           "--soc-step", "0.004", "--n-speed", "20", "--n-torque", "20", "--json", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    for key in ("fuel_g", "fuel_l_per_100km", "mpg_us", "soc_start", "soc_end", "runtime_s", "cycle", "vehicle", "grid"):
        assert key in s
    assert s["cycle"] == "hwfet" and s["vehicle"] == "prius_gen2" and s["grid"]["n_speed"] == 20
    assert 2.0 < s["fuel_l_per_100km"] < 6.0
    assert Trajectory.read(out)["t_s"][-1] == pytest.approx(765.0)


def test_cli_errors_are_one_line():
    proc = subprocess.run([*CLI, "--soc0", "0.99"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    errors = [line for line in proc.stderr.splitlines() if line.startswith("hybrid-sim optimal: error:")]
    assert len(errors) == 1 and "soc_start 0.99 must lie inside" in errors[0]

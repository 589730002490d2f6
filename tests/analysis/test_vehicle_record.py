"""A headless bag records what was simulated (custom_data of metadata.yaml: the vehicle's name, its
parameter file, the controller settings) and ``analyze`` takes the vehicle from that record; a bag
without it (the committed sample bag, recorded before) still gets the gear-ratio guess."""

from __future__ import annotations

import warnings
from pathlib import Path

import yaml

from hybrid_sim.analysis import analyze_bag
from hybrid_sim.cycles import load_cycle
from hybrid_sim.model import load_params
from hybrid_sim.safe_yaml import load_yaml_file
from hybrid_sim.sim.headless import CONTROLLER_KEY, VEHICLE_KEY, VEHICLE_YAML_KEY, BagSink, run_headless

REPO = Path(__file__).resolve().parents[2]
WINDOW = load_cycle("udds").window(0.0, 25.0)


def _run(params, bag: Path) -> None:
    sink = BagSink(bag, params)
    try:
        run_headless(params, WINDOW, sink=sink.write)
    finally:
        sink.close()


def test_analyze_takes_the_vehicle_from_the_bag_record(tmp_path: Path) -> None:
    """A vehicle file of its own (no shipped set has its name or its ratios): analyze reports it."""
    raw = yaml.safe_load((REPO / "hybrid_sim" / "model" / "vehicles" / "prius_gen4.yaml").read_text())
    raw["name"] = "test_car"
    raw["gear"]["final_ratio"]["value"] = 3.1
    raw["vehicle"]["mass_kg"]["value"] = 1500.0
    path = tmp_path / "test_car.yaml"
    path.write_text(yaml.safe_dump(raw))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the parameter set's plausibility notes
        params = load_params(path)
    _run(params, tmp_path / "bag")

    custom = load_yaml_file(tmp_path / "bag" / "metadata.yaml")["rosbag2_bagfile_information"]["custom_data"]
    assert custom[VEHICLE_KEY] == "test_car"
    assert custom[VEHICLE_YAML_KEY] == path.read_text()
    assert yaml.safe_load(custom[CONTROLLER_KEY])["energy"]["soc_target"] == 0.6
    res = analyze_bag(tmp_path / "bag")
    assert (res.vehicle, res.vehicle_source) == ("test_car", "bag record")
    assert (res.final_ratio, res.gear_ratio_source) == (3.1, "bag record")
    assert res.kinematic_residual_max_rad_s <= 1e-6


def test_a_bag_without_the_record_gets_the_gear_ratio_guess() -> None:
    res = analyze_bag(REPO / "bags" / "sample")
    assert (res.vehicle, res.vehicle_source) == ("prius_gen2", "gear ratios")


def test_overridden_parameters_record_the_name_only(tmp_path: Path) -> None:
    """After overrides (a sweep point) the file is not the run's parameter set: not recorded as it."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        params = load_params("prius_gen2", overrides={"vehicle.mass_kg": 1400.0})
    _run(params, tmp_path / "bag")
    custom = load_yaml_file(tmp_path / "bag" / "metadata.yaml")["rosbag2_bagfile_information"]["custom_data"]
    assert custom[VEHICLE_KEY] == "prius_gen2" and VEHICLE_YAML_KEY not in custom
    res = analyze_bag(tmp_path / "bag")
    assert res.vehicle_source == "bag"
    # the gear ratios of the set of that name (the bag's diagnostics carry none)
    assert (res.final_ratio, res.gear_ratio_source) == (params.gear.final_ratio, "vehicle:prius_gen2")

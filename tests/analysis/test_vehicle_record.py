"""A headless bag records what was simulated (custom_data of metadata.yaml: the vehicle's name, its
parameter set, the controller settings) and ``analyze`` takes the vehicle from that record; a bag
without it (the committed sample bag, recorded before) still gets the gear-ratio guess."""

from __future__ import annotations

import warnings
from pathlib import Path

import yaml

from dataclasses import replace

from hybrid_sim.analysis import analyze_bag
from hybrid_sim.analysis.metrics import recorded_vehicle
from hybrid_sim.analysis.series import load_run
from hybrid_sim.bag.record import CONTROLLER_KEY, VEHICLE_KEY, VEHICLE_YAML_KEY
from hybrid_sim.control.controller import ControllerSettings
from hybrid_sim.control.energy import EnergyParams
from hybrid_sim.cycles import load_cycle
from hybrid_sim.model import acceleration_test_params, load_params
from hybrid_sim.model.params import params_from_mapping
from hybrid_sim.safe_yaml import load_yaml, load_yaml_file
from hybrid_sim.sim.headless import BagSink, run_headless

REPO = Path(__file__).resolve().parents[2]
WINDOW = load_cycle("udds").window(0.0, 25.0)


def _run(params, bag: Path, settings: ControllerSettings | None = None, cycle=WINDOW) -> None:
    sink = BagSink(bag, params, settings)
    try:
        run_headless(params, cycle, settings=settings, sink=sink.write)
    finally:
        sink.close()


def _custom(bag: Path) -> dict[str, str]:
    return load_yaml_file(bag / "metadata.yaml")["rosbag2_bagfile_information"]["custom_data"]


def _rebuilt(text: str, like):
    """The parameter set of a record, with the source path of ``like`` (the one field it cannot hold)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return replace(params_from_mapping(load_yaml(text)), source_path=like.source_path)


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


def test_overridden_parameters_record_the_run_set(tmp_path: Path) -> None:
    """After overrides (a sweep point) the bag records the overridden set itself, not the file's:
    ``analyze`` rebuilds exactly the run's parameters."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        params = load_params("prius_gen2", overrides={"vehicle.mass_kg": 1400.0, "gear.final_ratio": 4.0})
    _run(params, tmp_path / "bag")
    custom = _custom(tmp_path / "bag")
    assert custom[VEHICLE_KEY] == "prius_gen2"
    assert _rebuilt(custom[VEHICLE_YAML_KEY], params) == params
    assert _rebuilt(custom[VEHICLE_YAML_KEY], params) != load_params("prius_gen2")
    res = analyze_bag(tmp_path / "bag")
    assert (res.vehicle, res.vehicle_source) == ("prius_gen2", "bag record")
    assert replace(recorded_vehicle(load_run(tmp_path / "bag")), source_path=params.source_path) == params
    assert (res.final_ratio, res.gear_ratio_source) == (4.0, "bag record")
    assert res.kinematic_residual_max_rad_s <= 1e-6


def test_the_record_is_the_set_the_run_resolved(tmp_path: Path) -> None:
    """A full-demand scenario runs at the acceleration test mass: the bag records that set, the
    one its messages were computed with, though the sink was given the file's."""
    params = load_params("prius_gen4")
    _run(params, tmp_path / "bag", cycle=load_cycle("accel_0_100").window(0.0, 2.0))
    recorded = _rebuilt(_custom(tmp_path / "bag")[VEHICLE_YAML_KEY], params)
    assert recorded == acceleration_test_params(params) != params


def test_a_sink_without_the_parameters_records_the_run_messages(tmp_path: Path) -> None:
    """A ``BagSink`` given nothing but the path takes the record from the run's record topics at close."""
    params = load_params("prius_gen4")
    sink = BagSink(tmp_path / "bag")
    try:
        run_headless(params, WINDOW, sink=sink)
    finally:
        sink.close()
    custom = _custom(tmp_path / "bag")
    assert custom[VEHICLE_KEY] == "prius_gen4"
    assert _rebuilt(custom[VEHICLE_YAML_KEY], params) == params
    assert yaml.safe_load(custom[CONTROLLER_KEY]) == yaml.safe_load(_custom_of_sink(tmp_path, params)[CONTROLLER_KEY])
    assert analyze_bag(tmp_path / "bag").vehicle_source == "bag record"


def _custom_of_sink(tmp_path: Path, params) -> dict[str, str]:
    """The record a sink given ``params`` (and the default settings) writes when it opens its bag."""
    sink = BagSink(tmp_path / "opened", params)
    sink.close()
    return _custom(tmp_path / "opened")


def test_analyze_reports_the_recorded_strategy(tmp_path: Path) -> None:
    settings = ControllerSettings(energy=EnergyParams(strategy="ecms", soc_target=0.55))
    _run(load_params("prius_gen2"), tmp_path / "bag", settings)
    res = analyze_bag(tmp_path / "bag")
    assert (res.strategy, res.soc_target) == ("ecms", 0.55)
    assert res.to_json_dict()["strategy"] == "ecms"
    from hybrid_sim.analysis.metrics import summary_rows

    assert ("strategy", "ecms  (SOC target 0.55)") in summary_rows(res)
    assert ("vehicle source", "bag record") in summary_rows(res)


def test_a_bag_without_the_record_has_no_strategy() -> None:
    assert analyze_bag(REPO / "bags" / "sample").strategy is None

"""``model.params.source_text``: the file a parameter set was loaded from, when the file as it is now gives
exactly that set (a headless bag records it, sim.headless.bag_record); reparsed only when its bytes changed."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

from hybrid_sim.model import load_params, params_from_mapping
from hybrid_sim.model.params import source_text, vehicle_path
from hybrid_sim.safe_yaml import load_yaml

SHIPPED = vehicle_path("prius_gen2").read_text(encoding="utf-8")
MASS_LINE = '  mass_kg: {value: 1474.2, unit: "kg",'


def _load(path: Path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the shipped set's plausibility notes
        return load_params(path)


def test_the_file_as_loaded_is_the_text(tmp_path: Path) -> None:
    path = tmp_path / "car.yaml"
    path.write_text(SHIPPED, encoding="utf-8")
    assert source_text(_load(path)) == SHIPPED
    assert source_text(load_params("prius_gen2")) == SHIPPED


def test_a_file_changed_after_loading_is_reparsed(tmp_path: Path) -> None:
    assert MASS_LINE in SHIPPED
    path = tmp_path / "car.yaml"
    path.write_text(SHIPPED, encoding="utf-8")
    params = _load(path)
    commented = "# a comment: the same parameters\n" + SHIPPED
    path.write_text(commented, encoding="utf-8")
    assert source_text(params) == commented
    path.write_text(SHIPPED.replace(MASS_LINE, MASS_LINE.replace("1474.2", "1500.0")), encoding="utf-8")
    assert source_text(params) is None
    path.unlink()
    assert source_text(params) is None


def test_a_changed_or_unsaved_set_has_no_text(tmp_path: Path) -> None:
    params = load_params("prius_gen2")
    heavier = dataclasses.replace(params, vehicle=dataclasses.replace(params.vehicle, mass_kg=1500.0))
    assert source_text(heavier) is None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        assert source_text(load_params("prius_gen2", overrides={"vehicle.mass_kg": 1400.0})) is None
        assert source_text(params_from_mapping(load_yaml(SHIPPED))) is None  # source_path "<mapping>"


def test_windows_newlines_are_recorded_as_newlines(tmp_path: Path) -> None:
    path = tmp_path / "car.yaml"
    path.write_bytes(SHIPPED.replace("\n", "\r\n").encode("utf-8"))
    assert source_text(_load(path)) == SHIPPED

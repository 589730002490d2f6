"""model.params.params_mapping / params_text: a parameter set written out as YAML that
params_from_mapping builds back into exactly that set (the bag's record of a run's vehicle)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from hybrid_sim.model import acceleration_test_params, load_params
from hybrid_sim.model.params import (OPTIONAL, RECORDED_SOURCE, SCHEMA, SHIPPED_VEHICLES, params_from_mapping,
                                     params_mapping, params_text, source_text)
from hybrid_sim.safe_yaml import load_yaml


def _rebuilt(text: str, like):
    return replace(params_from_mapping(load_yaml(text)), source_path=like.source_path)


@pytest.mark.parametrize("vehicle", SHIPPED_VEHICLES)
def test_the_mapping_builds_back_into_the_set(vehicle: str) -> None:
    p = load_params(vehicle)
    for q in (p, acceleration_test_params(p), load_params(vehicle, overrides={"vehicle.mass_kg": 1234.5,
                                                                              "engine.friction_nm": 7.25})):
        mapping = params_mapping(q)
        assert replace(params_from_mapping(mapping), source_path=q.source_path) == q
        for section, schema in SCHEMA.items():  # every leaf but a missing optional table, with the schema's unit
            for key, (unit, _) in schema.items():
                leaf = mapping[section].get(key)
                if leaf is None:
                    assert f"{section}.{key}" in OPTIONAL
                    continue
                assert (leaf["unit"], leaf["source"]) == (unit, RECORDED_SOURCE)
        assert _rebuilt(params_text(q), q) == q


def test_params_text_is_the_file_when_the_file_is_the_set() -> None:
    p = load_params("prius_gen2")
    assert params_text(p) == source_text(p) is not None  # the file's sources kept
    changed = load_params("prius_gen2", overrides={"gear.final_ratio": 4.0})
    text = params_text(changed)
    assert source_text(changed) is None and RECORDED_SOURCE in text
    assert _rebuilt(text, changed).gear.final_ratio == 4.0 != p.gear.final_ratio


def test_an_optional_table_the_set_has_is_written() -> None:
    from hybrid_sim.model.params import vehicle_path
    from hybrid_sim.safe_yaml import load_yaml_file

    raw = load_yaml_file(vehicle_path("prius_gen2"))
    peak = raw["mg2"]["max_power_w"]["value"]
    raw["mg2"]["max_power_curve"] = {"value": {"speed_rad_s": [100.0, 600.0], "power_w": [0.5 * peak, peak]},
                                     "unit": "rad/s -> W", "source": "assumed (test)"}
    p = params_from_mapping(raw)
    assert p.mg2.max_power_curve_w == (0.5 * peak, peak)
    assert params_mapping(p)["mg2"]["max_power_curve"]["value"] == {"speed_rad_s": [100.0, 600.0],
                                                                    "power_w": [0.5 * peak, peak]}
    assert _rebuilt(params_text(p), p) == p

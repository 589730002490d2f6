"""Parameter sets: the shipped ones load; invalid ones fail with a message naming the parameter."""

import copy
import math
import warnings

import pytest
import yaml

from hybrid_sim.model import ParameterError, ParameterWarning, load_params, params_from_mapping
from hybrid_sim.model.params import vehicle_path


def _raw(name="prius_gen2"):
    return yaml.safe_load(vehicle_path(name).read_text())


def _set(raw, dotted, value):
    section, key = dotted.split(".")
    raw[section][key]["value"] = value
    return raw


@pytest.mark.parametrize("name", ["prius_gen2", "prius_gen4"])
def test_shipped_sets_load_with_a_unit_and_source_everywhere(name):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        p = load_params(name)
    assert p.name == name
    assert p.mass.determinant > 0
    # the Prius PSD is profile-shifted (78 ≠ 30 + 2·23), marked so in the YAML: no warning at all
    assert p.gear.profile_shifted
    assert not caught, [str(w.message) for w in caught]


def test_unmarked_profile_shifted_teeth_warn():
    raw = _set(_raw(), "gear.profile_shifted", False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        params_from_mapping(raw, source_path="x.yaml")
    assert any(issubclass(w.category, ParameterWarning) and "z3 + 2·z2" in str(w.message) for w in caught)


def test_gen4_matches_fastsim_where_the_model_allows():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = load_params("prius_gen4")
    v = p.vehicle
    assert (v.mass_kg, v.drag_coefficient, v.frontal_area_m2, v.rolling_coefficient, v.wheel_radius_m) == (1635.0, 0.306, 2.22, 0.0064, 0.3175)
    assert p.gear.mg2_ratio == 3.118
    assert (p.battery.soc_min, p.battery.soc_max, p.battery.aux_load_w) == (0.25, 0.95, 1050.0)


@pytest.mark.parametrize(
    "name, target_g_per_kwh",
    [("prius_gen2", 226.0), ("prius_gen4", 3.6e6 / (0.38 * 43.0e3))],
)
def test_engine_best_bsfc_matches_its_source(name, target_g_per_kwh):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        e = load_params(name).engine
    best = min(
        e.bsfc_g_per_kwh(w, e.best_efficiency_torque_nm(w))
        for w in [e.min_running_speed_rad_s + k * (e.max_speed_rad_s - e.min_running_speed_rad_s) / 400 for k in range(401)]
    )
    assert best == pytest.approx(target_g_per_kwh, rel=0.01)


CASES = [
    ("gear.sun_inertia_kgm2", -0.001, "gear.sun_inertia_kgm2' = -0.001 must be >= 0"),
    ("gear.ring_teeth", 30, "gear.ring_teeth' = 30 must exceed"),
    ("gear.sun_teeth", 30.5, "gear.sun_teeth' = 30.5 must be a positive whole number"),
    ("battery.soc_max", 1.2, "battery.soc_max' = 1.2 must be within [0, 1]"),
    ("battery.soc_min", 0.9, "battery.soc_min' = 0.9 must be below"),
    ("vehicle.mass_kg", float("nan"), "vehicle.mass_kg' = nan must be a finite number"),
    ("mg2.max_torque_nm", "400", "mg2.max_torque_nm' = '400' must be a finite number"),
    ("engine.one_way_clutch", 1, "engine.one_way_clutch' = 1 must be true or false"),
    ("engine.hold_capacity_nm", 1.0, "engine.hold_capacity_nm' = 1.0 must be >= the kinetic friction"),
    ("battery.resistance_discharge_ohm", 1.5, "battery.max_discharge_power_w' = 21000.0 exceeds"),
    ("vehicle.grade_rad", 1.0, "vehicle.grade_rad' = 1.0 must be within"),
]


@pytest.mark.parametrize("dotted, value, message", CASES, ids=[c[0] for c in CASES])
def test_invalid_parameter_is_named_in_the_error(dotted, value, message):
    with pytest.raises(ParameterError, match=None) as info:
        params_from_mapping(_set(_raw(), dotted, value), source_path="bad.yaml")
    assert message in str(info.value)
    assert str(info.value).startswith("bad.yaml: ")


def test_mass_matrix_not_positive_definite_is_rejected():
    raw = _raw()
    for dotted in ("gear.carrier_inertia_kgm2", "gear.planet_inertia_kgm2", "gear.planet_mass_kg", "gear.sun_inertia_kgm2", "engine.inertia_kgm2", "mg1.inertia_kgm2"):
        _set(raw, dotted, 0.0)
    with pytest.raises(ParameterError, match="AC − B²"):
        params_from_mapping(raw, source_path="bad.yaml")


def test_wrong_unit_missing_and_unknown_parameters_are_named():
    raw = _raw()
    raw["engine"]["max_speed_rad_s"]["unit"] = "rpm"
    with pytest.raises(ParameterError, match=r"'engine.max_speed_rad_s' must be given in 'rad/s', not 'rpm'"):
        params_from_mapping(raw)
    raw = _raw()
    del raw["mg1"]["max_power_w"]
    with pytest.raises(ParameterError, match=r"'mg1.max_power_w' is missing"):
        params_from_mapping(raw)
    raw = _raw()
    raw["vehicle"]["colour"] = {"value": 1, "unit": "1", "source": "x"}
    with pytest.raises(ParameterError, match=r"unknown parameter 'vehicle.colour'"):
        params_from_mapping(raw)
    raw = _raw()
    raw["battery"]["capacity_ah"]["source"] = ""
    with pytest.raises(ParameterError, match=r"'battery.capacity_ah' has no source"):
        params_from_mapping(raw)
    raw = _raw()
    raw["battery"]["ocv_curve"]["value"]["soc"] = [0.0, 0.6, 0.5, 1.0, 1.0, 1.0, 1.0]
    with pytest.raises(ParameterError, match=r"'battery.ocv_curve.soc' = .* must increase strictly"):
        params_from_mapping(raw)


def test_unknown_vehicle_name_and_bad_yaml_file(tmp_path):
    with pytest.raises(ParameterError, match="vehicle 'prius_gen9': not a shipped parameter set"):
        load_params("prius_gen9")
    bad = tmp_path / "bad.yaml"
    bad.write_text("gear: [unclosed\n")
    with pytest.raises(ParameterError, match="not valid YAML"):
        load_params(bad)
    with pytest.raises(ParameterError, match="unknown parameter 'vehicle.colour'"):
        load_params("prius_gen2", {"vehicle.colour": 3})

"""Parameter sets: the shipped ones load; invalid ones fail with a message naming the parameter."""

import math
import warnings

import numpy as np

import pytest
import yaml

from hybrid_sim.model import ParameterError, ParameterWarning, load_params, params_from_mapping
from hybrid_sim.model.params import parameter_warnings_ignored, vehicle_path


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


def test_parameter_warnings_ignored_silences_only_parameter_warnings_and_only_in_its_block():
    raw = _set(_raw(), "gear.profile_shifted", False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with parameter_warnings_ignored():
            params_from_mapping(raw, source_path="x.yaml")
            warnings.warn("another warning", UserWarning)
        params_from_mapping(raw, source_path="x.yaml")
    assert [w.category for w in caught] == [UserWarning, ParameterWarning]


def test_fuel_economy_masses_are_the_epa_test_weights_and_aux_the_dyno_load():
    g2, g4 = load_params("prius_gen2"), load_params("prius_gen4")
    assert g2.vehicle.mass_kg == 1474.2 and g4.vehicle.mass_kg == 1530.9  # ETW 3250 / 3375 lb
    assert g2.battery.aux_load_w == g4.battery.aux_load_w == 350.0
    assert g4.vehicle.wheel_radius_m == 0.3175 and g4.gear.mg2_ratio == 3.118


@pytest.mark.parametrize("name", ["prius_gen2", "prius_gen4"])
def test_both_packs_are_the_sourced_nimh_pack_of_1_31_kwh(name):
    """Gen 2 and the Prius Two carry the 6.5 A·h, 1.31 kWh NiMH pack (prius.md B2; techanics.com,
    MathWorks for the Two), not FASTSim's 0.75 kWh Li-ion figure: 1.31 kWh within 10 % at mid-SOC OCV."""
    b = load_params(name).battery
    energy_kwh = b.capacity_ah * b.ocv_v(0.5) / 1000.0
    assert energy_kwh == pytest.approx(1.31, rel=0.10)


# EPA test-car lists, target coast-down F = A + B·v + C·v² in SI (maps.md 5a: 2008 PRIUS 04-NHW2;
# 2016/2022 PRIUS 16-ZV1H, N/V 20.0): N, N/(m/s), N/(m/s)²
EPA_COASTDOWN = {"prius_gen2": (88.595, 1.3842, 0.36426), "prius_gen4": (81.278, 2.9398, 0.30701)}


@pytest.mark.parametrize("name", sorted(EPA_COASTDOWN))
def test_coasting_load_at_the_test_weight_is_the_epa_target_coast_down(name):
    """Rolling resistance, aero drag and the transaxle's spin drag (what resists a car coasting in
    neutral, machines without torque) add up to EPA's target coast-down at every speed."""
    p = load_params(name)
    v, g = p.vehicle, p.gear
    a, b, c = EPA_COASTDOWN[name]
    for speed_mps in (2.0, 10.0, 20.0, 30.0, 45.0):
        ring_rad_s = speed_mps * g.final_ratio / v.wheel_radius_m
        spin_n = g.transaxle_spin_loss_nm_per_rad_s * ring_rad_s * g.final_ratio / v.wheel_radius_m
        force_n = v.rolling_force_n() + v.aero_force_n(speed_mps) + spin_n
        assert force_n == pytest.approx(a + b * speed_mps + c * speed_mps**2, rel=2e-4), speed_mps


def test_engine_maps_hold_their_sources_at_the_grid_nodes():
    e2, e4 = load_params("prius_gen2").engine, load_params("prius_gen4").engine
    # ADVISOR FC_PRIUS_JPN: 1.8322 g/s at 3000 rpm, 68.9 lb-ft: its "Min bsfc = 224"
    w, t = 3000 * math.pi / 30, 68.9 * 1.356
    assert e2.fuel_rate_g_per_s(w, t) == pytest.approx(1.8322, rel=1e-4)
    assert e2.bsfc_g_per_kwh(w, t) == pytest.approx(224.7, abs=0.2)
    # the 2ZR-FXE map scaled to Toyota's 40 % best: its best cell (2000 rpm, 100 N·m) at 40 %
    assert e4.efficiency(2000 * math.pi / 30, 100.0) == pytest.approx(0.40, rel=1e-4)  # 5 digits in the YAML
    ws = np.linspace(e4.min_running_speed_rad_s, e4.max_speed_rad_s, 101)
    ts = np.linspace(5.0, 150.0, 146)
    W, T = np.meshgrid(ws, ts)
    ok = T <= np.vectorize(e4.max_torque_nm)(W)
    assert float(np.max(e4.efficiency(W, T)[ok])) == pytest.approx(0.40, abs=0.002)  # no overshoot between nodes


# ORNL/TM-2006/423 Table B-1, 2004 Prius MG2 + inverter measured (rpm, N·m, P_mech/P_dc)
ORNL_MG2_POINTS = [(303, 109.5, 0.725), (703, 251.0, 0.751), (1104, 89.5, 0.887), (1905, 197.2, 0.898),
                   (2504, 99.4, 0.927), (4204, 50.3, 0.889), (6005, 40.1, 0.858)]


def test_gen2_mg2_map_holds_ornls_measured_efficiency():
    mg2 = load_params("prius_gen2").mg2
    for rpm, torque_nm, measured in ORNL_MG2_POINTS:
        w = rpm * math.pi / 30
        assert w * torque_nm / mg2.electric_power_w(w, torque_nm) == pytest.approx(measured, abs=0.02), (rpm, torque_nm)


def test_map_functions_take_arrays_and_agree_with_the_scalar_calls():
    p = load_params("prius_gen4")
    w = np.array([[150.0, 300.0], [420.0, 500.0]])
    t = np.array([[20.0, 60.0], [100.0, 130.0]])
    fuel = p.engine.fuel_rate_g_per_s(w, t)
    assert fuel.shape == (2, 2) and fuel[1, 0] == p.engine.fuel_rate_g_per_s(420.0, 100.0)
    pe = p.mg2.electric_power_w(-w * 3, t)
    assert pe[0, 1] == p.mg2.electric_power_w(-900.0, 60.0)
    lo, hi = p.mg2.torque_limits_nm(np.array([0.0, 1000.0, 1800.0]))
    assert list(hi) == [p.mg2.torque_limits_nm(x)[1] for x in (0.0, 1000.0, 1800.0)] and hi[2] == 0.0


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

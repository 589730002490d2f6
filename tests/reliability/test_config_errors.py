"""Fault injection: invalid configuration. Every documented parameter check of ``load_params``
fails with a ParameterError naming the parameter and its value, and the same message (one line, no
traceback, exit 2) comes out of the headless runner CLI and the powertrain node; rates that do not
divide, bad node parameters, bad CLI arguments and bad cycle CSVs get one-line errors."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable

import pytest

from hybrid_sim.cycles import CycleError, load_cycle
from hybrid_sim.model import ParameterError, load_params
from reliability_helpers import (
    SHORT_CYCLE,
    assert_clean_error,
    bad_vehicle,
    bin_path,
    run_all,
    ros_argv,
    ros_env,
    set_value,
    write_cycle,
)

Mutation = Callable[[dict[str, Any]], None]

# the shipped gen2 teeth (30/23/78) are profile-shifted: its ParameterWarning is expected here
pytestmark = pytest.mark.filterwarnings("ignore::hybrid_sim.model.params.ParameterWarning")


def _zero_rotating_inertias(raw: dict[str, Any]) -> None:
    """A = B = 0: no inertia on the carrier/sun side -> AC − B² = 0 (not positive definite)."""
    for key in ("carrier_inertia_kgm2", "planet_inertia_kgm2", "planet_mass_kg", "sun_inertia_kgm2"):
        raw["gear"][key]["value"] = 0.0
    raw["engine"]["inertia_kgm2"]["value"] = 0.0
    raw["mg1"]["inertia_kgm2"]["value"] = 0.0


def _delete(section: str, key: str | None = None) -> Mutation:
    def mutate(raw: dict[str, Any]) -> None:
        if key is None:
            del raw[section]
        else:
            del raw[section][key]
    return mutate


def _set_leaf(section: str, key: str, field: str, value: Any) -> Mutation:
    def mutate(raw: dict[str, Any]) -> None:
        raw[section][key][field] = value
    return mutate


def _add_unknown(raw: dict[str, Any]) -> None:
    raw["vehicle"]["wings"] = {"value": 2, "unit": "1", "source": "assumed"}


def _ocv(field: str, values: list[float]) -> Mutation:
    def mutate(raw: dict[str, Any]) -> None:
        raw["battery"]["ocv_curve"]["value"][field] = values
    return mutate


def _map_cell(section: str, name: str, key: str, value: float) -> Mutation:
    def mutate(raw: dict[str, Any]) -> None:
        raw[section][name]["value"][key][0][0] = value
    return mutate


def _engine_speeds(raw: dict[str, Any]) -> None:
    raw["engine"]["firing_speed_rad_s"]["value"] = 600.0  # above max_speed_rad_s = 523.6


# label -> (mutation, substrings the error must contain: the parameter and the value)
CASES: dict[str, tuple[Mutation, tuple[str, ...]]] = {
    "negative_engine_inertia": (set_value("engine", "inertia_kgm2", -0.18), ("'engine.inertia_kgm2'", "-0.18", ">= 0")),
    "negative_mg1_inertia": (set_value("mg1", "inertia_kgm2", -0.0226), ("'mg1.inertia_kgm2'", "-0.0226")),
    "negative_ring_inertia": (set_value("gear", "ring_inertia_kgm2", -0.02), ("'gear.ring_inertia_kgm2'", "-0.02")),
    "negative_mass": (set_value("vehicle", "mass_kg", -1400.0), ("'vehicle.mass_kg'", "-1400", "> 0")),
    "fractional_teeth": (set_value("gear", "sun_teeth", 30.5), ("'gear.sun_teeth'", "30.5", "teeth")),
    "zero_teeth": (set_value("gear", "planet_teeth", 0), ("'gear.planet_teeth'", "= 0", "teeth")),
    "ring_not_above_sun": (set_value("gear", "ring_teeth", 30), ("'gear.ring_teeth' = 30", "'gear.sun_teeth' = 30")),
    "mass_matrix_singular": (_zero_rotating_inertias, ("AC − B² = 0", "positive definite")),
    "soc_window_inverted": (lambda r: (set_value("battery", "soc_min", 0.8)(r), set_value("battery", "soc_max", 0.4)(r)),
                            ("'battery.soc_min' = 0.8", "'battery.soc_max' = 0.4")),
    "soc_max_above_one": (set_value("battery", "soc_max", 1.5), ("'battery.soc_max' = 1.5", "[0, 1]")),
    "soc_min_negative": (set_value("battery", "soc_min", -0.1), ("'battery.soc_min' = -0.1", "[0, 1]")),
    "efficiency_above_one": (_map_cell("mg2", "efficiency_map", "efficiency", 1.2), ("'mg2.efficiency_map.efficiency'[0][0] = 1.2", "(0, 1]")),
    "fuel_rate_negative": (_map_cell("engine", "fuel_map", "fuel_g_per_s", -0.1), ("'engine.fuel_map.fuel_g_per_s'[0][0] = -0.1", "> 0")),
    "nan_value": (set_value("vehicle", "mass_kg", math.nan), ("'vehicle.mass_kg' = nan", "finite")),
    "inf_value": (set_value("gear", "final_ratio", math.inf), ("'gear.final_ratio' = inf", "finite")),
    "string_value": (set_value("gear", "final_ratio", "four"), ("'gear.final_ratio' = 'four'", "finite number")),
    "wrong_unit_rpm": (_set_leaf("engine", "max_speed_rad_s", "unit", "rpm"), ("'engine.max_speed_rad_s'", "'rad/s'", "'rpm'")),
    "missing_source": (_set_leaf("battery", "capacity_ah", "source", ""), ("'battery.capacity_ah'", "no source")),
    "missing_parameter": (_delete("battery", "capacity_ah"), ("'battery.capacity_ah' is missing",)),
    "missing_section": (_delete("locks"), ("section 'locks' is missing",)),
    "unknown_parameter": (_add_unknown, ("unknown parameter 'vehicle.wings'",)),
    "engine_speed_order": (_engine_speeds, ("firing_speed_rad_s (600.0)", "max_speed_rad_s (523.6)")),
    "hold_below_friction": (set_value("engine", "hold_capacity_nm", 1.0), ("'engine.hold_capacity_nm' = 1.0", "'engine.friction_nm' = 9.0")),
    "ocv_not_spanning": (_ocv("soc", [0.1, 0.2, 0.4, 0.5, 0.6, 0.8, 1.0]), ("'battery.ocv_curve.soc'", "0.1", "span [0, 1]")),
    "ocv_not_increasing": (_ocv("soc", [0.0, 0.4, 0.2, 0.5, 0.6, 0.8, 1.0]), ("'battery.ocv_curve.soc'", "increase strictly")),
    "ocv_length_mismatch": (_ocv("voltage_v", [200.0, 210.0]), ("'battery.ocv_curve'", "equal lengths")),
    "discharge_power_impossible": (set_value("battery", "max_discharge_power_w", 1.0e9),
                                   ("'battery.max_discharge_power_w' = 1000000000.0", "V_oc²/(4R)")),
    "grade_too_steep": (set_value("vehicle", "grade_rad", 1.0), ("'vehicle.grade_rad' = 1.0", "±0.785")),
    "bool_not_bool": (set_value("engine", "one_way_clutch", "yes"), ("'engine.one_way_clutch' = 'yes'", "true or false")),
    "zero_mg2_ratio": (set_value("gear", "mg2_ratio", 0.0), ("'gear.mg2_ratio' = 0.0", "> 0")),
}

# the cases also run through the headless CLI and the powertrain node (slower: one process each)
PROCESS_CASES = ("negative_engine_inertia", "fractional_teeth", "ring_not_above_sun", "mass_matrix_singular",
                 "soc_window_inverted", "nan_value", "wrong_unit_rpm")


@pytest.fixture(scope="module")
def bad_files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("bad_vehicles")
    files = {label: bad_vehicle(d, label, mutate) for label, (mutate, _) in CASES.items()}
    (d / "not_mapping.yaml").write_text("- 1\n- 2\n", encoding="utf-8")
    (d / "invalid_yaml.yaml").write_text("gear: [unclosed\n  engine: {\n", encoding="utf-8")
    files["not_mapping"] = d / "not_mapping.yaml"
    files["invalid_yaml"] = d / "invalid_yaml.yaml"
    return files


@pytest.fixture(scope="module")
def short_cycle(tmp_path_factory) -> Path:
    return write_cycle(tmp_path_factory.mktemp("cycle") / "short.csv", SHORT_CYCLE)


# ------------------------------------------------------------------------------- pure, fast
def test_shipped_sets_load() -> None:
    """Control case: the unmodified sets pass, so each failure below is caused by its one change."""
    for name in ("prius_gen2", "prius_gen4"):
        assert load_params(name).mass.determinant > 0.0


@pytest.mark.parametrize("label", sorted(CASES))
def test_load_params_names_parameter_and_value(label: str, bad_files: dict[str, Path]) -> None:
    needles = CASES[label][1]
    with pytest.raises(ParameterError) as info:
        load_params(bad_files[label])
    text = str(info.value)
    for needle in needles:
        assert needle in text, f"{label}: {needle!r} not in {text!r}"
    assert "\n" not in text.strip(), f"{label}: multi-line error {text!r}"
    assert str(bad_files[label]) in text, f"{label}: error does not name the file: {text!r}"


@pytest.mark.parametrize(
    "overrides, needles",
    [
        ({"vehicle.mass_kg": -1.0}, ("'vehicle.mass_kg' = -1.0",)),
        ({"gear.sun_teeth": 0}, ("'gear.sun_teeth' = 0",)),
        ({"battery.nonsense": 1.0}, ("unknown parameter 'battery.nonsense'",)),
    ],
)
def test_overrides_validated_like_the_file(overrides: dict, needles: tuple[str, ...]) -> None:
    with pytest.raises(ParameterError) as info:
        load_params("prius_gen2", overrides=overrides)
    for needle in needles:
        assert needle in str(info.value)


def test_malformed_files(bad_files: dict[str, Path], tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="mapping of sections"):
        load_params(bad_files["not_mapping"])
    with pytest.raises(ParameterError, match="not valid YAML"):
        load_params(bad_files["invalid_yaml"])
    with pytest.raises(ParameterError, match="not a shipped parameter set"):
        load_params(tmp_path / "does_not_exist.yaml")


# ------------------------------------------------------------------------------- bad cycle CSVs
BAD_CSVS: dict[str, tuple[str, str]] = {
    "missing_column": ("time_s,velocity\n0,0\n1,1\n", "missing column(s) speed_mps"),
    "negative_time": ("time_s,speed_mps\n-1,0\n1,1\n", "negative time_s -1"),
    "non_monotonic": ("time_s,speed_mps\n0,0\n2,1\n1,1\n", "not strictly increasing (2 -> 1)"),
    "duplicate_time": ("time_s,speed_mps\n0,0\n1,1\n1,2\n", "not strictly increasing (1 -> 1)"),
    "nan_speed": ("time_s,speed_mps\n0,0\n1,nan\n2,0\n", "NaN"),
    "inf_speed": ("time_s,speed_mps\n0,0\n1,inf\n2,0\n", "not finite"),
    "negative_speed": ("time_s,speed_mps\n0,0\n1,-3\n2,0\n", "negative speed_mps -3"),
    "not_a_number": ("time_s,speed_mps\n0,0\n1,fast\n", "not a number pair"),
    "short_row": ("time_s,speed_mps\n0,0\n1\n", "not a number pair"),
    "empty": ("", "empty file"),
    "one_sample": ("time_s,speed_mps\n0,0\n", "at least 2 samples"),
}


@pytest.fixture(scope="module")
def bad_csvs(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("bad_cycles")
    out = {}
    for label, (text, _) in BAD_CSVS.items():
        out[label] = d / f"{label}.csv"
        out[label].write_text(text, encoding="utf-8")
    out["binary"] = d / "binary.csv"
    out["binary"].write_bytes(bytes(range(256)) * 4)
    return out


@pytest.mark.parametrize("label", sorted(BAD_CSVS))
def test_bad_cycle_csv_raises_cycle_error(label: str, bad_csvs: dict[str, Path]) -> None:
    with pytest.raises(CycleError) as info:
        load_cycle(bad_csvs[label])
    assert BAD_CSVS[label][1] in str(info.value), str(info.value)
    assert "\n" not in str(info.value)


def test_unreadable_cycle_files(bad_csvs: dict[str, Path], tmp_path: Path) -> None:
    with pytest.raises(CycleError, match="cannot read cycle file"):
        load_cycle(bad_csvs["binary"])
    with pytest.raises(CycleError, match="cannot read cycle file"):
        load_cycle(tmp_path)  # a directory
    with pytest.raises(CycleError, match="no such cycle or file"):
        load_cycle(tmp_path / "nope.csv")


# ------------------------------------------------------------------------------- the CLIs
def test_headless_cli_rejects_bad_vehicles(bad_files: dict[str, Path], short_cycle: Path) -> None:
    exe = bin_path("hybrid-sim")
    commands = {label: [*exe, "run", "--headless", "--quiet", "--cycle", str(short_cycle), "--vehicle", str(bad_files[label])]
                for label in PROCESS_CASES + ("not_mapping", "invalid_yaml")}
    results = run_all(commands, timeout_s=120.0)
    for label in PROCESS_CASES:
        line = assert_clean_error(results[label], "hybrid-sim run: error:", *CASES[label][1])
        assert line.startswith("hybrid-sim run: error:")
    assert_clean_error(results["not_mapping"], "mapping of sections")
    assert_clean_error(results["invalid_yaml"], "not valid YAML")


def test_headless_cli_bad_arguments_and_cycles(bad_csvs: dict[str, Path], short_cycle: Path, tmp_path: Path) -> None:
    exe = bin_path("hybrid-sim")
    existing = tmp_path / "exists"
    existing.mkdir()
    (existing / "metadata.yaml").write_text("x")
    run = [*exe, "run", "--headless", "--quiet"]
    commands = {
        "soc0_high": run + ["--cycle", str(short_cycle), "--soc0", "1.5"],
        "soc0_text": run + ["--cycle", str(short_cycle), "--soc0", "abc"],
        "window_empty": run + ["--cycle", str(short_cycle), "--window", "5", "2"],
        "window_beyond": run + ["--cycle", str(short_cycle), "--window", "100", "200"],
        "unknown_cycle": run + ["--cycle", "no_such_cycle"],
        "unknown_vehicle": run + ["--cycle", str(short_cycle), "--vehicle", "prius_gen9"],
        "out_and_balance": run + ["--cycle", str(short_cycle), "--out", str(tmp_path / "b"), "--soc-balance"],
        "out_exists": run + ["--cycle", str(short_cycle), "--out", str(existing)],
        "unknown_option": [*exe, "run", "--headless", "--frobnicate"],
        "unknown_command": [*exe, "frobnicate"],
        "no_headless": [*exe, "run", "--cycle", str(short_cycle)],
        "analyze_no_bag": [*exe, "analyze"],
        "export_no_csv": [*exe, "export", str(tmp_path)],
        **{f"csv_{k}": run + ["--cycle", str(p)] for k, p in bad_csvs.items()},
    }
    results = run_all(commands, timeout_s=120.0)
    assert_clean_error(results["soc0_high"], "--soc0", "1.5")
    assert_clean_error(results["soc0_text"], "--soc0", "'abc'")  # argparse: usage + one error line
    assert_clean_error(results["window_empty"], "window 5.0..2.0")
    assert_clean_error(results["window_beyond"], "beyond")
    assert_clean_error(results["unknown_cycle"], "no such cycle or file", "'no_such_cycle'")
    assert_clean_error(results["unknown_vehicle"], "'prius_gen9'")
    assert_clean_error(results["out_and_balance"], "--out and --soc-balance")
    assert_clean_error(results["out_exists"], str(existing))
    assert_clean_error(results["unknown_option"], "--frobnicate")
    assert_clean_error(results["unknown_command"], "frobnicate")
    assert_clean_error(results["no_headless"], "--headless")
    assert_clean_error(results["analyze_no_bag"], "bag")
    assert_clean_error(results["export_no_csv"], "--csv")
    for label, (_, needle) in BAD_CSVS.items():
        assert_clean_error(results[f"csv_{label}"], "hybrid-sim run: error:", needle)
    assert_clean_error(results["csv_binary"], "cannot read cycle file")


# ------------------------------------------------------------------------------- the ROS nodes
@pytest.mark.ros
def test_powertrain_node_refuses_bad_configuration(ros_isolated, bad_files: dict[str, Path], short_cycle: Path) -> None:
    """The node exits 2 with one fatal line naming the parameter and the value, for bad vehicle
    files and for bad node parameters (rates that do not divide, out of range, wrong type)."""
    env = ros_env()
    commands = {f"vehicle_{label}": ros_argv("powertrain", vehicle=str(bad_files[label]), mode="lockstep")
                for label in ("negative_engine_inertia", "mass_matrix_singular", "soc_window_inverted", "fractional_teeth")}
    node_cases = {
        "publish_not_dividing": ({"publish_rate_hz": 300}, ("publish_rate_hz = 300", "must divide rate_hz = 1000")),
        "rate_not_dividing_1e9": ({"rate_hz": 3000, "publish_rate_hz": 100}, ("rate_hz = 3000", "must divide 1e9")),
        "mode_unknown": ({"mode": "turbo"}, ("mode = 'turbo'", "realtime, lockstep")),
        "soc_out_of_range": ({"initial_soc": 1.5}, ("initial_soc",)),
        "rate_wrong_type": ({"rate_hz": "fast"}, ("rate_hz", "wrong type")),
        "unknown_vehicle": ({"vehicle": "prius_gen9"}, ("'prius_gen9'",)),
    }
    for label, (params, _) in node_cases.items():
        commands[label] = ros_argv("powertrain", **params)
    commands["controller_bad_vehicle"] = ros_argv("controller", vehicle=str(bad_files["negative_engine_inertia"]),
                                                  cycle=str(short_cycle))
    results = run_all(commands, timeout_s=90.0, env=env)
    for label in ("negative_engine_inertia", "mass_matrix_singular", "soc_window_inverted", "fractional_teeth"):
        line = assert_clean_error(results[f"vehicle_{label}"], "invalid parameters", *CASES[label][1])
        assert "parameter vehicle" in line
    for label, (_, needles) in node_cases.items():
        assert_clean_error(results[label], "invalid parameters", *needles)
    assert_clean_error(results["controller_bad_vehicle"], "controller: error:", *CASES["negative_engine_inertia"][1])

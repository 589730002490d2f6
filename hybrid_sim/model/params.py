"""Vehicle parameter sets (docs/model.md, "Parameter sets"): loaded from YAML and validated once
against the schema below (every leaf ``{value, unit, source}``, the unit the schema's), with errors
naming the parameter.
"""

from __future__ import annotations

import contextlib
import copy
import math
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Mapping

from hybrid_sim.safe_yaml import YamlError, bounded_repr, dump_yaml, load_yaml, read_yaml_file

from .components import Battery, ElectricMachine, Engine, GearSet, Vehicle
from .errors import ParameterError

SHIPPED_VEHICLES: tuple[str, ...] = ("prius_gen2", "prius_gen4")
DEFAULT_VEHICLE = "prius_gen2"


class ParameterWarning(UserWarning):
    """A parameter set is usable but suspicious (e.g. z4 ≠ z3 + 2·z2)."""


@contextlib.contextmanager
def parameter_warnings_ignored() -> Iterator[None]:
    """Ignore ParameterWarning (and only it) inside the block: for loads whose caller reports the set its own way."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ParameterWarning)
        yield


@dataclass(frozen=True)
class Locks:
    """Capacities of the commanded locks."""

    mg1_lock_capacity_nm: float  # sun-gear lock ("MG1 blocked"), torque at the sun


@dataclass(frozen=True)
class MassMatrix:
    """Coefficients of the kinetic energy T = ½(A ω1² − 2B ω1ω4 + C ω4²), eq. (30), kg·m².

    Built with the engine and MG1/MG2 rotor inertias, MG2 reflected through its reduction, and the
    car's mass and wheel inertias reflected through the single total ratio i_t (erratum 2).
    """

    a: float
    b: float
    c: float

    @property
    def determinant(self) -> float:
        """AC − B², kg²·m⁴; must be positive (positive-definite kinetic energy)."""
        return self.a * self.c - self.b * self.b


@dataclass(frozen=True)
class Params:
    """A validated vehicle parameter set (immutable)."""

    name: str
    description: str
    gear: GearSet
    engine: Engine
    mg1: ElectricMachine
    mg2: ElectricMachine
    battery: Battery
    vehicle: Vehicle
    locks: Locks
    mass: MassMatrix
    source_path: str


# Validators: (predicate, text of the requirement)
Check = tuple[Callable[[Any], bool], str]
POSITIVE: Check = (lambda v: v > 0.0, "must be > 0")
NON_NEGATIVE: Check = (lambda v: v >= 0.0, "must be >= 0")
FRACTION: Check = (lambda v: 0.0 <= v <= 1.0, "must be within [0, 1]")
EFFICIENCY: Check = (lambda v: 0.0 < v <= 1.0, "must be within (0, 1]")
TEETH: Check = (lambda v: float(v).is_integer() and v >= 1, "must be a positive whole number of teeth")
BOOL: Check = (lambda v: isinstance(v, bool), "must be true or false")
GRADE: Check = (lambda v: abs(v) < math.pi / 4, "must be within ±0.785 rad (±100 %)")

_MACHINE_SCHEMA: dict[str, tuple[str, Check | None]] = {
    "inertia_kgm2": ("kg*m^2", NON_NEGATIVE),
    "max_torque_nm": ("N*m", POSITIVE),
    "max_power_w": ("W", POSITIVE),
    "max_speed_rad_s": ("rad/s", POSITIVE),
    "efficiency_map": ("rad/s, N*m -> 1", None),
    "max_power_curve": ("rad/s -> W", None),
}
# parameters a file may leave out (None then): a machine without a max-power curve has max_power_w at every speed
OPTIONAL: frozenset[str] = frozenset({"mg1.max_power_curve", "mg2.max_power_curve"})
# section -> field -> (unit, check)
SCHEMA: dict[str, dict[str, tuple[str, Check | None]]] = {
    "gear": {
        "sun_teeth": ("1", TEETH),
        "planet_teeth": ("1", TEETH),
        "ring_teeth": ("1", TEETH),
        "carrier_inertia_kgm2": ("kg*m^2", NON_NEGATIVE),
        "planet_inertia_kgm2": ("kg*m^2", NON_NEGATIVE),
        "planet_mass_kg": ("kg", NON_NEGATIVE),
        "planet_orbit_radius_m": ("m", NON_NEGATIVE),
        "sun_inertia_kgm2": ("kg*m^2", NON_NEGATIVE),
        "ring_inertia_kgm2": ("kg*m^2", NON_NEGATIVE),
        "mg2_ratio": ("1", POSITIVE),
        "final_ratio": ("1", POSITIVE),
        "profile_shifted": ("bool", BOOL),
        "transaxle_mesh_efficiency": ("1", EFFICIENCY),
        "transaxle_spin_loss_nm_per_rad_s": ("N*m*s/rad", NON_NEGATIVE),
    },
    "engine": {
        "inertia_kgm2": ("kg*m^2", NON_NEGATIVE),
        "max_torque_curve": ("rad/s -> N*m", None),
        "fuel_map": ("rad/s, N*m -> g/s", None),
        "firing_speed_rad_s": ("rad/s", POSITIVE),
        "min_running_speed_rad_s": ("rad/s", POSITIVE),
        "max_speed_rad_s": ("rad/s", POSITIVE),
        "friction_nm": ("N*m", NON_NEGATIVE),
        "friction_nm_per_rad_s": ("N*m*s/rad", NON_NEGATIVE),
        "friction_nm_per_rad_s2": ("N*m*s^2/rad^2", NON_NEGATIVE),
        "fuel_lhv_j_per_kg": ("J/kg", POSITIVE),
        "fuel_density_kg_per_l": ("kg/L", POSITIVE),
        "hold_capacity_nm": ("N*m", NON_NEGATIVE),
        "one_way_clutch": ("bool", BOOL),
    },
    "mg1": _MACHINE_SCHEMA,
    "mg2": _MACHINE_SCHEMA,
    "battery": {
        "capacity_ah": ("A*h", POSITIVE),
        "ocv_curve": ("1 -> V", None),
        "resistance_discharge_ohm": ("ohm", POSITIVE),
        "resistance_charge_ohm": ("ohm", POSITIVE),
        "max_discharge_power_w": ("W", POSITIVE),
        "max_charge_power_w": ("W", POSITIVE),
        "soc_min": ("1", FRACTION),
        "soc_max": ("1", FRACTION),
        "aux_load_w": ("W", NON_NEGATIVE),
    },
    "vehicle": {
        "mass_kg": ("kg", POSITIVE),
        "wheel_radius_m": ("m", POSITIVE),
        "rolling_coefficient": ("1", NON_NEGATIVE),
        "drag_coefficient": ("1", NON_NEGATIVE),
        "frontal_area_m2": ("m^2", NON_NEGATIVE),
        "air_density_kg_m3": ("kg/m^3", NON_NEGATIVE),
        "grade_rad": ("rad", GRADE),
        "front_wheel_inertia_kgm2": ("kg*m^2", NON_NEGATIVE),
        "rear_wheel_inertia_kgm2": ("kg*m^2", NON_NEGATIVE),
        "max_brake_torque_nm": ("N*m", NON_NEGATIVE),
        "max_speed_mps": ("m/s", POSITIVE),
        "acceleration_mass_kg": ("kg", POSITIVE),
    },
    "locks": {"mg1_lock_capacity_nm": ("N*m", NON_NEGATIVE)},
}


_TOP_LEVEL_TEXT = ("name", "description")


def vehicle_path(name: str) -> Path:
    """Path of a shipped parameter set."""
    return Path(str(resources.files("hybrid_sim.model") / "vehicles" / f"{name}.yaml"))


def load_params(name_or_path: str | Path = DEFAULT_VEHICLE, overrides: Mapping[str, Any] | None = None) -> Params:
    """Load and validate a parameter set: a shipped name (``prius_gen2``, ``prius_gen4``) or a YAML path.

    ``overrides`` maps dotted names to new values, e.g. ``{"vehicle.mass_kg": 1500.0}`` (for
    sweeps and tests); they are validated like the file. Raises :class:`ParameterError` naming the
    first bad parameter and its value.
    """
    text_name = str(name_or_path)
    if text_name in SHIPPED_VEHICLES:
        path = vehicle_path(text_name)
    else:
        path = Path(text_name)
        if not path.is_file():
            raise ParameterError(
                f"vehicle {bounded_repr(text_name)}: not a shipped parameter set ({', '.join(SHIPPED_VEHICLES)}) "
                "nor an existing YAML file"
            )
    try:
        data = read_yaml_file(path)
        raw = load_yaml(data, str(path))
    except YamlError as exc:
        raise ParameterError(str(exc)) from None
    if overrides:
        return params_from_mapping(apply_overrides(raw, overrides), source_path=str(path))
    params = params_from_mapping(raw, source_path=str(path))
    if len(_LOADED) >= _LOADED_MAX:
        _LOADED.clear()
    _LOADED[str(path)] = (data, params)
    return params


_LOADED: dict[str, tuple[bytes, Params]] = {}
"""The file's bytes and the parameter set of the latest :func:`load_params` without overrides, by path."""
_LOADED_MAX = 16


def source_text(params: Params) -> str | None:
    """The text of the YAML file ``params`` came from (``source_path``, newlines as ``\\n``) if that file
    as it is now gives exactly ``params``; else None (e.g. a set changed after loading, by overrides).
    The file is read again; it is parsed again only if its bytes are not those :func:`load_params` parsed."""
    try:
        data = read_yaml_file(params.source_path)
        loaded = _LOADED.get(params.source_path)
        if loaded is not None and loaded[0] == data:
            reloaded = loaded[1]
        else:
            with parameter_warnings_ignored():  # told once already, when it was loaded
                reloaded = params_from_mapping(load_yaml(data, params.source_path), source_path=params.source_path)
        if reloaded != params:
            return None
        return data.decode("utf-8").replace("\r\n", "\n").replace("\r", "\n")
    except (YamlError, ValueError):
        return None


RECORDED_SOURCE = "the run's value (hybrid_sim.model.params.params_mapping)"
"""The ``source`` of every leaf of :func:`params_mapping`: a record of what was run, not a citation."""

# the fields of a table or map parameter: (section, key) -> the YAML keys and the dataclass fields they hold
# (read by params_from_mapping, written by params_mapping)
_TABLES: dict[tuple[str, str], tuple[tuple[str, str], ...]] = {
    ("engine", "max_torque_curve"): (("speed_rad_s", "max_torque_speed_rad_s"), ("torque_nm", "max_torque_nm_table")),
    ("engine", "fuel_map"): (("speed_rad_s", "fuel_map_speed_rad_s"), ("torque_nm", "fuel_map_torque_nm"),
                             ("fuel_g_per_s", "fuel_map_g_per_s")),
    ("battery", "ocv_curve"): (("soc", "ocv_soc"), ("voltage_v", "ocv_v_table")),
    **{(m, "efficiency_map"): (("speed_rad_s", "efficiency_map_speed_rad_s"), ("torque_nm", "efficiency_map_torque_nm"),
                               ("efficiency", "efficiency_map")) for m in ("mg1", "mg2")},
    **{(m, "max_power_curve"): (("speed_rad_s", "max_power_curve_speed_rad_s"), ("power_w", "max_power_curve_w"))
       for m in ("mg1", "mg2")},
}


def _yaml_keys(section: str, key: str) -> tuple[str, ...]:
    """The YAML keys of the table or map parameter ``section.key`` (:data:`_TABLES`), in order."""
    return tuple(name for name, _ in _TABLES[section, key])


def _fields(section: str, key: str, columns: tuple[Any, ...]) -> dict[str, Any]:
    """The dataclass fields of the table or map parameter ``section.key`` (:data:`_TABLES`) holding its parsed
    ``columns`` (in the order of its YAML keys)."""
    return {attribute: column for (_, attribute), column in zip(_TABLES[section, key], columns, strict=True)}


def _listed(value: Any) -> Any:
    """Tuples (of tuples) as lists, for YAML."""
    return [_listed(v) for v in value] if isinstance(value, tuple) else value


def params_mapping(params: Params) -> dict[str, Any]:
    """A parameter mapping of ``params``' values (every leaf ``{value, unit, source}``, the source
    :data:`RECORDED_SOURCE`) that :func:`params_from_mapping` builds back into a set equal to
    ``params`` but for ``source_path``; an optional table that ``params`` lacks is left out."""
    out: dict[str, Any] = {"name": params.name, "description": params.description}
    for section, schema in SCHEMA.items():
        component = getattr(params, section)
        leaves: dict[str, Any] = {}
        for key, (unit, _check) in schema.items():
            columns = _TABLES.get((section, key))
            if columns is None:
                value = getattr(component, key)
            else:
                value = {name: _listed(getattr(component, attribute)) for name, attribute in columns}
                if f"{section}.{key}" in OPTIONAL and not any(value.values()):
                    continue
            leaves[key] = {"value": value, "unit": unit, "source": RECORDED_SOURCE}
        out[section] = leaves
    return out


def params_text(params: Params) -> str:
    """YAML of exactly ``params`` (for a bag's record): the text of its file when that file gives
    exactly ``params`` (:func:`source_text`, the file's sources kept), else :func:`params_mapping`
    written out (a set changed after loading: overrides, the acceleration test mass)."""
    text = source_text(params)
    return dump_yaml(params_mapping(params)) if text is None else text


def apply_overrides(raw: Any, overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of the parsed parameter mapping with dotted-name values replaced (source: 'override')."""
    if not isinstance(raw, Mapping):
        raise ParameterError("a parameter file must be a mapping of sections")
    out = copy.deepcopy(dict(raw))
    for dotted, value in overrides.items():
        section, _, key = str(dotted).partition(".")
        sec = out.get(section)
        if not isinstance(sec, dict) or key not in sec or not isinstance(sec[key], dict):
            raise ParameterError(f"override: unknown parameter '{dotted}'")
        sec[key] = {**sec[key], "value": value, "source": "override"}
    return out


def params_from_mapping(raw: Any, source_path: str = "<mapping>") -> Params:
    """Validate a parameter mapping (the parsed YAML) and build :class:`Params`."""
    where = source_path
    if not isinstance(raw, Mapping):
        raise ParameterError(f"{where}: a parameter file must be a mapping of sections")
    unknown_sections = sorted(str(k) for k in raw if k not in SCHEMA and k not in _TOP_LEVEL_TEXT)
    if unknown_sections:
        raise ParameterError(
            f"{where}: unknown section {bounded_repr(unknown_sections[0])} (expected {', '.join(SCHEMA)}, name, description)"
        )
    for key in _TOP_LEVEL_TEXT:
        if key in raw and not isinstance(raw[key], str):
            raise ParameterError(f"{where}: '{key}' must be text, not {bounded_repr(raw[key])}")
    values: dict[str, dict[str, Any]] = {}
    for section, schema in SCHEMA.items():
        sec = raw.get(section)
        if not isinstance(sec, Mapping):
            raise ParameterError(f"{where}: section '{section}' is missing")
        unknown = sorted(str(k) for k in set(sec) - set(schema))
        if unknown:
            raise ParameterError(f"{where}: unknown parameter '{section}.{bounded_repr(unknown[0])[1:-1]}'")
        values[section] = {}
        for key, (unit, check) in schema.items():
            if key not in sec and f"{section}.{key}" in OPTIONAL:
                values[section][key] = None
                continue
            values[section][key] = _leaf(sec, section, key, unit, check, where)
    return _build(raw, values, where)


def _leaf(sec: Mapping[str, Any], section: str, key: str, unit: str, check: Check | None, where: str) -> Any:
    full = f"{section}.{key}"
    if key not in sec:
        raise ParameterError(f"{where}: parameter '{full}' is missing")
    leaf = sec[key]
    if not isinstance(leaf, Mapping) or "value" not in leaf:
        raise ParameterError(f"{where}: parameter '{full}' must be a mapping with value, unit and source")
    if leaf.get("unit") != unit:
        raise ParameterError(f"{where}: parameter '{full}' must be given in '{unit}', not {bounded_repr(leaf.get('unit'))}")
    source = leaf.get("source", "")
    if not isinstance(source, str):
        raise ParameterError(f"{where}: parameter '{full}' source must be text, not {bounded_repr(source)}")
    if not source.strip():
        raise ParameterError(f"{where}: parameter '{full}' has no source (write 'assumed' if it is)")
    value = leaf["value"]
    if check is None:
        return value
    if check is not BOOL and (isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)):
        raise ParameterError(f"{where}: parameter '{full}' = {bounded_repr(value)} must be a finite number")
    predicate, requirement = check
    if not predicate(value):
        raise ParameterError(f"{where}: parameter '{full}' = {bounded_repr(value)} {requirement}")
    if check is BOOL:
        return value
    return int(value) if check is TEETH else float(value)


def _table(value: Any, section: str, key: str, where: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The table parameter ``section.key`` (its two YAML keys from :data:`_TABLES`) validated."""
    full = f"{section}.{key}"
    x_key, y_key = _yaml_keys(section, key)
    if not isinstance(value, Mapping) or x_key not in value or y_key not in value:
        raise ParameterError(f"{where}: parameter '{full}' must be a table with '{x_key}' and '{y_key}'")
    try:
        xs = tuple(float(x) for x in value[x_key])
        ys = tuple(float(y) for y in value[y_key])
    except (TypeError, ValueError):
        raise ParameterError(f"{where}: parameter '{full}' must hold lists of numbers") from None
    if len(xs) < 2 or len(xs) != len(ys):
        raise ParameterError(f"{where}: parameter '{full}' needs two or more points and equal lengths")
    if not all(math.isfinite(v) for v in xs + ys):
        raise ParameterError(f"{where}: parameter '{full}' holds a non-finite number")
    if any(b <= a for a, b in zip(xs, xs[1:])):
        raise ParameterError(f"{where}: parameter '{full}.{x_key}' = {bounded_repr(list(xs))} must increase strictly")
    if any(y < 0.0 for y in ys):
        raise ParameterError(f"{where}: parameter '{full}.{y_key}' = {bounded_repr(list(ys))} must be >= 0")
    return xs, ys


def _map(value: Any, section: str, key: str, where: str, check: Callable[[float], bool], requirement: str
         ) -> tuple[tuple[float, ...], tuple[float, ...], tuple[tuple[float, ...], ...]]:
    """The 2-D map parameter ``section.key`` validated: {x_key: [...], y_key: [...], z_key: [[...] per x]}, its
    YAML keys from :data:`_TABLES` (speed, torque, the mapped value)."""
    full = f"{section}.{key}"
    x_key, y_key, z_key = _yaml_keys(section, key)
    if not isinstance(value, Mapping) or not all(k in value for k in (x_key, y_key, z_key)):
        raise ParameterError(f"{where}: parameter '{full}' must be a map with '{x_key}', '{y_key}' and '{z_key}'")
    try:
        xs = tuple(float(x) for x in value[x_key])
        ys = tuple(float(y) for y in value[y_key])
        zs = tuple(tuple(float(z) for z in row) for row in value[z_key])
    except (TypeError, ValueError):
        raise ParameterError(f"{where}: parameter '{full}' must hold lists of numbers") from None
    if len(xs) < 2 or len(ys) < 2 or len(zs) != len(xs) or any(len(row) != len(ys) for row in zs):
        raise ParameterError(f"{where}: parameter '{full}.{z_key}' must have one row of {len(ys)} values per speed "
                             f"({len(xs)} rows), with 2 or more speeds and torques")
    for axis_key, axis in ((x_key, xs), (y_key, ys)):
        if not all(math.isfinite(v) for v in axis) or any(b <= a for a, b in zip(axis, axis[1:])):
            raise ParameterError(f"{where}: parameter '{full}.{axis_key}' = {list(axis)} must be finite and increase strictly")
    for i, row in enumerate(zs):
        for j, z in enumerate(row):
            if not (math.isfinite(z) and check(z)):
                raise ParameterError(f"{where}: parameter '{full}.{z_key}'[{i}][{j}] = {z!r} {requirement}")
    return xs, ys, zs


def _build(raw: Mapping[str, Any], values: dict[str, dict[str, Any]], where: str) -> Params:
    g = values["gear"]
    if g["ring_teeth"] <= g["sun_teeth"]:
        raise ParameterError(
            f"{where}: parameter 'gear.ring_teeth' = {g['ring_teeth']} must exceed 'gear.sun_teeth' = {g['sun_teeth']}"
        )
    if g["ring_teeth"] != g["sun_teeth"] + 2 * g["planet_teeth"] and not g["profile_shifted"]:
        warnings.warn(
            f"{where}: gear teeth z4 = {g['ring_teeth']} differ from z3 + 2·z2 = "
            f"{g['sun_teeth'] + 2 * g['planet_teeth']} (profile-shifted gears? mark them with gear.profile_shifted: true)",
            ParameterWarning,
            stacklevel=3,
        )
    gear = GearSet(**g)

    e = dict(values["engine"])
    speeds, torques = _table(e.pop("max_torque_curve"), "engine", "max_torque_curve", where)
    if not e["min_running_speed_rad_s"] <= e["firing_speed_rad_s"] < e["max_speed_rad_s"]:
        raise ParameterError(
            f"{where}: engine speeds must satisfy min_running_speed_rad_s ({e['min_running_speed_rad_s']}) <= "
            f"firing_speed_rad_s ({e['firing_speed_rad_s']}) < max_speed_rad_s ({e['max_speed_rad_s']})"
        )
    if e["hold_capacity_nm"] < e["friction_nm"]:
        raise ParameterError(
            f"{where}: parameter 'engine.hold_capacity_nm' = {e['hold_capacity_nm']} must be >= the kinetic "
            f"friction at rest 'engine.friction_nm' = {e['friction_nm']} (static friction >= kinetic)"
        )
    fuel_map = _map(e.pop("fuel_map"), "engine", "fuel_map", where, lambda v: v > 0.0, "must be > 0")
    engine = Engine(**_fields("engine", "max_torque_curve", (speeds, torques)), **_fields("engine", "fuel_map", fuel_map),
                    **e)

    machines = []
    for name in ("mg1", "mg2"):
        m = dict(values[name])
        mw, mt, mz = _map(m.pop("efficiency_map"), name, "efficiency_map", where, lambda v: 0.0 < v <= 1.0,
                          "must be within (0, 1]")
        if mw[0] <= 0.0 or mt[0] <= 0.0:
            raise ParameterError(f"{where}: parameter '{name}.efficiency_map' must start above zero speed and torque "
                                 "(efficiency is undefined there)")
        curve = m.pop("max_power_curve")
        cw, cp = ((), ()) if curve is None else _table(curve, name, "max_power_curve", where)
        if cp and not (min(cp) > 0.0 and max(cp) <= m["max_power_w"]):
            raise ParameterError(f"{where}: parameter '{name}.max_power_curve.power_w' = {bounded_repr(list(cp))} must be "
                                 f"> 0 and <= '{name}.max_power_w' = {m['max_power_w']}")
        machines.append(ElectricMachine(**_fields(name, "efficiency_map", (mw, mt, mz)),
                                        **_fields(name, "max_power_curve", (cw, cp)), **m))
    mg1, mg2 = machines

    b = dict(values["battery"])
    socs, volts = _table(b.pop("ocv_curve"), "battery", "ocv_curve", where)
    if socs[0] > 0.0 or socs[-1] < 1.0:
        raise ParameterError(f"{where}: parameter 'battery.ocv_curve.soc' = {bounded_repr(list(socs))} must span [0, 1]")
    if min(volts) <= 0.0:
        raise ParameterError(f"{where}: parameter 'battery.ocv_curve.voltage_v' = {bounded_repr(list(volts))} must be > 0")
    if not b["soc_min"] < b["soc_max"]:
        raise ParameterError(
            f"{where}: parameter 'battery.soc_min' = {b['soc_min']} must be below 'battery.soc_max' = {b['soc_max']}"
        )
    battery = Battery(**_fields("battery", "ocv_curve", (socs, volts)), **b)
    v_low = battery.ocv_v(battery.soc_min)
    p_deliverable = v_low * v_low / (4.0 * battery.resistance_discharge_ohm)
    if battery.max_discharge_power_w >= p_deliverable:
        raise ParameterError(
            f"{where}: parameter 'battery.max_discharge_power_w' = {battery.max_discharge_power_w} exceeds what the "
            f"battery can deliver at soc_min, V_oc²/(4R) = {p_deliverable:.0f} W (check 'battery.resistance_discharge_ohm')"
        )

    vehicle = Vehicle(**values["vehicle"])
    locks = Locks(**values["locks"])
    mass = mass_matrix(gear, engine, mg1, mg2, vehicle)
    if not mass.determinant > 0.0 or not mass.a > 0.0:
        raise ParameterError(
            f"{where}: mass matrix not positive definite: A = {mass.a:.6g}, AC − B² = {mass.determinant:.6g} "
            "(check the inertias in 'gear', 'engine', 'mg1', 'mg2', 'vehicle')"
        )
    name = str(raw.get("name", Path(where).stem))
    return Params(
        name=name,
        description=str(raw.get("description", "")),
        gear=gear,
        engine=engine,
        mg1=mg1,
        mg2=mg2,
        battery=battery,
        vehicle=vehicle,
        locks=locks,
        mass=mass,
        source_path=where,
    )


def acceleration_test_params(params: Params) -> Params:
    """The parameter set at its acceleration test mass (``vehicle.acceleration_mass_kg``: curb +
    driver, as a road test), instead of the fuel-economy test mass ``vehicle.mass_kg``."""
    v = params.vehicle
    if v.acceleration_mass_kg == v.mass_kg:
        return params
    vehicle = replace(v, mass_kg=v.acceleration_mass_kg)
    return replace(params, vehicle=vehicle, mass=mass_matrix(params.gear, params.engine, params.mg1, params.mg2, vehicle))


def mass_matrix(gear: GearSet, engine: Engine, mg1: ElectricMachine, mg2: ElectricMachine, vehicle: Vehicle) -> MassMatrix:
    """A, B, C of eq. (30) with i_t for i0 (erratum 2) and MG2 reflected through its reduction."""
    i, i24 = gear.i, gear.i24
    j1 = gear.carrier_inertia_kgm2 + engine.inertia_kgm2
    j2 = gear.planet_inertia_kgm2
    j3 = gear.sun_inertia_kgm2 + mg1.inertia_kgm2
    j4 = gear.ring_inertia_kgm2 + mg2.inertia_kgm2 * gear.mg2_ratio**2
    it = gear.final_ratio
    r = vehicle.wheel_radius_m
    wheels = 2.0 * (vehicle.front_wheel_inertia_kgm2 + vehicle.rear_wheel_inertia_kgm2)
    a = j1 + j2 * (1.0 - i24) ** 2 + gear.planet_mass_kg * gear.planet_orbit_radius_m**2 + j3 * (1.0 + i) ** 2
    b = -j2 * i24 * (1.0 - i24) + j3 * i * (1.0 + i)
    c = j2 * i24**2 + j3 * i**2 + j4 + vehicle.mass_kg * r * r / it**2 + wheels / it**2
    return MassMatrix(a=a, b=b, c=c)

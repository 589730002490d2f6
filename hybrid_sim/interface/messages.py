"""The values of every message of the topic contract (field meanings, units and signs:
docs/topics.md), as rosidl-shaped dicts and as the tuples :mod:`hybrid_sim.interface.encoder`
packs, and validation of torque commands. ROS-free.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hybrid_sim.interface import topics
from hybrid_sim.interface.topics import LEDGER_STATUS, LIMITS_STATUS, LOOP_STATUS
from hybrid_sim.model import Command, State
from hybrid_sim.model.errors import CommandError
from hybrid_sim.safe_yaml import bounded_repr

MAX_NAME_SHOWN = 40
"""Characters of a command's joint name shown in errors (and so in logs and /diagnostics)."""

ODOM_FRAME = "odom"
ODOM_CHILD_FRAME = "base_link"
BATTERY_FRAME = "traction_battery"
POWERTRAIN_FRAME = ""  # JointState, fuel and diagnostics carry no spatial frame
BATTERY_LOCATION = "traction"
HARDWARE_ID = "powertrain"  # DiagnosticStatus.hardware_id
LEDGER_MESSAGE = "energy ledger, J since reset"

# sensor_msgs/BatteryState constants
_STATUS_CHARGING, _STATUS_DISCHARGING, _STATUS_NOT_CHARGING = 1, 2, 3
_HEALTH_GOOD = 1
BATTERY_HEALTH = _HEALTH_GOOD  # power_supply_health published (GOOD)
_TECHNOLOGY = {"nimh": 1, "lion": 2, "li-ion": 2, "liion": 2}
# diagnostic_msgs/DiagnosticStatus levels
DIAG_OK, DIAG_WARN = 0, 1
_IDLE_CURRENT_A = 1e-6  # |current| below this: NOT_CHARGING
# the powertrain/limits status: the locks' states and their reaction torques, N·m
_LIMIT_FLAGS = ("engine_fuelled", "engine_held", "mg1_locked", "wheel_held")
_LIMIT_REACTIONS = ("engine_hold_reaction_nm", "mg1_lock_reaction_nm", "brake_reaction_nm")


def sec_nanosec(stamp_ns: int) -> tuple[int, int]:
    """``builtin_interfaces/Time``'s (sec, nanosec) of integer nanoseconds (>= 0, else ValueError)."""
    stamp_ns = int(stamp_ns)
    if stamp_ns < 0:
        raise ValueError(f"stamp_ns must be >= 0, got {stamp_ns}")
    return divmod(stamp_ns, 1_000_000_000)


def stamp(stamp_ns: int) -> dict[str, int]:
    """``builtin_interfaces/Time`` as a dict from integer nanoseconds (>= 0)."""
    sec, nanosec = sec_nanosec(stamp_ns)
    return {"sec": sec, "nanosec": nanosec}


def _header(stamp_ns: int, frame_id: str = POWERTRAIN_FRAME) -> dict[str, Any]:
    return {"stamp": stamp(stamp_ns), "frame_id": frame_id}


def wheel_effort_nm(state: State) -> float:
    """Signed friction-brake torque on the wheel shaft, N·m (JointState effort of ``wheel``): opposes
    the motion; at rest under the brake, the holding (reaction) torque it exerts."""
    if state.wheel_held:
        return float(state.brake_reaction_nm)
    brake = float(state.brake_nm)
    if state.omega_wheel > 0.0 and brake:
        return -brake
    if state.omega_wheel < 0.0 and brake:
        return brake
    return 0.0


def joint_arrays(state: State) -> tuple[list[float], list[float], list[float]]:
    """JointState ``position``, ``velocity``, ``effort`` in the order of ``topics.JOINT_NAMES``."""
    return (
        [float(state.theta_engine), float(state.theta_planet), float(state.theta_mg1),
         float(state.theta_mg2), float(state.theta_wheel)],
        [float(state.omega_engine), float(state.omega_planet), float(state.omega_mg1),
         float(state.omega_mg2), float(state.omega_wheel)],
        [float(state.engine_nm), 0.0, float(state.mg1_nm), float(state.mg2_nm), wheel_effort_nm(state)],
    )


def joint_state_message(state: State, stamp_ns: int) -> dict[str, Any]:
    position, velocity, effort = joint_arrays(state)
    return {
        "header": _header(stamp_ns),
        "name": list(topics.JOINT_NAMES),
        "position": position,
        "velocity": velocity,
        "effort": effort,
    }


def battery_values(state: State, params: Any) -> tuple[float, float, float, float, float, int, int]:
    """The varying BatteryState fields: ``(voltage, current, charge, capacity, percentage,
    power_supply_status, power_supply_technology)`` (``design_capacity`` = ``capacity``)."""
    capacity_ah = float(params.battery.capacity_ah)
    discharge_a = float(state.battery_current_a)  # model: positive = discharge
    if discharge_a > _IDLE_CURRENT_A:
        status = _STATUS_DISCHARGING
    elif discharge_a < -_IDLE_CURRENT_A:
        status = _STATUS_CHARGING
    else:
        status = _STATUS_NOT_CHARGING
    chemistry = str(getattr(params.battery, "chemistry", "") or "").lower()
    soc = float(state.soc)
    # BatteryState current: negative while discharging
    return (float(state.battery_voltage_v), -discharge_a, soc * capacity_ah, capacity_ah, soc, status,
            _TECHNOLOGY.get(chemistry, 0))


def battery_message(state: State, params: Any, stamp_ns: int) -> dict[str, Any]:
    voltage, current, charge, capacity_ah, percentage, status, technology = battery_values(state, params)
    return {
        "header": _header(stamp_ns, BATTERY_FRAME),
        "voltage": voltage,
        "temperature": math.nan,
        "current": current,
        "charge": charge,
        "capacity": capacity_ah,
        "design_capacity": capacity_ah,
        "percentage": percentage,
        "power_supply_status": status,
        "power_supply_health": BATTERY_HEALTH,
        "power_supply_technology": technology,
        "present": True,
        "cell_voltage": [],
        "cell_temperature": [],
        "location": BATTERY_LOCATION,
        "serial_number": "",
    }


def fuel_vector(state: State, params: Any) -> tuple[float, float, float]:
    """``/powertrain/fuel`` vector: (fuel used g, fuel rate g/s, fuel used L)."""
    density_g_per_l = float(params.engine.fuel_density_kg_per_l) * 1000.0
    return float(state.fuel_g), float(state.fuel_rate_g_per_s), float(state.fuel_g) / density_g_per_l


# The values of the functions above for many periods, from ``Powertrain.recorded_fields`` (arrays
# named as the State's fields): one row per period, the same floats.
def joint_columns(fields: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`joint_arrays` of every period: ``position``, ``velocity``, ``effort``, each ``(n, 5)``."""
    held, brake, omega = np.asarray(fields["wheel_held"]), np.asarray(fields["brake_nm"]), fields["omega_wheel"]
    braking = brake != 0.0
    wheel = np.where(held, fields["brake_reaction_nm"],  # wheel_effort_nm
                     np.where((omega > 0.0) & braking, -brake, np.where((omega < 0.0) & braking, brake, 0.0)))
    return (
        np.column_stack([fields[f"theta_{m}"] for m in ("engine", "planet", "mg1", "mg2", "wheel")]),
        np.column_stack([fields[f"omega_{m}"] for m in ("engine", "planet", "mg1", "mg2", "wheel")]),
        np.column_stack((fields["engine_nm"], np.zeros(len(wheel)), fields["mg1_nm"], fields["mg2_nm"], wheel)),
    )


def battery_columns(fields: Mapping[str, Any], params: Any) -> np.ndarray:
    """:func:`battery_values` of every period, ``(n, 7)``."""
    capacity_ah = float(params.battery.capacity_ah)
    discharge_a = np.asarray(fields["battery_current_a"], dtype=float)
    status = np.where(discharge_a > _IDLE_CURRENT_A, _STATUS_DISCHARGING,
                      np.where(discharge_a < -_IDLE_CURRENT_A, _STATUS_CHARGING, _STATUS_NOT_CHARGING))
    chemistry = str(getattr(params.battery, "chemistry", "") or "").lower()
    soc = np.asarray(fields["soc"], dtype=float)
    n = len(soc)
    return np.column_stack((fields["battery_voltage_v"], -discharge_a, soc * capacity_ah, np.full(n, capacity_ah), soc,
                            status, np.full(n, _TECHNOLOGY.get(chemistry, 0))))


def fuel_columns(fields: Mapping[str, Any], params: Any) -> np.ndarray:
    """:func:`fuel_vector` of every period, ``(n, 3)``."""
    density_g_per_l = float(params.engine.fuel_density_kg_per_l) * 1000.0
    fuel_g = np.asarray(fields["fuel_g"], dtype=float)
    return np.column_stack((fuel_g, fields["fuel_rate_g_per_s"], fuel_g / density_g_per_l))


def ledger_columns(fields: Mapping[str, Any]) -> tuple[list[str], np.ndarray]:
    """:func:`ledger_arrays` of every period: the names, and the values ``(n, len(names))``."""
    ledger = fields["ledger"]
    # an entry per row, transposed (a view): faster to build and to encode than column_stack's copy
    return [str(k) for k in ledger], np.array([np.asarray(v, dtype=float) for v in ledger.values()]).T


def value_text(value: Any) -> str:
    """KeyValue text of a diagnostic value: ``true``/``false``, ``repr`` of a float (round-trips
    exactly), ``str`` otherwise."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def diagnostic_statuses(state: State, diagnostics: Mapping[str, Any] | None = None
                        ) -> list[tuple[int, str, str, list[tuple[str, str]]]]:
    """The three DiagnosticStatus of ``/diagnostics`` of ``state`` as ``(level, name, message,
    [(key, value text), ...])``, hardware_id ``HARDWARE_ID`` (docs/topics.md): the one message of
    :func:`diagnostic_columns`."""
    return [(levels[0], name, messages[0], [(k, texts[0]) for k, texts in values])
            for levels, name, messages, values in diagnostic_columns(*state_diagnostic_fields(state, diagnostics))]


def state_diagnostic_fields(state: State, diagnostics: Mapping[str, Any] | None = None) -> tuple[dict[str, Any], list, list]:
    """The arguments of :func:`diagnostic_columns` for the one message of ``state``."""
    fields: dict[str, Any] = {k: [getattr(state, k)] for k in (*_DIAGNOSTIC_FLOATS, *_DIAGNOSTIC_FLAGS)}
    fields["ledger"] = {k: [v] for k, v in state.ledger.items()}
    return fields, [tuple(state.clamped)], [diagnostics or {}]


_OVERSPEED_MEMBERS = ("engine", "mg1", "mg2")
# the State's fields that /diagnostics reads (besides ``ledger`` and ``clamped``): floats, then flags
_DIAGNOSTIC_FLOATS = ("engine_nm", "mg1_nm", "mg2_nm", "brake_nm", *_LIMIT_REACTIONS,
                      *(f"{m}_speed_ratio_peak" for m in _OVERSPEED_MEMBERS))
_DIAGNOSTIC_FLAGS = (*_LIMIT_FLAGS, *(f"{m}_overspeed" for m in _OVERSPEED_MEMBERS))


def _floats(values: Any) -> list[float]:
    """``values`` (an array or a sequence of numbers) as Python floats: ``float`` of each, at numpy's speed."""
    return np.asarray(values, dtype=float).tolist()


def diagnostic_columns(fields: Mapping[str, Any], clamped: Sequence[tuple[str, ...]], loops: Sequence[Mapping[str, Any]]
                       ) -> list[tuple[list[int], str, list[str], list[tuple[str, list[str]]]]]:
    """:func:`diagnostic_statuses` of ``n`` messages at once, each status as ``(levels, name,
    messages, [(key, value texts), ...])`` with one entry per message in each list. ``fields``:
    the State's fields of the messages (``fields[k]``: ``n`` values; ``ledger``: a mapping of
    them), ``clamped``: their clamp names, ``loops``: the loop's counters of each (the same keys)."""
    n = len(loops)
    keys = list(loops[0]) if n else []
    if any(list(loop) != keys for loop in loops):
        raise ValueError("the loop counters of the messages have different keys")
    ledger = [(str(k), list(map(repr, _floats(v)))) for k, v in fields["ledger"].items()]
    loop_levels = [DIAG_WARN if (int(loop.get("overruns", 0) or 0) > 0 or bool(loop.get("safe_state", False))) else DIAG_OK
                   for loop in loops]
    loop_messages = ["safe state (command timeout)" if loop.get("safe_state") else ("overruns" if level else "ok")
                     for loop, level in zip(loops, loop_levels)]
    floats = {k: _floats(fields[k]) for k in _DIAGNOSTIC_FLOATS}
    flags = {k: np.asarray(fields[k], dtype=bool).tolist() for k in _DIAGNOSTIC_FLAGS}
    limits = [("clamped", [",".join(names) for names in clamped])]
    limits.extend((k, list(map(repr, floats[k]))) for k in ("engine_nm", "mg1_nm", "mg2_nm", "brake_nm"))
    limits.extend((k, [value_text(flag) for flag in flags[k]]) for k in _LIMIT_FLAGS)
    limits.extend((k, list(map(repr, floats[k]))) for k in _LIMIT_REACTIONS)
    # overspeed: WARN while a member is above its maximum speed, with its peak |ω|/ω_max this period
    over = [[(m, floats[f"{m}_speed_ratio_peak"][j]) for m in _OVERSPEED_MEMBERS if flags[f"{m}_overspeed"][j]]
            for j in range(n)]
    limits.append(("overspeed", [",".join(m for m, _ in members) for members in over]))
    limits.extend((f"{m}_speed_ratio_peak", list(map(repr, floats[f"{m}_speed_ratio_peak"]))) for m in _OVERSPEED_MEMBERS)
    problems = [[f"overspeed: {m} at {ratio:.2f} of its maximum speed" for m, ratio in members]
                + (["clamped: " + ",".join(names)] if names else []) for members, names in zip(over, clamped)]
    return [
        ([DIAG_OK] * n, LEDGER_STATUS, [LEDGER_MESSAGE] * n, ledger),
        (loop_levels, LOOP_STATUS, loop_messages, [(str(k), [value_text(loop[k]) for loop in loops]) for k in keys]),
        ([DIAG_WARN if p else DIAG_OK for p in problems], LIMITS_STATUS,
         ["; ".join(p) if p else "within limits" for p in problems], limits),
    ]


def ledger_arrays(state: State) -> tuple[list[str], list[float]]:
    """``/powertrain/ledger``: the energy-ledger entries of the model (names, J since reset)."""
    return [str(k) for k in state.ledger], ledger_values(state)


def ledger_values(state: State) -> list[float]:
    """The values of :func:`ledger_arrays` alone (J since reset, in the order of the entries)."""
    return [float(v) for v in state.ledger.values()]


def parse_torque_command(names: Sequence[str], efforts: Sequence[float],
                         default: Command | None = None) -> Command:
    """Validate a ``/powertrain/torque_cmd`` JointState (its ``name`` and ``effort``) into a Command.

    Names ⊂ ``topics.COMMAND_NAMES``; a name left out takes its value from ``default`` (all zero,
    brake released, MG1 lock released if not given). Raises ``CommandError`` naming the problem:
    empty command, length mismatch, unknown or duplicate name, non-finite effort, negative brake,
    ``mg1_lock`` other than 0.0/1.0. Limits are not checked here (the model clamps and reports).
    """
    names = list(names)
    efforts = list(efforts)
    if not names:
        raise CommandError("torque command names no joint (empty name array)")
    if len(names) != len(efforts):
        raise CommandError(f"torque command length mismatch: {len(names)} names but {len(efforts)} efforts")
    seen: set[str] = set()
    values: dict[str, float] = {}
    for name, effort in zip(names, efforts):
        if name not in topics.COMMAND_NAMES:
            raise CommandError(f"torque command has unknown name {bounded_repr(name, MAX_NAME_SHOWN)} "
                               f"(allowed: {', '.join(topics.COMMAND_NAMES)})")
        if name in seen:
            raise CommandError(f"torque command names {name!r} twice")
        seen.add(name)
        try:
            value = float(effort)
        except (TypeError, ValueError):
            raise CommandError(f"torque command effort for {name!r} is not a number: {bounded_repr(effort)}") from None
        if not math.isfinite(value):
            raise CommandError(f"torque command effort for {name!r} is not finite: {value!r}")
        values[name] = value
    if values.get("brake", 0.0) < 0.0:
        raise CommandError(f"torque command brake must be >= 0 N·m at the wheels, got {values['brake']!r}")
    if "mg1_lock" in values and values["mg1_lock"] not in (0.0, 1.0):
        raise CommandError(f"torque command mg1_lock must be 1.0 (engaged) or 0.0 (released), got {values['mg1_lock']!r}")
    base = default if default is not None else Command(engine_nm=0.0, mg1_nm=0.0, mg2_nm=0.0, brake_nm=0.0, mg1_lock=False)
    return Command(
        engine_nm=values.get("engine", base.engine_nm),
        mg1_nm=values.get("mg1", base.mg1_nm),
        mg2_nm=values.get("mg2", base.mg2_nm),
        brake_nm=values.get("brake", base.brake_nm),
        mg1_lock=(values["mg1_lock"] == 1.0) if "mg1_lock" in values else bool(base.mg1_lock),
    )


def command_efforts(cmd: Command) -> list[float]:
    """Efforts of ``/powertrain/torque_cmd`` in the order of ``topics.COMMAND_NAMES`` (N·m; mg1_lock
    1.0 engaged / 0.0 released)."""
    return [float(cmd.engine_nm), float(cmd.mg1_nm), float(cmd.mg2_nm), float(cmd.brake_nm), 1.0 if cmd.mg1_lock else 0.0]


def vehicle_record(params: Any) -> str:
    """``/powertrain/vehicle``: the run's vehicle parameter set as YAML that ``params_from_mapping``
    builds back into exactly ``params`` (:func:`hybrid_sim.model.params.params_text`)."""
    from hybrid_sim.model.params import params_text

    return params_text(params)


def controller_record(settings: Any) -> str:
    """``/controller/config``: the run's controller settings (a ``ControllerSettings``) as YAML, the
    fields of its dataclasses in their order."""
    import dataclasses

    from hybrid_sim.safe_yaml import dump_yaml

    return dump_yaml(dataclasses.asdict(settings))

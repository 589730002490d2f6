"""Synthetic rosbag2 MCAP bags written with ``rosbags``' own writer (a "foreign" writer: none of this
project's recording code is used), carrying the simulator's topics with data whose analysis answers
are known in closed form.

The run (``duration_s`` = T, sample period dt = 1/rate_hz, samples at t_k = t0 + k·dt, k = 0..N-1):

- speed: constant acceleration 0 → ``v_max_mps`` over the first quarter, cruise at ``v_max_mps`` for
  the middle half, constant deceleration to 0 over the last quarter; the odometry position is the
  exact integral of that speed.
- target speed = speed + 0.3 m/s during the acceleration quarter, − 0.1 m/s while cruising, + 0 while
  braking (so the tracking error is known sample by sample).
- fuel: constant rate ``fuel_rate_g_s`` while t < 3T/4, 0 afterwards; vector.z (litres) uses
  ``density_kg_l``.
- SOC: linear from ``soc_start`` to ``soc_end``.
- shafts: ω4 = ω_mg2 = ω_ring = v/r_wheel·i_t (Gen 2: MG2 on the ring, 1:1), ω_wheel = v/r_wheel,
  ω1 = ω_engine = 0 in EV (first eighth) and 200 rad/s afterwards, ω3 = ω_mg1 = ω1(1+i) − i·ω4
  plus ``residual_rad_s`` at exactly one sample (so the recorded kinematic residual max is known).
- regimes (std_msgs/String, on change): "ev" at 0, "hybrid" at T/8, "cruise" at T/4, "regen" at 3T/4.
- ledger (diagnostics "powertrain/ledger"): energies that close to ``ledger_residual_j`` at the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from hybrid_sim.interface import topics as T

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_t = TYPESTORE.types

ALL_TOPICS = tuple(t for t in T.TOPIC_TYPES if t not in T.RECORD_TOPICS)  # the data topics: no run record


@dataclass
class Expected:
    """The analytic answers for a synthetic bag."""

    duration_s: float
    distance_m: float
    fuel_g: float
    fuel_l: float
    soc_start: float
    soc_end: float
    regime_time_s: dict[str, float]
    regime_count: dict[str, int]
    speed_error_max_mps: float
    speed_error_rms_mps: float
    kinematic_residual_max_rad_s: float
    gear_ratio: float
    ledger_end_j: dict[str, float]
    energy_residual_rel: float
    overruns: int
    n_samples: int
    counts: dict[str, int] = field(default_factory=dict)


def _stamp(t_s: float):
    sec = math.floor(t_s)
    nsec = int(round((t_s - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return _t["builtin_interfaces/msg/Time"](sec=int(sec), nanosec=nsec)


def _header(t_s: float, frame: str = ""):
    return _t["std_msgs/msg/Header"](stamp=_stamp(t_s), frame_id=frame)


def _kv(key: str, value: str):
    return _t["diagnostic_msgs/msg/KeyValue"](key=key, value=value)


def _status(name: str, values: list[tuple[str, str]]):
    return _t["diagnostic_msgs/msg/DiagnosticStatus"](
        level=0, name=name, message="", hardware_id="hybrid_sim",
        values=[_kv(k, v) for k, v in values])


def speed_profile(t_rel: np.ndarray, duration_s: float, v_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Speed (m/s) and distance (m) of the trapezoid profile at relative times ``t_rel``."""
    ta = duration_s / 4.0
    tb = 3.0 * duration_s / 4.0
    a = v_max / ta
    v = np.where(t_rel < ta, a * t_rel, np.where(t_rel < tb, v_max, np.maximum(v_max - a * (t_rel - tb), 0.0)))
    d_acc = 0.5 * a * np.minimum(t_rel, ta) ** 2
    d_cru = v_max * np.clip(t_rel - ta, 0.0, tb - ta)
    tau = np.clip(t_rel - tb, 0.0, ta)
    d_brk = v_max * tau - 0.5 * a * tau**2
    return v, d_acc + d_cru + d_brk


def write_synthetic_bag(
    path: Path | str,
    *,
    duration_s: float = 20.0,
    rate_hz: float = 100.0,
    t0_s: float = 1000.0,
    v_max_mps: float = 15.0,
    fuel_rate_g_s: float = 1.5,
    density_kg_l: float = 0.745,
    soc_start: float = 0.60,
    soc_end: float = 0.55,
    gear_ratio: float = 2.6,
    final_drive: float = 4.113,
    wheel_radius_m: float = 0.311,
    residual_rad_s: float = 0.0,
    ledger_residual_j: float = 0.0,
    overruns: int = 3,
    topics: tuple[str, ...] = ALL_TOPICS,
    publish_params: bool = True,
    vehicle: str = "prius_gen2",
    compress: bool = True,
) -> Expected:
    """Write the synthetic run described in the module docstring to ``path`` (a new bag folder)."""
    path = Path(path)
    n = int(round(duration_s * rate_hz))
    dt = 1.0 / rate_hz
    k = np.arange(n)
    t = t0_s + k * dt
    t_rel = k * dt
    T_run = (n - 1) * dt  # the recorded span, first to last sample
    v, dist = speed_profile(t_rel, duration_s, v_max_mps)
    err = np.where(t_rel < duration_s / 4, 0.3, np.where(t_rel < 3 * duration_s / 4, -0.1, 0.0))
    target = v + err
    fuel_on = t_rel < 3 * duration_s / 4
    fuel_g = fuel_rate_g_s * np.minimum(t_rel, 3 * duration_s / 4)
    soc = soc_start + (soc_end - soc_start) * t_rel / T_run
    w_wheel = v / wheel_radius_m
    w4 = w_wheel * final_drive
    w1 = np.where(t_rel < duration_s / 8, 0.0, 200.0)
    w3 = w1 * (1 + gear_ratio) - gear_ratio * w4
    k_spike = n // 2
    w3 = w3.copy()
    w3[k_spike] += residual_rad_s
    w_planet = (w1 - w4) * 78.0 / 23.0 * 0.5  # arbitrary, not analysed
    eng_nm = np.where(w1 > 0, 80.0, 0.0)
    mg1_nm = -eng_nm * 30.0 / 108.0
    mg2_nm = np.where(t_rel < duration_s / 4, 120.0, np.where(t_rel < 3 * duration_s / 4, 10.0, -60.0))
    brake_nm = np.where(t_rel >= 3 * duration_s / 4, 200.0, 0.0)
    theta = np.cumsum(np.vstack([w1, w_planet, w3, w4, w_wheel]), axis=1) * dt
    volt = 201.6 + 5.0 * np.sin(t_rel)
    cur = np.where(t_rel < duration_s / 4, -30.0, 10.0)  # BatteryState: negative = discharging

    # regimes: (relative start time, name)
    regimes = [(0.0, "ev"), (duration_s / 8, "hybrid"), (duration_s / 4, "cruise"), (3 * duration_s / 4, "regen")]
    # ledger (the model's LEDGER_KEYS) at the end, growing linearly from zero; it closes to
    # residual_j = ledger_residual_j: sources (fuel + battery chemical) - sinks - kinetic change.
    scale = t_rel / T_run
    F = 43.0e6 * float(fuel_g[-1]) / 1000.0
    led_end = {
        "fuel_chemical_j": F, "engine_shaft_j": 0.35 * F, "engine_loss_j": 0.65 * F,
        "mg1_shaft_j": -0.10 * F, "mg1_electric_j": -0.09 * F, "mg1_loss_j": 0.01 * F,
        "mg2_shaft_j": 0.30 * F, "mg2_electric_j": 0.33 * F, "mg2_loss_j": 0.03 * F,
        "battery_chemical_j": 0.27 * F, "battery_terminal_j": 0.25 * F, "battery_loss_j": 0.02 * F,
        "aux_load_j": 0.01 * F, "rolling_j": 0.10 * F, "aero_j": 0.10 * F, "grade_j": 0.0,
        "brake_j": 0.35 * F - ledger_residual_j, "lock_friction_j": 0.0,
        "kinetic_j": 0.0, "kinetic_change_j": 0.0, "residual_j": ledger_residual_j,
    }
    led_den = 0.95 * F + led_end["brake_j"]

    # i must come from somewhere: published as the status "powertrain/params"
    params_values = [("vehicle", vehicle), ("gear_ratio", repr(gear_ratio)), ("final_drive", repr(final_drive)),
                     ("wheel_radius_m", repr(wheel_radius_m)), ("fuel_density_kg_l", repr(density_kg_l))]

    counts = {tp: 0 for tp in topics}
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if compress:  # zstd-compressed MCAP chunks, as rosbag2 writes them
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer as w:
        conns = {tp: w.add_connection(tp, T.TOPIC_TYPES[tp], typestore=TYPESTORE) for tp in topics}
        ser = TYPESTORE.serialize_cdr

        def put(tp: str, msg, t_s: float) -> None:
            if tp in conns:
                w.write(conns[tp], int(round(t_s * 1e9)), ser(msg, T.TOPIC_TYPES[tp]))
                counts[tp] += 1

        ri = 0
        JS = _t["sensor_msgs/msg/JointState"]
        BS = _t["sensor_msgs/msg/BatteryState"]
        OD = _t["nav_msgs/msg/Odometry"]
        V3S = _t["geometry_msgs/msg/Vector3Stamped"]
        V3 = _t["geometry_msgs/msg/Vector3"]
        TWS = _t["geometry_msgs/msg/TwistStamped"]
        TW = _t["geometry_msgs/msg/Twist"]
        WRS = _t["geometry_msgs/msg/WrenchStamped"]
        WR = _t["geometry_msgs/msg/Wrench"]
        DA = _t["diagnostic_msgs/msg/DiagnosticArray"]
        STR = _t["std_msgs/msg/String"]
        CLK = _t["rosgraph_msgs/msg/Clock"]
        PWC = _t["geometry_msgs/msg/PoseWithCovariance"]
        TWC = _t["geometry_msgs/msg/TwistWithCovariance"]
        POSE = _t["geometry_msgs/msg/Pose"]
        PT = _t["geometry_msgs/msg/Point"]
        Q = _t["geometry_msgs/msg/Quaternion"]
        cov = np.zeros(36)
        zero3 = V3(x=0.0, y=0.0, z=0.0)
        for i in range(n):
            ti = float(t[i])
            while ri < len(regimes) and t_rel[i] >= regimes[ri][0] - 1e-12:
                put(T.REGIME, STR(data=regimes[ri][1]), ti)
                ri += 1
            put(T.CLOCK, CLK(clock=_stamp(ti)), ti)
            put(T.BATTERY, BS(header=_header(ti), voltage=float(volt[i]), temperature=float("nan"),
                              current=float(cur[i]), charge=float(6.5 * soc[i]), capacity=6.5,
                              design_capacity=6.5, percentage=float(soc[i]), power_supply_status=0,
                              power_supply_health=0, power_supply_technology=0, present=True,
                              cell_voltage=np.zeros(0, np.float32), cell_temperature=np.zeros(0, np.float32),
                              location="hv", serial_number=""), ti)
            put(T.ODOMETRY, OD(header=_header(ti, "odom"), child_frame_id="base_link",
                               pose=PWC(pose=POSE(position=PT(x=float(dist[i]), y=0.0, z=0.0),
                                                  orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0)), covariance=cov),
                               twist=TWC(twist=TW(linear=V3(x=float(v[i]), y=0.0, z=0.0), angular=zero3),
                                         covariance=cov)), ti)
            put(T.FUEL, V3S(header=_header(ti), vector=V3(
                x=float(fuel_g[i]), y=float(fuel_rate_g_s if fuel_on[i] else 0.0),
                z=float(fuel_g[i] / (density_kg_l * 1000.0)))), ti)
            put(T.LEDGER, JS(header=_header(ti), name=list(led_end),
                             position=np.array([float(val * scale[i]) for val in led_end.values()]),
                             velocity=np.zeros(0), effort=np.zeros(0)), ti)
            stats = [
                _status("powertrain/ledger", [(key, repr(float(val * scale[i]))) for key, val in led_end.items()]),
                _status("powertrain/loop", [("overruns", str(int(overruns * i // max(n - 1, 1)))),
                                            ("steps", str(10 * i)), ("mode", "lockstep")]),
            ]
            if publish_params:
                stats.append(_status("powertrain/params", params_values))
            put(T.DIAGNOSTICS, DA(header=_header(ti), status=stats), ti)
            put(T.JOINT_STATES, JS(header=_header(ti), name=list(T.JOINT_NAMES),
                                   position=theta[:, i].copy(),
                                   velocity=np.array([w1[i], w_planet[i], w3[i], w4[i], w_wheel[i]]),
                                   effort=np.array([eng_nm[i], 0.0, mg1_nm[i], mg2_nm[i], -brake_nm[i]])), ti)
            put(T.TORQUE_CMD, JS(header=_header(ti), name=list(T.COMMAND_NAMES), position=np.zeros(0),
                                 velocity=np.zeros(0),
                                 effort=np.array([eng_nm[i], mg1_nm[i], mg2_nm[i], brake_nm[i], 0.0])), ti)
            put(T.TARGET_SPEED, TWS(header=_header(ti), twist=TW(linear=V3(x=float(target[i]), y=0.0, z=0.0),
                                                                angular=zero3)), ti)
            put(T.DEMAND, WRS(header=_header(ti), wrench=WR(force=V3(x=float(brake_nm[i]), y=0.0, z=0.0),
                                                           torque=V3(x=0.0, y=float(mg2_nm[i] * final_drive), z=0.0))), ti)

    end_rel = T_run
    starts = [r[0] for r in regimes] + [end_rel]
    regime_time = {}
    for j, (s, name) in enumerate(regimes):
        regime_time[name] = regime_time.get(name, 0.0) + (min(starts[j + 1], end_rel) - s)
    # the regime messages are stamped at the first sample at or after the switch time
    regime_time = {}
    sw = []
    for s, name in regimes:
        kk = int(np.argmax(t_rel >= s - 1e-12))
        sw.append((t_rel[kk], name))
    for j, (s, name) in enumerate(sw):
        e = sw[j + 1][0] if j + 1 < len(sw) else end_rel
        regime_time[name] = regime_time.get(name, 0.0) + (e - s)
    return Expected(
        duration_s=T_run,
        distance_m=float(dist[-1] - dist[0]),
        fuel_g=float(fuel_g[-1] - fuel_g[0]),
        fuel_l=float((fuel_g[-1] - fuel_g[0]) / (density_kg_l * 1000.0)),
        soc_start=float(soc[0]),
        soc_end=float(soc[-1]),
        regime_time_s=regime_time,
        regime_count={name: 1 for _, name in regimes},
        speed_error_max_mps=float(np.max(np.abs(err))),
        speed_error_rms_mps=float(np.sqrt(np.mean(err**2))),
        kinematic_residual_max_rad_s=abs(residual_rad_s),
        gear_ratio=gear_ratio,
        ledger_end_j=led_end,
        energy_residual_rel=ledger_residual_j / led_den,
        overruns=overruns,
        n_samples=n,
        counts=counts,
    )

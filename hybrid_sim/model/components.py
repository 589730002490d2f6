"""Components of the power-split powertrain (docs/model.md, "Components"): frozen dataclasses of
validated SI parameters with the functions the integrator and the controllers need. Torques are
signed (positive = motoring in the shaft's positive direction), speeds rad/s, powers W. The maps are
evaluated by the kernel's functions; the functions take floats or numpy arrays (broadcast).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import kernel, maps

GRAVITY_MPS2 = 9.80665


def interp(x, xs: tuple[float, ...], ys: tuple[float, ...]):
    """Piecewise-linear interpolation of the table (xs, ys) at x, held constant outside it (a float,
    or an array: element by element the same arithmetic, so the same floats)."""
    if type(x) is not float and np.ndim(x) != 0:  # kernel.interp at each element
        values = np.ascontiguousarray(x, dtype=float)
        out = np.empty(values.shape)
        if kernel.jit_enabled():
            kernel.interp_many(values.reshape(-1), np.asarray(xs, dtype=float), np.asarray(ys, dtype=float),
                               out.reshape(-1))
        else:  # lists index faster in CPython
            kernel.interp_many(values.ravel().tolist(), xs, ys, out.reshape(-1))
        return out
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    k = bisect_right(xs, x)
    x0, x1 = xs[k - 1], xs[k]
    return ys[k - 1] + (ys[k] - ys[k - 1]) * (x - x0) / (x1 - x0)


@dataclass(frozen=True)
class GearSet:
    """Planetary power-split device and the drive line to the wheels.

    Members (paper's numbering): 1 carrier (engine), 2 planet pinions (all of them together,
    erratum 6), 3 sun (MG1), 4 ring (output, MG2 through ``mg2_ratio``).
    """

    sun_teeth: int  # z3
    planet_teeth: int  # z2
    ring_teeth: int  # z4
    carrier_inertia_kgm2: float  # carrier alone; the engine's inertia is added in the mass matrix
    planet_inertia_kgm2: float  # J2, all pinions about their own axes
    planet_mass_kg: float  # m2, all pinions
    planet_orbit_radius_m: float  # R2
    sun_inertia_kgm2: float  # sun gear alone (MG1 rotor added in the mass matrix)
    ring_inertia_kgm2: float  # ring gear and output shaft alone (MG2 rotor added, reflected)
    mg2_ratio: float  # MG2 shaft speed / ring speed (1 for Gen 2, 3.118 for Gen 4)
    final_ratio: float  # i_t = i0·i1·i2, ring speed / wheel speed (erratum 2)
    profile_shifted: bool = False  # z4 ≠ z3 + 2·z2 is intended (profile-shifted pinions)
    transaxle_mesh_efficiency: float = 1.0  # gear train ring → wheels: loss (1 − η)·|machine torque at the ring|
    transaxle_spin_loss_nm_per_rad_s: float = 0.0  # drag torque at the ring per rad/s of ring speed

    @property
    def i(self) -> float:
        """i = z4 / z3, eq. (3)."""
        return self.ring_teeth / self.sun_teeth

    @property
    def i24(self) -> float:
        """i24 = z4 / z2, eq. (5)."""
        return self.ring_teeth / self.planet_teeth


@dataclass(frozen=True)
class Engine:
    """Spark-ignition engine on the carrier: a fuel map, g/s over speed × brake torque (:mod:`.maps`),
    and the friction torque T_f(ω) = c0 + c1·|ω| + c2·ω² it drags with when not fuelled."""

    inertia_kgm2: float
    max_torque_speed_rad_s: tuple[float, ...]
    max_torque_nm_table: tuple[float, ...]
    firing_speed_rad_s: float  # fuel is injected only from this speed up (cranked by MG1)
    min_running_speed_rad_s: float  # a fuelled engine below this speed stalls (fuel cut)
    max_speed_rad_s: float  # fuel cut above this speed
    fuel_map_speed_rad_s: tuple[float, ...]
    fuel_map_torque_nm: tuple[float, ...]
    fuel_map_g_per_s: tuple[tuple[float, ...], ...]  # [speed][torque]
    friction_nm: float  # c0
    friction_nm_per_rad_s: float  # c1
    friction_nm_per_rad_s2: float  # c2
    fuel_lhv_j_per_kg: float
    fuel_density_kg_per_l: float
    hold_capacity_nm: float  # static friction torque that holds a stopped engine (carrier lock)
    one_way_clutch: bool  # forbids ω1 < 0 (reaction unbounded in the positive direction)

    @cached_property
    def fuel_map_packed(self) -> np.ndarray:
        """The fuel map packed for :func:`kernel.map2` (layout in :mod:`.maps`)."""
        return maps.pack(self.fuel_map_speed_rad_s, self.fuel_map_torque_nm, self.fuel_map_g_per_s)

    @cached_property
    def _fuel_map(self):
        return maps.as_kernel_array(self.fuel_map_packed)

    def max_torque_nm(self, omega_rad_s: float) -> float:
        """Full-load brake torque, N·m, at engine speed ω (0 outside the running range)."""
        if omega_rad_s < self.min_running_speed_rad_s or omega_rad_s > self.max_speed_rad_s:
            return 0.0
        return interp(omega_rad_s, self.max_torque_speed_rad_s, self.max_torque_nm_table)

    def friction_torque_nm(self, omega_rad_s):
        """Magnitude of the friction (motoring drag) torque T_f(ω), N·m, ≥ 0 (a float or an array)."""
        w = abs(omega_rad_s)
        return self.friction_nm + w * (self.friction_nm_per_rad_s + w * self.friction_nm_per_rad_s2)

    def fuel_rate_g_per_s(self, omega_rad_s, torque_nm):
        """Fuel mass rate, g/s, of a fuelled engine at (ω, T) from the map (floats or arrays)."""
        return _on_map(kernel.map2, kernel.map2_many, self._fuel_map, omega_rad_s, torque_nm)

    def fuel_power_w(self, omega_rad_s, torque_nm):
        """Fuel chemical power, W, of a fuelled engine delivering torque_nm at ω (floats or arrays)."""
        return self.fuel_rate_g_per_s(omega_rad_s, torque_nm) * (self.fuel_lhv_j_per_kg / 1000.0)

    def bsfc_g_per_kwh(self, omega_rad_s, torque_nm):
        """Brake-specific fuel consumption, g/kWh, at (ω, T > 0) (floats or arrays)."""
        return 3.6e6 * self.fuel_rate_g_per_s(omega_rad_s, torque_nm) / (np.asarray(omega_rad_s) * np.asarray(torque_nm))

    def efficiency(self, omega_rad_s, torque_nm):
        """Brake efficiency ω·T / fuel power (floats or arrays)."""
        return np.asarray(omega_rad_s) * np.asarray(torque_nm) / self.fuel_power_w(omega_rad_s, torque_nm)

    def best_efficiency_torque_nm(self, omega_rad_s: float) -> float:
        """Torque of best efficiency at speed ω, N·m, on the map up to full load (a 1 N·m scan)."""
        t_max = self.max_torque_nm(omega_rad_s)
        if t_max <= 0.0:
            return 0.0
        torques = np.linspace(min(1.0, t_max), t_max, max(2, int(t_max) + 1))
        return float(torques[int(np.argmax(self.efficiency(np.full_like(torques, omega_rad_s), torques)))])


def _scalars(a, b) -> bool:
    """Both arguments scalars (0-d): Python floats answered without numpy (``np.ndim`` converts its
    argument to an array, which costs more than a map lookup)."""
    return (type(a) is float and type(b) is float) or (np.ndim(a) == 0 and np.ndim(b) == 0)


def _on_map(one, many, M, a, b):
    """A kernel map function at (a, b): ``one(M, 0, a, b)`` for scalars, else ``many(M, 0, xs, ys, out)``
    on ``a`` and ``b`` broadcast together, the result in their broadcast shape."""
    if _scalars(a, b):
        return one(M, 0, float(a), float(b))
    x, y = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    out = np.empty(x.size)
    xs, ys = np.ascontiguousarray(x).reshape(-1), np.ascontiguousarray(y).reshape(-1)
    if kernel.jit_enabled():
        many(M, 0, xs, ys, out)
    else:  # lists index faster in CPython
        many(M, 0, xs.tolist(), ys.tolist(), out)
    return out.reshape(x.shape)


@dataclass(frozen=True)
class ElectricMachine:
    """Permanent-magnet motor/generator with its inverter: the torque envelope |T| ≤ min(max_torque,
    P(|ω|)/|ω|) with no motoring torque beyond max_speed, and the losses of an efficiency map
    η(|ω|, |T|): motoring |Tω|(1/η − 1), generating |Tω|(1 − η), P_e = T·ω + loss (docs/model.md)."""

    inertia_kgm2: float
    max_torque_nm: float
    max_power_w: float
    max_speed_rad_s: float
    efficiency_map_speed_rad_s: tuple[float, ...]  # |ω| > 0, increasing
    efficiency_map_torque_nm: tuple[float, ...]  # |T| > 0, increasing
    efficiency_map: tuple[tuple[float, ...], ...]  # [speed][torque], machine + inverter
    max_power_curve_speed_rad_s: tuple[float, ...] = ()  # |ω|, increasing; empty: max_power_w at every speed
    max_power_curve_w: tuple[float, ...] = ()  # largest shaft power at those speeds, W

    @cached_property
    def loss_map_packed(self) -> np.ndarray:
        """The loss map (W over ω ≥ 0 × signed torque) packed for :func:`kernel.map2`."""
        w = np.asarray(self.efficiency_map_speed_rad_s, dtype=float)
        t = np.asarray(self.efficiency_map_torque_nm, dtype=float)
        eta = np.asarray(self.efficiency_map, dtype=float)
        p = w[:, None] * t[None, :]
        motoring = p * (1.0 / eta - 1.0)
        generating = p * (1.0 - eta)
        loss = np.hstack([generating[:, ::-1], np.zeros((w.size, 1)), motoring])
        torques = np.concatenate([-t[::-1], [0.0], t])
        speeds = w
        if w[0] > 0.0:
            speeds = np.concatenate([[0.0], w])
            loss = np.vstack([loss[0], loss])
        return maps.pack(speeds, torques, loss)

    @cached_property
    def _loss_map(self):
        return maps.as_kernel_array(self.loss_map_packed)

    def max_power_at_w(self, omega_rad_s: float) -> float:
        """Largest shaft power, W, at speed ω: the maximum-power curve at |ω| (the arithmetic of
        kernel.machine_max_power_w), or max_power_w for a machine without one."""
        if not self.max_power_curve_w:
            return self.max_power_w
        return interp(abs(omega_rad_s), self.max_power_curve_speed_rad_s, self.max_power_curve_w)

    def torque_limits_nm(self, omega_rad_s):
        """(min, max) shaft torque, N·m, available at speed ω (floats, or arrays of limits)."""
        if np.ndim(omega_rad_s) != 0:
            w = np.asarray(omega_rad_s, dtype=float)
            p_max = self.max_power_w
            if self.max_power_curve_w:
                p_max = np.array([self.max_power_at_w(x) for x in w.ravel().tolist()]).reshape(w.shape)
            t_max = np.minimum(self.max_torque_nm, p_max / np.maximum(np.abs(w), 1e-300))
            hi = np.where(w >= self.max_speed_rad_s, np.minimum(t_max, 0.0), t_max)
            lo = np.where(w <= -self.max_speed_rad_s, np.maximum(-t_max, 0.0), -t_max)
            return lo, hi
        w = abs(omega_rad_s)
        p_max = self.max_power_at_w(w)
        t_max = self.max_torque_nm
        if w * t_max > p_max:
            t_max = p_max / w
        lo, hi = -t_max, t_max
        if omega_rad_s >= self.max_speed_rad_s:
            hi = min(hi, 0.0)
        elif omega_rad_s <= -self.max_speed_rad_s:
            lo = max(lo, 0.0)
        return lo, hi

    def loss_w(self, omega_rad_s, torque_nm):
        """Machine + inverter losses, W, ≥ 0 (floats or arrays)."""
        return _on_map(kernel.loss_map_w, kernel.loss_map_many, self._loss_map, omega_rad_s, torque_nm)

    def electric_power_w(self, omega_rad_s, torque_nm):
        """Electrical power drawn from the DC bus, W (negative when generating; floats or arrays)."""
        if _scalars(omega_rad_s, torque_nm):
            return torque_nm * omega_rad_s + self.loss_w(omega_rad_s, torque_nm)
        return np.asarray(torque_nm) * np.asarray(omega_rad_s) + self.loss_w(omega_rad_s, torque_nm)


@dataclass(frozen=True)
class Battery:
    """High-voltage battery: OCV(SOC) table, internal resistance (charge/discharge), limits."""

    capacity_ah: float
    ocv_soc: tuple[float, ...]
    ocv_v_table: tuple[float, ...]
    resistance_discharge_ohm: float
    resistance_charge_ohm: float
    max_discharge_power_w: float  # at the terminals
    max_charge_power_w: float  # at the terminals, positive number
    soc_min: float
    soc_max: float
    aux_load_w: float  # auxiliary (12 V DC/DC, accessories) load on the bus

    @property
    def capacity_c(self) -> float:
        """Capacity in coulombs."""
        return self.capacity_ah * 3600.0

    def ocv_v(self, soc):
        """Open-circuit voltage, V, at state of charge soc (0–1) (a float or an array)."""
        return interp(soc, self.ocv_soc, self.ocv_v_table)

    def current_a(self, soc, terminal_power_w):
        """Current, A (positive = discharge), that delivers terminal_power_w: P = V_oc·I − R·I².

        Beyond the maximum deliverable power V_oc²/(4R) the current at that maximum is returned.
        Floats, or arrays (the same arithmetic element by element).
        """
        v = self.ocv_v(soc)
        if not (type(v) is float and type(terminal_power_w) is float) and not _scalars(v, terminal_power_w):
            power = np.asarray(terminal_power_w, dtype=float)
            disc = np.maximum(v * v - 4.0 * self.resistance_ohm(power) * power, 0.0)
            return 2.0 * power / (v + np.sqrt(disc))
        r = self.resistance_discharge_ohm if terminal_power_w > 0.0 else self.resistance_charge_ohm
        disc = v * v - 4.0 * r * terminal_power_w
        if disc < 0.0:
            disc = 0.0
        return 2.0 * terminal_power_w / (v + math.sqrt(disc))

    def resistance_ohm(self, current_a):
        """Internal resistance, Ω, for the direction of the current (a float or an array)."""
        if type(current_a) is not float and np.ndim(current_a) != 0:
            return np.where(np.asarray(current_a) > 0.0, self.resistance_discharge_ohm, self.resistance_charge_ohm)
        return self.resistance_discharge_ohm if current_a > 0.0 else self.resistance_charge_ohm


@dataclass(frozen=True)
class Vehicle:
    """The car body and its road loads (paper eq. 21, corrected: errata 1 and 4)."""

    mass_kg: float
    wheel_radius_m: float  # rolling radius r_r
    rolling_coefficient: float  # f
    drag_coefficient: float  # c_x
    frontal_area_m2: float  # A
    air_density_kg_m3: float  # ρ
    grade_rad: float  # α, positive uphill
    front_wheel_inertia_kgm2: float  # J_RF, one wheel with its brake and half-shaft
    rear_wheel_inertia_kgm2: float  # J_RS, one wheel
    max_brake_torque_nm: float  # all friction brakes together, at the wheels
    max_speed_mps: float = math.inf  # published (electronically limited) top speed; the shipped controller governs at it
    acceleration_mass_kg: float = math.nan  # curb + driver: the mass of the acceleration runs (mass_kg: fuel economy)

    def rolling_force_n(self) -> float:
        """Magnitude of the rolling resistance while moving, N: f·m·g·cos α."""
        return self.rolling_coefficient * self.mass_kg * GRAVITY_MPS2 * math.cos(self.grade_rad)

    def grade_force_n(self) -> float:
        """Grade force, N, resisting forward motion: m·g·sin α."""
        return self.mass_kg * GRAVITY_MPS2 * math.sin(self.grade_rad)

    def aero_force_n(self, speed_mps: float) -> float:
        """Aerodynamic drag resisting forward motion, N: ½·ρ·c_x·A·v·|v| (erratum 1: no factor 3)."""
        return 0.5 * self.air_density_kg_m3 * self.drag_coefficient * self.frontal_area_m2 * speed_mps * abs(speed_mps)

    def road_load_n(self, speed_mps: float) -> float:
        """Steady road load resisting forward motion at speed v, N (rolling opposing motion, zero at rest)."""
        roll = math.copysign(self.rolling_force_n(), speed_mps) if speed_mps != 0.0 else 0.0
        return roll + self.aero_force_n(speed_mps) + self.grade_force_n()

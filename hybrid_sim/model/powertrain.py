"""The power-split powertrain and the car: Lagrange dynamics with locks, eq. (28)–(33) with the
errata applied, RK4 with an energy ledger (docs/model.md). The step is :mod:`.kernel`; this class
packs the parameters, checks commands and builds the :class:`State`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from . import kernel
from .errors import CommandError, ModelError
from .params import Params

# names of the clamp bits of kernel.advance, in the sorted order State.clamped lists them
CLAMP_NAMES = (
    ("battery_power", kernel.CLAMP_BATTERY),
    ("brake_nm", kernel.CLAMP_BRAKE),
    ("engine_nm", kernel.CLAMP_ENGINE),
    ("mg1_nm", kernel.CLAMP_MG1),
    ("mg2_nm", kernel.CLAMP_MG2),
)

LEDGER_KEYS: tuple[str, ...] = (
    "fuel_chemical_j", "engine_shaft_j", "engine_loss_j", "mg1_shaft_j", "mg1_electric_j", "mg1_loss_j", "mg2_shaft_j",
    "mg2_electric_j", "mg2_loss_j", "battery_chemical_j", "battery_terminal_j", "battery_loss_j", "aux_load_j",
    "rolling_j", "aero_j", "grade_j", "brake_j", "lock_friction_j", "transaxle_loss_j", "kinetic_j", "kinetic_change_j",
    "residual_j",
)


def _square(x):
    """x², by Python's float power (libm ``pow``) for each element of an array as for a float:
    ``x * x`` (numpy's square) differs from it in the last bit for ~0.1 % of speeds."""
    if type(x) is float or np.ndim(x) == 0:  # floats first: np.ndim converts its argument to an array
        return x**2
    values = np.ascontiguousarray(x, dtype=float)
    out = np.empty(values.shape)
    kernel.power_many(values.reshape(-1) if kernel.jit_enabled() else values.ravel().tolist(), 2.0, out.reshape(-1))
    return out


@dataclass(frozen=True)
class Command:
    """Torque command, held constant over a step. SI units, signed torques.

    engine_nm: engine brake torque wanted, N·m; fuel flows only when engine_nm > 0 and the engine
        turns at or above its firing speed (it cannot start itself: MG1 cranks it). engine_nm ≤ 0
        cuts the fuel and the engine drags with its friction torque.
    mg1_nm: MG1 torque at the sun shaft, N·m.
    mg2_nm: MG2 torque at its own shaft (before its reduction), N·m.
    brake_nm: friction brake torque at the wheels (all together), N·m, ≥ 0; opposes motion, holds at rest.
    mg1_lock: engage the sun-gear lock ("MG1 blocked"): friction up to the lock capacity, sticks at ω3 = 0.
    """

    engine_nm: float
    mg1_nm: float
    mg2_nm: float
    brake_nm: float = 0.0
    mg1_lock: bool = False


@dataclass(frozen=True)
class State:
    """Powertrain state after a step. Speeds rad/s, angles rad, torques N·m, SI elsewhere."""

    t_s: float  # = steps · dt (no accumulated round-off)
    steps: int  # steps integrated since reset
    omega_engine: float  # ω1, carrier
    omega_planet: float  # ω2, eq. (6)
    omega_mg1: float  # ω3, sun, eq. (4)
    omega_mg2: float  # MG2 shaft = k·ω4
    omega_ring: float  # ω4
    omega_wheel: float  # ω4 / i_t
    theta_engine: float
    theta_planet: float
    theta_mg1: float
    theta_mg2: float
    theta_wheel: float
    engine_nm: float  # applied on the carrier (fuelled torque, or friction drag when not fuelled)
    mg1_nm: float  # applied at the sun
    mg2_nm: float  # applied at the MG2 shaft
    brake_nm: float  # friction brake torque applied at the wheels (magnitude, ≥ 0)
    speed_mps: float  # signed, forward positive
    distance_m: float  # path length travelled (odometer), m
    soc: float
    fuel_g: float
    fuel_rate_g_per_s: float
    battery_voltage_v: float  # terminal
    battery_current_a: float  # positive = discharge
    battery_ocv_v: float
    mg1_electric_w: float  # drawn from the DC bus (negative = generating)
    mg2_electric_w: float
    engine_fuelled: bool
    engine_held: bool  # carrier stuck at ω1 = 0
    mg1_locked: bool  # sun stuck at ω3 = 0 by the commanded lock
    wheel_held: bool  # car held at rest
    engine_hold_reaction_nm: float  # reaction torque on the carrier of the engine hold
    mg1_lock_reaction_nm: float  # reaction torque on the sun of the sun lock
    brake_reaction_nm: float  # holding torque at the wheels (brakes + rolling static friction)
    clamped: tuple[str, ...]  # command fields clamped this step
    # above the member's maximum speed at the end of some step of the last advance (docs/model.md)
    engine_overspeed: bool
    mg1_overspeed: bool
    mg2_overspeed: bool
    # the largest |ω|/ω_max of each member over the steps of the last advance (> 1 = overspeed)
    engine_speed_ratio_peak: float
    mg1_speed_ratio_peak: float
    mg2_speed_ratio_peak: float
    ledger: Mapping[str, float] = field(repr=False)


def ledger_residual_rel(ledger: Mapping[str, float]) -> float:
    """Relative closure error of a ledger: |sources − sinks − ΔT| / (sum of |terms| of the balance)."""
    terms = ("engine_shaft_j", "mg1_shaft_j", "mg2_shaft_j", "rolling_j", "aero_j", "grade_j", "brake_j",
             "lock_friction_j", "transaxle_loss_j", "kinetic_change_j")
    scale = sum(abs(ledger[k]) for k in terms)
    return abs(ledger["residual_j"]) / scale if scale > 0.0 else 0.0


class Powertrain:
    """Fixed-step integrator of the power-split powertrain and car (see module docstring)."""

    def __init__(self, params: Params, dt_s: float = 1e-3, warm_up: bool = True) -> None:
        if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and 0.0 < dt_s <= 0.1):
            raise ModelError(f"dt_s = {dt_s!r} must be a finite step within (0, 0.1] s")
        self.params = params
        self.dt_s = float(dt_s)
        g, v = params.gear, params.vehicle
        self._i = g.i
        self._i24 = g.i24
        self._k = g.mg2_ratio
        self._it = g.final_ratio
        self._r = v.wheel_radius_m
        m = params.mass
        self._mass = np.array([[m.a, -m.b], [-m.b, m.c]])
        self._a, self._b, self._c = m.a, m.b, m.c
        self._g = (
            np.array([1.0, 0.0]),
            np.array([1.0 + self._i, -self._i]),
            np.array([0.0, 1.0]),
        )
        jit = self._jit = kernel.jit_enabled()
        # numpy arrays for the compiled kernel, Python lists (faster to index) for the interpreted one
        def pack(values, dtype=float):
            array = np.asarray(values, dtype=dtype)
            return array if jit else array.tolist()

        self._P = pack(self._pack_params())
        self._S = pack(self._pack_solvers())
        e, bat = params.engine, params.battery
        self._tables = (pack(e.max_torque_speed_rad_s), pack(e.max_torque_nm_table),
                        pack(bat.ocv_soc), pack(bat.ocv_v_table))
        self._Y = pack(np.zeros((4, kernel.N_Y)))
        self._dirs = pack([0, 0, 0], np.int64)  # slip direction of each friction element while its speed is 0
        self._flags = pack([0], np.int64)  # engine fuelled in the last step
        self._wk = pack(np.zeros(4 * kernel.N_R))
        self._cbuf = pack(np.zeros(kernel.N_C))
        self._out = pack(np.zeros(kernel.N_OUT))
        self.reset()
        if jit and warm_up:
            self._warm_up()

    def _warm_up(self) -> None:
        """Load the compiled kernel now (from numba's cache, or compile it) with one step on copies
        of the buffers: a realtime loop must not stall ~0.5 s at its first period (``warm_up``
        False: at the first step instead, e.g. a headless run, whose compiled loop does not call it)."""
        eng_w, eng_t, ocv_s, ocv_v = self._tables
        kernel.advance_from_python(self._P, self._S, eng_w, eng_t, ocv_s, ocv_v, 0.0, 0.0, 0.0, 0.0, False, 1,
                                   self._Y.copy(), self._dirs.copy(), self._flags.copy(), self._wk.copy(), self._cbuf.copy(),
                                   self._out.copy())

    # ------------------------------------------------------------------ set-up
    def _pack_params(self) -> list[float]:
        """The constants of the car in the kernel's layout (kernel.P_*), SI units."""
        p = self.params
        e, m1, m2, bat, veh = p.engine, p.mg1, p.mg2, p.battery, p.vehicle
        values = [0.0] * kernel.N_P
        values[kernel.P_I] = self._i
        values[kernel.P_ONE_I] = 1.0 + self._i
        values[kernel.P_K] = self._k
        values[kernel.P_IT] = self._it
        values[kernel.P_R] = self._r
        values[kernel.P_R_IT] = self._r / self._it
        values[kernel.P_DT] = self.dt_s
        kernel.pack_engine(values, kernel.P_E, e)
        values[kernel.P_E_LHV_G] = e.fuel_lhv_j_per_kg / 1000.0
        values[kernel.P_E_INV_LHV_G] = 1000.0 / e.fuel_lhv_j_per_kg
        values[kernel.P_E_HOLD_LO] = -e.hold_capacity_nm
        values[kernel.P_E_HOLD_HI] = math.inf if e.one_way_clutch else e.hold_capacity_nm
        kernel.pack_machine(values, kernel.P_M1, m1)
        kernel.pack_machine(values, kernel.P_M2, m2)
        kernel.pack_battery(values, kernel.P_B, bat)
        values[kernel.P_B_INV_CAP] = 1.0 / bat.capacity_c
        values[kernel.P_B_R_DIS] = bat.resistance_discharge_ohm
        values[kernel.P_B_R_CHG] = bat.resistance_charge_ohm
        kernel.pack_vehicle(values, kernel.P_V, veh)
        values[kernel.P_SUN_CAP] = p.locks.mg1_lock_capacity_nm
        values[kernel.P_TX_MESH_LOSS] = 1.0 - p.gear.transaxle_mesh_efficiency
        values[kernel.P_TX_SPIN] = p.gear.transaxle_spin_loss_nm_per_rad_s
        for k, g in enumerate(self._g):
            minv_g = np.linalg.solve(self._mass, g)
            base = kernel.P_SNAP + 3 * k
            values[base], values[base + 1], values[base + 2] = float(minv_g[0]), float(minv_g[1]), float(g @ minv_g)
        # the packed maps after the constants; their offsets in the constants
        for slot, packed in ((kernel.P_MAP_FUEL, e.fuel_map_packed), (kernel.P_M1 + kernel.M_MAP, m1.loss_map_packed),
                             (kernel.P_M2 + kernel.M_MAP, m2.loss_map_packed)):
            values[slot] = float(len(values))
            values.extend(packed.tolist())
        kernel.pack_power_curve(values, kernel.P_M1, m1)
        kernel.pack_power_curve(values, kernel.P_M2, m2)
        return values

    def _pack_solvers(self) -> list[float]:
        """For each set of stuck elements (bit mask): q̈ = P·Q and λ = L·Q (Gauss' principle)."""
        minv = np.linalg.inv(self._mass)
        values = [0.0] * (8 * 10)
        for s in ((), (0,), (1,), (2,), (0, 1), (0, 2), (1, 2)):
            base = 10 * sum(1 << k for k in s)
            if not s:
                p, lmat = minv, np.zeros((0, 2))
            else:
                gm = np.array([self._g[k] for k in s])
                w = gm @ minv @ gm.T
                lmat = -np.linalg.solve(w, gm @ minv)
                p = minv + minv @ gm.T @ lmat
            values[base:base + 4] = [float(p[0, 0]), float(p[0, 1]), float(p[1, 0]), float(p[1, 1])]
            for k, row in zip(s, lmat):
                values[base + 4 + 2 * k], values[base + 5 + 2 * k] = float(row[0]), float(row[1])
        return values

    def reset(self, speed_mps: float = 0.0, soc: float = 0.6, omega_engine: float = 0.0) -> State:
        """Initial conditions: car at speed_mps, engine at omega_engine (stopped by default), MG1 free."""
        for name, value in (("speed_mps", speed_mps), ("soc", soc), ("omega_engine", omega_engine)):
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ModelError(f"reset: {name} = {value!r} must be a finite number")
        if not 0.0 <= soc <= 1.0:
            raise ModelError(f"reset: soc = {soc!r} must be within [0, 1]")
        self._steps = 0
        w1, w4 = float(omega_engine), float(speed_mps) / self._r * self._it
        y = self._Y[0]
        y[:] = [0.0, 0.0, w1, w4, float(soc)] + [0.0] * kernel.N_ACC
        self._dirs[:] = [0, 0, 0]
        self._flags[0] = 0
        self._ke0 = self.kinetic_energy_j(w1, w4)
        out = self._out
        mask = kernel.settle(self._P, self._S, y, self._dirs, 0.0, 0.0, 0.0, 0.0, False, False, out)
        o = kernel.OUT_SPEED_RATIO
        out[o] = out[o + 1] = out[o + 2] = 0.0
        bits = kernel.overspeed(self._P, y, out)
        return self._make_state((0.0, 0.0, 0.0, 0.0), mask << 8 | bits, out[4:7], out[o:o + 3])

    def kinetic_energy_j(self, omega_carrier, omega_ring):
        """T = ½(A ω1² − 2B ω1ω4 + C ω4²), J, eq. (31) (floats or arrays)."""
        carrier2, ring2 = _square(omega_carrier), _square(omega_ring)
        return 0.5 * (self._a * carrier2 - 2.0 * self._b * omega_carrier * omega_ring + self._c * ring2)

    # ------------------------------------------------------------------ stepping
    def step(self, command: Command) -> State:
        """Integrate one step of dt with the command held; returns the new state."""
        return self.advance(command, 1)

    def advance(self, command: Command, steps: int) -> State:
        """Integrate ``steps`` steps of dt with the command held; returns the state after the last one.

        A command that cannot be applied raises :class:`CommandError` before anything changes.
        """
        self._check_command(command)
        if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
            raise ModelError(f"steps = {steps!r} must be a positive integer")
        eng_w, eng_t, ocv_s, ocv_v = self._tables
        bits = kernel.advance_from_python(self._P, self._S, eng_w, eng_t, ocv_s, ocv_v,
                                          float(command.engine_nm), float(command.mg1_nm), float(command.mg2_nm),
                                          float(command.brake_nm), bool(command.mg1_lock), steps,
                                          self._Y, self._dirs, self._flags, self._wk, self._cbuf, self._out)
        return self.adopt(steps, bits)

    def kernel_arrays(self) -> tuple:
        """The kernel's packed parameters and working arrays in ``kernel.advance``'s argument order, for a
        compiled loop that advances this plant in place (``hybrid_sim.sim.compiled``; then :meth:`adopt`)."""
        return (self._P, self._S, *self._tables, self._Y, self._dirs, self._flags, self._wk, self._cbuf, self._out)

    def adopt(self, steps: int, bits: int) -> State:
        """The state after ``steps`` steps that ``kernel.advance`` integrated on this object's buffers
        (here, or in the compiled closed loop of ``hybrid_sim.sim.compiled``), ``bits`` the answer to
        the command held in the last of them."""
        self._steps += steps
        out, o = self._out, kernel.OUT_SPEED_RATIO
        return self._make_state((out[0], out[1], out[2], out[3]), bits, (out[4], out[5], out[6]),
                                (out[o], out[o + 1], out[o + 2]))

    def recorded_state(self, snapshot, steps: int) -> State:
        """The State that :meth:`adopt` built after ``steps`` steps, from a copy of the kernel's
        buffers then (``snapshot``: Y[0], out[0:7], out[OUT_SPEED_RATIO:+3], flags[0], dirs[0] and
        the bits of the advance, the layout of ``hybrid_sim.sim.compiled.SN_*``): the recorded
        periods of the compiled closed loop, for a bag. This object is not changed."""
        values = snapshot.tolist()
        n = kernel.N_Y
        return self._make_state(values[n:n + 4], int(values[n + 12]), values[n + 4:n + 7], values[n + 7:n + 10],
                                buffers=(values[:n], values[n + 10] != 0.0, int(values[n + 11]), steps))

    @staticmethod
    def _check_command(c: Command) -> None:
        if not isinstance(c, Command):
            raise CommandError(f"expected a Command, got {type(c).__name__}")
        for name in ("engine_nm", "mg1_nm", "mg2_nm", "brake_nm"):
            value = getattr(c, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise CommandError(f"command {name} = {value!r} must be a finite number (N·m)")
        if not isinstance(c.mg1_lock, (bool, np.bool_)):
            raise CommandError(f"command mg1_lock = {c.mg1_lock!r} must be a bool")

    # ------------------------------------------------------------------ output
    def recorded_fields(self, snapshots, steps) -> dict:
        """The fields of the States that :meth:`recorded_state` builds, for many recorded periods at
        once: ``snapshots`` ``(n, SN)`` in the layout of :meth:`recorded_state`, ``steps`` ``(n,)``.
        A dict of arrays named as the State's fields (every field but ``clamped``; ``ledger`` a dict
        of arrays), computed by the same functions as the State, element by element the same floats."""
        p = self.params
        n = kernel.N_Y
        snaps = np.asarray(snapshots, dtype=float)
        columns = np.ascontiguousarray(snaps.T)  # a row per snapshot entry: the arithmetic below on contiguous rows
        values = columns[:n]
        w1 = values[2]
        applied = columns[n:n + 4]
        reactions = columns[n + 4:n + 7]
        ratios = columns[n + 7:n + 10]
        fuelled = columns[n + 10] != 0.0
        bits = columns[n + 12].astype(np.int64)
        stuck_mask, overspeed_bits = bits >> 8, bits & 0xFF
        engine_nm = applied[0].copy()
        engine_nm[~fuelled & (stuck_mask & 1 != 0)] = 0.0
        dragging = np.flatnonzero(~fuelled & (stuck_mask & 1 == 0))  # the friction drag of the unfuelled engine
        if dragging.size:
            speeds = w1[dragging]
            signs = np.empty(dragging.size, dtype=np.int64)
            kernel.direction_many(speeds, columns[n + 11, dragging].astype(np.int64), signs)
            engine_nm[dragging] = -signs * p.engine.friction_torque_nm(speeds)
        fuel_rate = np.zeros(len(w1))
        running = np.flatnonzero(fuelled)  # the map where the engine is fuelled, 0 elsewhere
        fuel_rate[running] = p.engine.fuel_rate_g_per_s(w1[running], engine_nm[running])
        return self._derived({}, values, (engine_nm, applied[1], applied[2], applied[3]), fuel_rate, fuelled,
                             stuck_mask, reactions, ratios, overspeed_bits, np.asarray(steps))

    def _derived(self, fields: dict, values, applied, fuel_rate, fuelled, stuck_mask, reactions, ratios, overspeed_bits,
                 steps) -> dict:
        """The State's fields (all but ``clamped``) from Y[0] (``values``: θ1, θ4, ω1, ω4, SOC, the
        accumulators), the applied torques (engine, MG1, MG2, brake N·m) and the step's status:
        kinematics (eq. 4–6), electric powers, battery current and voltage, fuel and the energy ledger.
        Floats or arrays alike: one arithmetic for the State of a period (:meth:`_make_state`) and for
        many (:meth:`recorded_fields`). Written into ``fields`` (returned)."""
        p = self.params
        engine_nm, mg1_nm, mg2_nm, brake_nm = applied
        i, i24, k, it, r = self._i, self._i24, self._k, self._it, self._r
        th1, th4, w1, w4, soc = values[:5]
        (fuel_chemical, engine_shaft, mg1_shaft, mg1_electric, mg2_shaft, mg2_electric, battery_chemical,
         battery_loss, aux_load, rolling, aero, grade, brake, lock_friction, distance, fuel_g, transaxle_loss) = values[5:]
        w3 = (1.0 + i) * w1 - i * w4
        pe1 = p.mg1.electric_power_w(w3, mg1_nm)
        pe2 = p.mg2.electric_power_w(k * w4, mg2_nm)
        bat = p.battery
        current = bat.current_a(soc, pe1 + pe2 + bat.aux_load_w)
        ocv = bat.ocv_v(soc)
        volts = ocv - bat.resistance_ohm(current) * current
        ke = self.kinetic_energy_j(w1, w4)
        engine_loss = fuel_chemical - engine_shaft
        mg1_loss = mg1_electric - mg1_shaft
        mg2_loss = mg2_electric - mg2_shaft
        kinetic_change = ke - self._ke0
        sources = fuel_chemical + battery_chemical
        sinks = (engine_loss + mg1_loss + mg2_loss + battery_loss + aux_load + rolling + aero + grade + brake
                 + lock_friction + transaxle_loss)
        ledger = {  # in the order of LEDGER_KEYS
            "fuel_chemical_j": fuel_chemical,
            "engine_shaft_j": engine_shaft,
            "engine_loss_j": engine_loss,
            "mg1_shaft_j": mg1_shaft,
            "mg1_electric_j": mg1_electric,
            "mg1_loss_j": mg1_loss,
            "mg2_shaft_j": mg2_shaft,
            "mg2_electric_j": mg2_electric,
            "mg2_loss_j": mg2_loss,
            "battery_chemical_j": battery_chemical,
            "battery_terminal_j": mg1_electric + mg2_electric + aux_load,
            "battery_loss_j": battery_loss,
            "aux_load_j": aux_load,
            "rolling_j": rolling,
            "aero_j": aero,
            "grade_j": grade,
            "brake_j": brake,
            "lock_friction_j": lock_friction,
            "transaxle_loss_j": transaxle_loss,
            "kinetic_j": ke,
            "kinetic_change_j": kinetic_change,
            "residual_j": sources - sinks - kinetic_change,
        }
        fields.update(
            omega_engine=w1,
            omega_planet=w1 * (1.0 - i24) + i24 * w4,
            omega_mg1=w3,
            omega_mg2=k * w4,
            omega_ring=w4,
            omega_wheel=w4 / it,
            theta_engine=th1,
            theta_planet=th1 * (1.0 - i24) + i24 * th4,
            theta_mg1=(1.0 + i) * th1 - i * th4,
            theta_mg2=k * th4,
            theta_wheel=th4 / it,
            engine_nm=engine_nm,
            mg1_nm=mg1_nm,
            mg2_nm=mg2_nm,
            speed_mps=w4 / it * r,
            distance_m=distance,
            soc=soc,
            fuel_g=fuel_g,
            fuel_rate_g_per_s=fuel_rate,
            battery_voltage_v=volts,
            battery_current_a=current,
            battery_ocv_v=ocv,
            mg1_electric_w=pe1,
            mg2_electric_w=pe2,
            ledger=ledger,
            t_s=steps * self.dt_s,
            steps=steps,
            brake_nm=brake_nm,
            engine_fuelled=fuelled,
            engine_held=stuck_mask & 1 != 0,
            mg1_locked=stuck_mask & 2 != 0,
            wheel_held=stuck_mask & 4 != 0,
            engine_hold_reaction_nm=reactions[0],
            mg1_lock_reaction_nm=reactions[1],
            brake_reaction_nm=reactions[2],
            engine_overspeed=overspeed_bits & kernel.OVERSPEED_ENGINE != 0,
            mg1_overspeed=overspeed_bits & kernel.OVERSPEED_MG1 != 0,
            mg2_overspeed=overspeed_bits & kernel.OVERSPEED_MG2 != 0,
            engine_speed_ratio_peak=ratios[0],
            mg1_speed_ratio_peak=ratios[1],
            mg2_speed_ratio_peak=ratios[2],
        )
        return fields

    def _make_state(self, applied, bits, reactions, ratios, buffers=None) -> State:
        """The State after a step: the applied torques, ``bits`` (as ``kernel.advance`` answers), reactions
        and peak speed ratios, with the state in the kernel's buffers, or in ``buffers`` = (Y[0] values,
        fuelled, dirs[0], steps) recorded then. Built once per ``advance`` call, so written for speed:
        the frozen dataclass filled through its ``__dict__`` (it has no ``__post_init__``)."""
        p = self.params
        if buffers is None:
            fuelled, direction, steps = bool(self._flags[0]), int(self._dirs[0]), self._steps
            values = self._Y[0].tolist() if self._jit else list(self._Y[0])
        else:
            values, fuelled, direction, steps = buffers
        stuck_mask = bits >> 8
        w1 = values[2]
        engine_nm, mg1_nm, mg2_nm, brake_nm = (float(v) for v in applied)
        if not fuelled:  # the friction drag of the unfuelled engine (0 while it is held)
            engine_nm = 0.0 if stuck_mask & 1 else float(-kernel.direction(w1, direction) * p.engine.friction_torque_nm(w1))
        fuel_rate = p.engine.fuel_rate_g_per_s(w1, engine_nm) if fuelled else 0.0
        state = object.__new__(State)
        self._derived(state.__dict__, values, (engine_nm, mg1_nm, mg2_nm, brake_nm), fuel_rate, fuelled, stuck_mask,
                      tuple(map(float, reactions)), tuple(map(float, ratios)), bits & 0xFF, steps)
        state.__dict__["clamped"] = tuple(name for name, bit in CLAMP_NAMES if bits & bit)
        return state

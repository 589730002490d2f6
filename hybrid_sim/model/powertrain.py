"""The power-split powertrain and the car: Lagrange dynamics with locks, and an energy ledger.

Generalized coordinates θ1 (carrier = engine) and θ4 (ring); eq. (30)–(33) with the errata applied:

    [[A, −B], [−B, C]] · [θ̈1, θ̈4] = [Q1, Q4] + Gᵀλ                                  (32)
    Q1 = M1 + (1 + i)·M3                                                              (28)
    Q4 = k·M_mg2 − i·M3 − (r_r/i_t)·(F_aero + F_grade) + τ_wheel                      (28)

with signed torques (erratum 3), F_aero = ½ρc_xA·v|v| (erratum 1), one total ratio i_t (erratum 2)
and MG2 acting through its reduction k. Three friction elements can stick (erratum 7): the stopped
engine (ω1 = 0, static friction ``hold_capacity_nm``, optionally a one-way clutch), the commanded
sun lock (ω3 = 0, "MG1 blocked") and the wheels (ω4 = 0: friction brakes plus rolling resistance,
which opposes motion and is zero at rest unless something pushes, erratum 4). A stuck element is a
constraint with reaction λ (computed and exposed); a slipping one applies Coulomb friction. Sticking
is an event located inside the step where the slip speed crosses zero; release happens when the
reaction needed to hold exceeds the capacity. There are no penalty springs, so no chatter.

Integration: classical RK4 with the nominal step dt; the command is held over a step; every power
in the ledger is integrated with the same RK4 stages as the state, so the ledger closes to the
integrator's accuracy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from .errors import CommandError, ModelError
from .params import Params

ENGINE, SUN, WHEEL = 0, 1, 2
# A slip speed this small (rad/s) counts as zero: the element may stick.
ZERO_SLIP_RAD_S = 1e-9
ELEMENT_NAMES = ("engine", "sun", "wheel")

# Ledger accumulators integrated with the state (index into the accumulator vector), W -> J.
_ACC = (
    "fuel_chemical_j",
    "engine_shaft_j",
    "mg1_shaft_j",
    "mg1_electric_j",
    "mg2_shaft_j",
    "mg2_electric_j",
    "battery_chemical_j",
    "battery_loss_j",
    "aux_load_j",
    "rolling_j",
    "aero_j",
    "grade_j",
    "brake_j",
    "lock_friction_j",
    "distance_m",
    "fuel_g",
)
_N_ACC = len(_ACC)
_I_DIST = _ACC.index("distance_m")
_I_FUEL_G = _ACC.index("fuel_g")

LEDGER_KEYS: tuple[str, ...] = (
    "fuel_chemical_j",
    "engine_shaft_j",
    "engine_loss_j",
    "mg1_shaft_j",
    "mg1_electric_j",
    "mg1_loss_j",
    "mg2_shaft_j",
    "mg2_electric_j",
    "mg2_loss_j",
    "battery_chemical_j",
    "battery_terminal_j",
    "battery_loss_j",
    "aux_load_j",
    "rolling_j",
    "aero_j",
    "grade_j",
    "brake_j",
    "lock_friction_j",
    "kinetic_j",
    "kinetic_change_j",
    "residual_j",
)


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
    ledger: Mapping[str, float] = field(repr=False)

    @property
    def omega_wheel_rpm(self) -> float:
        return self.omega_wheel * 60.0 / (2.0 * math.pi)


def ledger_residual_rel(ledger: Mapping[str, float]) -> float:
    """Relative closure error of a ledger: |sources − sinks − ΔT| / (sum of |terms| of the balance)."""
    scale = sum(
        abs(ledger[k])
        for k in (
            "engine_shaft_j",
            "mg1_shaft_j",
            "mg2_shaft_j",
            "rolling_j",
            "aero_j",
            "grade_j",
            "brake_j",
            "lock_friction_j",
            "kinetic_change_j",
        )
    )
    return abs(ledger["residual_j"]) / scale if scale > 0.0 else 0.0


class Powertrain:
    """Fixed-step integrator of the power-split powertrain and car (see module docstring).

    >>> pt = Powertrain(load_params("prius_gen2"), dt_s=1e-3)
    >>> s = pt.reset(speed_mps=0.0, soc=0.6)
    >>> s = pt.step(Command(0.0, 0.0, 150.0))
    """

    MAX_EVENTS_PER_STEP = 8

    def __init__(self, params: Params, dt_s: float = 1e-3) -> None:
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
        self._solvers = self._build_solvers()
        self.reset()

    # ------------------------------------------------------------------ set-up
    def _build_solvers(self) -> dict[tuple[int, ...], tuple[tuple[float, float, float, float], tuple]]:
        """For each independent set S of stuck elements: q̈ = P·Q and λ = L·Q (Gauss' principle)."""
        minv = np.linalg.inv(self._mass)
        solvers = {}
        for s in ((), (0,), (1,), (2,), (0, 1), (0, 2), (1, 2)):
            if not s:
                p, l_rows = minv, ()
            else:
                gm = np.array([self._g[k] for k in s])
                w = gm @ minv @ gm.T
                lmat = -np.linalg.solve(w, gm @ minv)
                p = minv + minv @ gm.T @ lmat
                l_rows = tuple((float(r[0]), float(r[1])) for r in lmat)
            solvers[s] = ((float(p[0, 0]), float(p[0, 1]), float(p[1, 0]), float(p[1, 1])), l_rows)
        return solvers

    def reset(self, speed_mps: float = 0.0, soc: float = 0.6, omega_engine: float = 0.0) -> State:
        """Initial conditions: car at speed_mps, engine at omega_engine (stopped by default), MG1 free."""
        for name, value in (("speed_mps", speed_mps), ("soc", soc), ("omega_engine", omega_engine)):
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ModelError(f"reset: {name} = {value!r} must be a finite number")
        if not 0.0 <= soc <= 1.0:
            raise ModelError(f"reset: soc = {soc!r} must be within [0, 1]")
        self._steps = 0
        self._theta1 = 0.0
        self._theta4 = 0.0
        self._w1 = float(omega_engine)
        self._w4 = float(speed_mps) / self._r * self._it
        self._soc = float(soc)
        self._acc = [0.0] * _N_ACC
        self._fuelled = False
        self._dirs = [0, 0, 0]  # slip direction of each friction element while its speed is 0
        self._ke0 = self.kinetic_energy_j(self._w1, self._w4)
        idle = Command(0.0, 0.0, 0.0)
        caps = self._capacities(0.0, False)
        y = [0.0, 0.0, self._w1, self._w4, self._soc]
        stuck = self._resolve_contacts(y, 0.0, 0.0, 0.0, False, caps)
        reactions = self._reactions(y, 0.0, 0.0, 0.0, False, caps, stuck)
        self._state = self._make_state(idle, (0.0, 0.0, 0.0, 0.0), (), stuck, reactions)
        return self._state

    @property
    def state(self) -> State:
        return self._state

    def kinetic_energy_j(self, omega_carrier: float, omega_ring: float) -> float:
        """T = ½(A ω1² − 2B ω1ω4 + C ω4²), J, eq. (31)."""
        return 0.5 * (self._a * omega_carrier**2 - 2.0 * self._b * omega_carrier * omega_ring + self._c * omega_ring**2)

    # ------------------------------------------------------------------ stepping
    def step(self, command: Command) -> State:
        """Integrate one step of dt with the command held; returns the new state."""
        return self.advance(command, 1)

    def advance(self, command: Command, steps: int) -> State:
        """Integrate ``steps`` steps of dt with the command held; returns the state after the last one.

        A command that cannot be applied raises :class:`CommandError` before anything changes.
        """
        self._check_command(command)
        if not isinstance(steps, int) or steps < 1:
            raise ModelError(f"steps = {steps!r} must be a positive integer")
        clamped: set[str] = set()
        for _ in range(steps):
            applied, caps, step_clamped = self._one_step(command)
            clamped.update(step_clamped)
        engine_nm, mg1_nm, mg2_nm, _ = applied
        y = [self._theta1, self._theta4, self._w1, self._w4, self._soc]
        stuck = self._resolve_contacts(y, engine_nm, mg1_nm, mg2_nm, self._fuelled, caps)
        reactions = self._reactions(y, engine_nm, mg1_nm, mg2_nm, self._fuelled, caps, stuck)
        self._state = self._make_state(command, applied, tuple(sorted(clamped)), stuck, reactions)
        return self._state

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

    def _applied_torques(self, c: Command) -> tuple[float, float, float, float, bool, list[str]]:
        """Torques applied over the coming step after the engine, machine, brake and battery limits."""
        p = self.params
        clamped: list[str] = []
        w1, w4 = self._w1, self._w4
        e = p.engine
        if c.engine_nm > 0.0 and e.min_running_speed_rad_s <= w1 <= e.max_speed_rad_s and (
            self._fuelled or w1 >= e.firing_speed_rad_s
        ):
            fuelled = True
            t_max = e.max_torque_nm(w1)
            engine_nm = min(c.engine_nm, t_max)
            if engine_nm < c.engine_nm:
                clamped.append("engine_nm")
        else:
            fuelled = False
            engine_nm = 0.0
            if c.engine_nm > 0.0 and w1 > e.max_speed_rad_s:
                clamped.append("engine_nm")
        w3 = (1.0 + self._i) * w1 - self._i * w4
        w_mg2 = self._k * w4
        lo, hi = p.mg1.torque_limits_nm(w3)
        mg1_nm = min(max(c.mg1_nm, lo), hi)
        if mg1_nm != c.mg1_nm:
            clamped.append("mg1_nm")
        lo, hi = p.mg2.torque_limits_nm(w_mg2)
        mg2_nm = min(max(c.mg2_nm, lo), hi)
        if mg2_nm != c.mg2_nm:
            clamped.append("mg2_nm")
        brake_nm = min(max(c.brake_nm, 0.0), p.vehicle.max_brake_torque_nm)
        if brake_nm != c.brake_nm:
            clamped.append("brake_nm")
        mg1_nm, mg2_nm, limited = self._battery_limited(w3, w_mg2, mg1_nm, mg2_nm)
        if limited:
            clamped.append("battery_power")
        return engine_nm, mg1_nm, mg2_nm, brake_nm, fuelled, clamped

    def _battery_limited(self, w3: float, w_mg2: float, t3: float, t_mg2: float) -> tuple[float, float, bool]:
        """Scale the machine torques that push the bus power beyond the battery's limits (aux is always served)."""
        p = self.params
        bat = p.battery
        p_min, p_max = bat.power_limits_w(self._soc)
        p_bus = bat.aux_load_w + p.mg1.electric_power_w(w3, t3) + p.mg2.electric_power_w(w_mg2, t_mg2)
        if p_min <= p_bus <= p_max:
            return t3, t_mg2, False
        over = p_bus > p_max
        machines = ((p.mg1, w3, t3), (p.mg2, w_mg2, t_mg2))
        # scale only the machines that push the bus power past the violated limit (motoring when over)
        scalable = [(mach.electric_power_w(w, t) > 0.0) == over and t != 0.0 for mach, w, t in machines]

        def bus(scale: float) -> float:
            total = bat.aux_load_w
            for (mach, w, t), s in zip(machines, scalable):
                total += mach.electric_power_w(w, t * scale if s else t)
            return total

        lo_k, hi_k = 0.0, 1.0
        for _ in range(40):
            mid = 0.5 * (lo_k + hi_k)
            value = bus(mid)
            if (value > p_max) if over else (value < p_min):
                hi_k = mid
            else:
                lo_k = mid
        t3_out = t3 * lo_k if scalable[0] else t3
        t_mg2_out = t_mg2 * lo_k if scalable[1] else t_mg2
        return t3_out, t_mg2_out, True

    def _one_step(self, c: Command):
        engine_nm, mg1_nm, mg2_nm, brake_nm, fuelled, clamped = self._applied_torques(c)
        self._fuelled = fuelled
        p = self.params
        caps = self._capacities(brake_nm, c.mg1_lock)
        remaining = self.dt_s
        y = [self._theta1, self._theta4, self._w1, self._w4, self._soc] + self._acc
        stuck: tuple[int, ...] = ()
        for _event in range(self.MAX_EVENTS_PER_STEP + 1):
            stuck = self._resolve_contacts(y, engine_nm, mg1_nm, mg2_nm, fuelled, caps)
            deriv = self._make_derivative(y, engine_nm, mg1_nm, mg2_nm, brake_nm, fuelled, caps, stuck)
            y_end = _rk4(deriv, y, remaining)
            self._enforce(y_end, stuck)
            crossing = self._first_crossing(y, y_end, stuck, fuelled, caps)
            if crossing is None or _event == self.MAX_EVENTS_PER_STEP:
                y = y_end
                break
            k, h = self._locate(deriv, y, remaining, crossing)
            y = self._snap(_rk4(deriv, y, h), k)
            remaining -= h
            if remaining <= 1e-15:
                break
        self._theta1, self._theta4, self._w1, self._w4, self._soc = y[0], y[1], y[2], y[3], min(max(y[4], 0.0), 1.0)
        self._acc = y[5:]
        self._steps += 1
        return (engine_nm, mg1_nm, mg2_nm, brake_nm), caps, clamped

    def _capacities(self, brake_nm: float, lock: bool) -> tuple[tuple[float, float] | None, ...]:
        """(lo, hi) reaction bounds of each friction element, or None where it cannot stick.

        Engine: torque on the carrier; sun lock: torque on the sun; wheels: generalized torque at
        the ring, (brake + rolling-resistance static friction at the wheel) / i_t.
        """
        p = self.params
        cap_e = p.engine.hold_capacity_nm
        engine = (-cap_e, math.inf if p.engine.one_way_clutch else cap_e)
        sun = (-p.locks.mg1_lock_capacity_nm, p.locks.mg1_lock_capacity_nm) if lock else None
        cap_w = (brake_nm + p.vehicle.rolling_force_n() * self._r) / self._it
        return engine, sun, (-cap_w, cap_w)

    def _slip_speed(self, k: int, w1: float, w4: float) -> float:
        if k == ENGINE:
            return w1
        if k == SUN:
            return (1.0 + self._i) * w1 - self._i * w4
        return w4

    def _slip_directions(self, w1: float, w4: float) -> tuple[int, int, int]:
        """Direction of slip of each element at (ω1, ω4); held constant over an integration interval."""
        dirs = self._dirs
        w3 = (1.0 + self._i) * w1 - self._i * w4
        return _direction(w1, dirs[0]), _direction(w3, dirs[1]), _direction(w4, dirs[2])

    def _generalized_forces(self, w1: float, w4: float, engine_nm: float, mg1_nm: float, mg2_nm: float,
                            fuelled: bool, caps, stuck: tuple[int, ...], dirs) -> tuple[float, float, float]:
        """Q1, Q4 (eq. 28 corrected) with the Coulomb friction of slipping elements; also M1 applied.

        ``dirs`` are the slip directions, frozen over the interval (the friction sign must not flip
        inside an RK4 step: a zero crossing is an event located by the caller).
        """
        p = self.params
        i = self._i
        if fuelled:
            m1 = engine_nm
        elif ENGINE in stuck:
            m1 = 0.0
        else:
            m1 = -dirs[ENGINE] * p.engine.friction_torque_nm(w1)
        m3 = mg1_nm
        if caps[SUN] is not None and SUN not in stuck:
            m3 -= dirs[SUN] * caps[SUN][1]
        v = w4 / self._it * self._r
        q4 = self._k * mg2_nm - i * m3 - self._r / self._it * (p.vehicle.aero_force_n(v) + p.vehicle.grade_force_n())
        if WHEEL not in stuck:
            q4 -= dirs[WHEEL] * caps[WHEEL][1]
        return m1 + (1.0 + i) * m3, q4, m1

    def _independent(self, stuck: tuple[int, ...]) -> tuple[int, ...]:
        """Drop redundant constraints: two stuck elements already lock both degrees of freedom."""
        if len(stuck) <= 2:
            return stuck
        return (ENGINE, WHEEL)

    def _solve(self, w1, w4, engine_nm, mg1_nm, mg2_nm, fuelled, caps, stuck):
        dirs = self._slip_directions(w1, w4)
        q1, q4, _ = self._generalized_forces(w1, w4, engine_nm, mg1_nm, mg2_nm, fuelled, caps, stuck, dirs)
        indep = self._independent(stuck)
        (p11, p12, p21, p22), l_rows = self._solvers[indep]
        lam = {k: l0 * q1 + l1 * q4 for k, (l0, l1) in zip(indep, l_rows)}
        return p11 * q1 + p12 * q4, p21 * q1 + p22 * q4, lam

    def _resolve_contacts(self, y, engine_nm, mg1_nm, mg2_nm, fuelled, caps) -> tuple[int, ...]:
        """Stick every element at zero slip speed whose holding reaction is within capacity.

        Elements whose required reaction exceeds capacity are released one at a time (largest
        excess first) and slip in the direction the net torque drives them (their direction is kept
        in ``self._dirs`` until their speed leaves zero).
        """
        w1, w4 = y[2], y[3]
        candidates = [
            k for k in (ENGINE, SUN, WHEEL)
            if caps[k] is not None and not (k == ENGINE and fuelled)
            and abs(self._slip_speed(k, w1, w4)) <= ZERO_SLIP_RAD_S
        ]
        for k in (ENGINE, SUN, WHEEL):
            if abs(self._slip_speed(k, w1, w4)) > ZERO_SLIP_RAD_S:
                self._dirs[k] = 0
        stuck = list(candidates)
        while stuck:
            _, _, lam = self._solve(w1, w4, engine_nm, mg1_nm, mg2_nm, fuelled, caps, tuple(stuck))
            worst, worst_excess = None, 0.0
            for k, value in lam.items():
                lo, hi = caps[k]
                excess = value - hi if value > hi else (lo - value if value < lo else 0.0)
                if excess > worst_excess + 1e-12:
                    worst, worst_excess = k, excess
            if worst is None:
                break
            stuck.remove(worst)
            self._dirs[worst] = -1 if lam[worst] > 0.0 else 1
        return tuple(stuck)

    def _make_derivative(self, y0, engine_nm, mg1_nm, mg2_nm, brake_nm, fuelled, caps, stuck):
        """Rates at (ω1, ω4) with the contact set, slip directions and OCV of y0 held over the interval.

        Returns a function of (ω1, ω4) giving (θ̈1, θ̈4, dSOC/dt, then the ledger powers in the order
        of ``_ACC``). It inlines eq. (28)/(32) of :meth:`_generalized_forces` for speed; a test
        checks both agree.
        """
        p = self.params
        dirs = self._slip_directions(y0[2], y0[3])
        eng, mg1, mg2, bat, veh = p.engine, p.mg1, p.mg2, p.battery, p.vehicle
        i, k, it, r = self._i, self._k, self._it, self._r
        one_i = 1.0 + i
        rolling_n = veh.rolling_force_n()
        grade_n = veh.grade_force_n()
        aero_c = 0.5 * veh.air_density_kg_m3 * veh.drag_coefficient * veh.frontal_area_m2
        aux = bat.aux_load_w
        inv_capacity_c = 1.0 / bat.capacity_c
        # OCV held at its value at the start of the interval (SOC moves by ~1e-7 per step)
        ocv = bat.ocv_v(y0[4])
        ocv2 = ocv * ocv
        r_dis, r_chg = bat.resistance_discharge_ohm, bat.resistance_charge_ohm
        inv_lhv_g = 1000.0 / eng.fuel_lhv_j_per_kg
        inv_eta = 1.0 / eng.indicated_efficiency
        c0, c1, c2 = eng.friction_nm, eng.friction_nm_per_rad_s, eng.friction_nm_per_rad_s2
        load_term = eng.load_penalty_per_nm * engine_nm * engine_nm
        engine_slipping = not fuelled and ENGINE not in stuck
        d_engine = dirs[ENGINE] if engine_slipping else 0
        sun_slipping = caps[SUN] is not None and SUN not in stuck
        sun_friction_nm = dirs[SUN] * caps[SUN][1] if sun_slipping else 0.0
        wheel_slipping = WHEEL not in stuck
        d_wheel = dirs[WHEEL] if wheel_slipping else 0
        wheel_friction = d_wheel * caps[WHEEL][1]
        m3 = mg1_nm - sun_friction_nm
        q1_const = (engine_nm if fuelled else 0.0) + one_i * m3
        q4_const = k * mg2_nm - i * m3 - r / it * grade_n - wheel_friction
        v_per_w4 = r / it
        drag_to_q4 = r / it
        (p11, p12, p21, p22), _ = self._solvers[self._independent(stuck)]
        kcu1, kp1 = mg1.copper_loss_w_per_nm2 * mg1_nm * mg1_nm, mg1.proportional_loss * abs(mg1_nm)
        kcu2, kp2 = mg2.copper_loss_w_per_nm2 * mg2_nm * mg2_nm, mg2.proportional_loss * abs(mg2_nm)
        brake_per_v = brake_nm / r

        def rates(w1, w4):
            v = w4 * v_per_w4
            aero_n = aero_c * v * abs(v)
            if d_engine:
                aw1 = abs(w1)
                m1 = -d_engine * (c0 + aw1 * (c1 + aw1 * c2))
            else:
                m1 = engine_nm if fuelled else 0.0
            q1 = q1_const + (m1 if d_engine else 0.0)
            q4 = q4_const - drag_to_q4 * aero_n
            w3 = one_i * w1 - i * w4
            w_mg2 = k * w4
            pm1 = mg1_nm * w3
            pm2 = mg2_nm * w_mg2
            pe1 = pm1 + kcu1 + kp1 * abs(w3)
            pe2 = pm2 + kcu2 + kp2 * abs(w_mg2)
            p_bus = pe1 + pe2 + aux
            r_int = r_dis if p_bus > 0.0 else r_chg
            disc = ocv2 - 4.0 * r_int * p_bus
            current = 2.0 * p_bus / (ocv + math.sqrt(disc if disc > 0.0 else 0.0))
            if fuelled:
                aw1 = abs(w1)
                fuel_w = w1 * (engine_nm + c0 + aw1 * (c1 + aw1 * c2)) * inv_eta + load_term * w1
            else:
                fuel_w = 0.0
            speed = d_wheel * v  # |v| while slipping in direction d_wheel
            return (
                p11 * q1 + p12 * q4,
                p21 * q1 + p22 * q4,
                -current * inv_capacity_c,
                fuel_w,
                m1 * w1,
                pm1,
                pe1,
                pm2,
                pe2,
                ocv * current,
                r_int * current * current,
                aux,
                rolling_n * speed,
                aero_n * v,
                grade_n * v,
                brake_per_v * speed,
                sun_friction_nm * w3,
                speed,
                fuel_w * inv_lhv_g,
            )

        return rates

    def _first_crossing(self, y0, y1, stuck, fuelled, caps) -> int | None:
        """The slipping element whose slip speed reaches zero first inside the step, if any."""
        best, best_frac = None, 2.0
        for k in (ENGINE, SUN, WHEEL):
            if k in stuck or caps[k] is None or (k == ENGINE and fuelled):
                continue
            s0 = self._slip_speed(k, y0[2], y0[3])
            s1 = self._slip_speed(k, y1[2], y1[3])
            d = _direction(s0, self._dirs[k])
            if d == 0 or d * s1 > 0.0:
                continue
            frac = s0 / (s0 - s1) if s0 != s1 else 0.0
            if frac < best_frac:
                best, best_frac = k, frac
        return best

    def _locate(self, deriv, y0, h_total: float, k: int) -> tuple[int, float]:
        """Time into the step at which element k's slip speed reaches zero (secant / regula falsi)."""
        s0 = self._slip_speed(k, y0[2], y0[3])
        d = _direction(s0, self._dirs[k])
        lo, f_lo = 0.0, d * s0
        y_hi = _rk4(deriv, y0, h_total)
        hi, f_hi = h_total, d * self._slip_speed(k, y_hi[2], y_hi[3])
        h = hi
        for _ in range(30):
            if f_lo <= 0.0:
                return k, lo
            h = lo + (hi - lo) * f_lo / (f_lo - f_hi) if f_lo != f_hi else hi
            y_h = _rk4(deriv, y0, h)
            f_h = d * self._slip_speed(k, y_h[2], y_h[3])
            if abs(f_h) < 1e-12 or (hi - lo) < 1e-12:
                return k, h
            if f_h > 0.0:
                lo, f_lo = h, f_h
            else:
                hi, f_hi = h, f_h
        return k, h

    def _snap(self, y, k: int):
        """Set element k's slip speed to zero by the smallest impulse along M⁻¹gᵀ (a round-off sized change)."""
        y = list(y)
        g = self._g[k]
        minv_g = np.linalg.solve(self._mass, g)
        s = self._slip_speed(k, y[2], y[3])
        mu = -s / float(g @ minv_g)
        y[2] += mu * float(minv_g[0])
        y[3] += mu * float(minv_g[1])
        self._enforce(y, (k,))
        self._dirs[k] = 0
        return y

    def _enforce(self, y, stuck) -> None:
        """Remove round-off from the speeds of stuck elements (exact constraint)."""
        for k in stuck:
            if k == ENGINE:
                y[2] = 0.0
            elif k == WHEEL:
                y[3] = 0.0
        if SUN in stuck and ENGINE not in stuck:
            y[2] = self._i * y[3] / (1.0 + self._i)

    def _reactions(self, y, engine_nm, mg1_nm, mg2_nm, fuelled, caps, stuck) -> tuple[float, float, float]:
        _, _, lam = self._solve(y[2], y[3], engine_nm, mg1_nm, mg2_nm, fuelled, caps, stuck)
        return lam.get(ENGINE, 0.0), lam.get(SUN, 0.0), lam.get(WHEEL, 0.0) * self._it

    # ------------------------------------------------------------------ output
    def _make_state(self, command, applied, clamped, stuck, reactions) -> State:
        p = self.params
        i, i24, k, it, r = self._i, self._i24, self._k, self._it, self._r
        w1, w4, soc = self._w1, self._w4, self._soc
        engine_nm, mg1_nm, mg2_nm, brake_nm = applied
        fuelled = self._fuelled
        w3 = (1.0 + i) * w1 - i * w4
        if not fuelled:
            caps = self._capacities(brake_nm, command.mg1_lock)
            dirs = self._slip_directions(w1, w4)
            engine_nm = self._generalized_forces(w1, w4, 0.0, mg1_nm, mg2_nm, False, caps, stuck, dirs)[2]
        pe1 = p.mg1.electric_power_w(w3, mg1_nm)
        pe2 = p.mg2.electric_power_w(k * w4, mg2_nm)
        bat = p.battery
        current = bat.current_a(soc, pe1 + pe2 + bat.aux_load_w)
        ocv = bat.ocv_v(soc)
        volts = ocv - bat.resistance_ohm(current) * current
        fuel_rate = p.engine.fuel_rate_g_per_s(w1, engine_nm) if fuelled else 0.0
        acc = dict(zip(_ACC, self._acc))
        ke = self.kinetic_energy_j(w1, w4)
        ledger = {key: acc[key] for key in _ACC if key.endswith("_j")}
        ledger["engine_loss_j"] = acc["fuel_chemical_j"] - acc["engine_shaft_j"]
        ledger["mg1_loss_j"] = acc["mg1_electric_j"] - acc["mg1_shaft_j"]
        ledger["mg2_loss_j"] = acc["mg2_electric_j"] - acc["mg2_shaft_j"]
        ledger["battery_terminal_j"] = acc["mg1_electric_j"] + acc["mg2_electric_j"] + acc["aux_load_j"]
        ledger["kinetic_j"] = ke
        ledger["kinetic_change_j"] = ke - self._ke0
        sources = acc["fuel_chemical_j"] + acc["battery_chemical_j"]
        sinks = (
            ledger["engine_loss_j"] + ledger["mg1_loss_j"] + ledger["mg2_loss_j"] + acc["battery_loss_j"]
            + acc["aux_load_j"] + acc["rolling_j"] + acc["aero_j"] + acc["grade_j"] + acc["brake_j"]
            + acc["lock_friction_j"]
        )
        ledger["residual_j"] = sources - sinks - ledger["kinetic_change_j"]
        ledger = {key: ledger[key] for key in LEDGER_KEYS}
        th1, th4 = self._theta1, self._theta4
        return State(
            t_s=self._steps * self.dt_s,
            steps=self._steps,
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
            brake_nm=brake_nm,
            speed_mps=w4 / it * r,
            distance_m=acc["distance_m"],
            soc=soc,
            fuel_g=acc["fuel_g"],
            fuel_rate_g_per_s=fuel_rate,
            battery_voltage_v=volts,
            battery_current_a=current,
            battery_ocv_v=ocv,
            mg1_electric_w=pe1,
            mg2_electric_w=pe2,
            engine_fuelled=fuelled,
            engine_held=ENGINE in stuck,
            mg1_locked=SUN in stuck,
            wheel_held=WHEEL in stuck,
            engine_hold_reaction_nm=reactions[0],
            mg1_lock_reaction_nm=reactions[1],
            brake_reaction_nm=reactions[2],
            clamped=tuple(clamped),
            ledger=ledger,
        )


def _direction(speed: float, held_dir: int) -> int:
    """Sign of a slip speed, or the release direction while the speed is (numerically) zero."""
    if held_dir and abs(speed) <= ZERO_SLIP_RAD_S:
        return held_dir
    if speed > 0.0:
        return 1
    if speed < 0.0:
        return -1
    return held_dir


def _rk4(rates, y, h: float):
    """One classical Runge–Kutta step of size h for y = [θ1, θ4, ω1, ω4, SOC, accumulators...].

    ``rates(ω1, ω4)`` gives (θ̈1, θ̈4, then the rates of y[4:]); θ̇ = ω. Only ω enters the rates
    (the OCV is held over the interval), so the stages carry two numbers.
    """
    w1, w4 = y[2], y[3]
    hh = 0.5 * h
    k1 = rates(w1, w4)
    w1b, w4b = w1 + hh * k1[0], w4 + hh * k1[1]
    k2 = rates(w1b, w4b)
    w1c, w4c = w1 + hh * k2[0], w4 + hh * k2[1]
    k3 = rates(w1c, w4c)
    w1d, w4d = w1 + h * k3[0], w4 + h * k3[1]
    k4 = rates(w1d, w4d)
    h6 = h / 6.0
    out = [
        y[0] + h6 * (w1 + 2.0 * (w1b + w1c) + w1d),
        y[1] + h6 * (w4 + 2.0 * (w4b + w4c) + w4d),
        w1 + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
        w4 + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
    ]
    out.extend(a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(y[4:], k1[2:], k2[2:], k3[2:], k4[2:]))
    return out

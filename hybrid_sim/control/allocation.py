"""Per-regime torque allocation, from the steady-state torque balance of the gear set.

Signed torques (positive = motoring in the positive direction), the paper's members: M1 engine on
the carrier, M3 MG1 on the sun, M4 MG2 on the ring (``mg2_ratio`` × its shaft torque). With
Q1 = M1 + (1+i)·M3 and Q4 = M4 − i·M3 (eq. 11), holding the carrier steady (Q1 = 0) gives

    M3 = −M1/(1+i)      (MG1 reacts the engine)
    ring torque from the engine = −i·M3 = M1·i/(1+i)
    M4 = T_ring − M1·i/(1+i)   (MG2 fills the rest)

A carrier speed loop adds (Q1_loop)/(1+i) to M3 so MG1 also sets the engine speed; MG2 compensates
whatever MG1 puts on the ring (M4 = T_ring + i·M3), so the wheels get the driver's torque.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from hybrid_sim.control.energy import EngineSetpoint
from hybrid_sim.control.limits import Limits
from hybrid_sim.control.observation import Observation
from hybrid_sim.control.regimes import Regime


def steady_state_split(engine_nm: float, ring_demand_nm: float, i: float) -> tuple[float, float]:
    """(M3 MG1 torque, M4 ring torque from MG2), N·m, that hold the carrier steady with the engine
    at ``engine_nm`` and deliver ``ring_demand_nm`` at the ring."""
    m3 = -engine_nm / (1.0 + i)
    return m3, ring_demand_nm + i * m3


@dataclass(frozen=True)
class AllocationParams:
    """Allocation parameters (declared; defaults assumed)."""

    engine_speed_kp_per_s: float = 6.0        # carrier speed loop: Q1 = J_c (kp e + ki ∫e)
    engine_speed_ki_per_s2: float = 8.0
    crank_accel_rad_s2: float = 250.0         # engine start: carrier acceleration asked of MG1
    engine_accel_max_rad_s2: float = 120.0    # running engine: speed changes asked of MG1 at most this fast
    crank_overshoot: float = 1.15             # crank to this multiple of the firing speed
    spin_down_kp_per_s: float = 4.0           # a stopping engine is pulled down by MG1
    engine_stopped_rad_s: float = 3.0         # below this an unfuelled engine is left to its hold
    lock_sync_rad_s: float = 4.0              # engage the sun lock when |omega_MG1| is below this
    regen_full_speed_mps: float = 2.5         # full regeneration above this speed ...
    regen_zero_speed_mps: float = 0.8         # ... none below this one (friction takes over)

    def validate(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"allocation parameter {name} must be finite and >= 0, got {v!r}")
        if self.regen_zero_speed_mps >= self.regen_full_speed_mps:
            raise ValueError("allocation parameter regen_zero_speed_mps must be below regen_full_speed_mps")


class Allocation(NamedTuple):  # immutable; built every control period (cheaper than a frozen dataclass)
    """The actuator commands of one control period (shaft torques N·m, as ``hybrid_sim.model.Command``)."""

    engine_nm: float
    mg1_nm: float
    mg2_nm: float                 # at the MG2 shaft (before its reduction)
    brake_nm: float               # friction brake at the wheels, >= 0
    mg1_lock: bool
    engine_speed_target_rad_s: float
    wheel_torque_nm: float        # what reaches the wheels in steady state (drive minus friction brake)
    regen_wheel_nm: float         # the electric share of braking, N·m at the wheels (>= 0)
    bus_power_w: float            # estimated battery terminal power


class Allocator:
    """Holds the plant constants and the state of the carrier speed loop. Reads the limits; takes
    the engine set point from the strategy as an argument (never calls a strategy)."""

    def __init__(self, p, limits: Limits, params: AllocationParams) -> None:
        params.validate()
        self.a = params
        self.lim = limits
        g = p.gear
        self.i = g.i
        self.k2 = g.mg2_ratio
        self.it = g.final_ratio
        self.lock_ratio = g.i / (1.0 + g.i)
        self.eng = p.engine
        self.mg1 = p.mg1
        self.mg2 = p.mg2
        i, i24 = g.i, g.i24
        # carrier-side inertia with the ring held: engine + carrier + pinions + sun/MG1 reflected
        self.j_carrier = (
            p.engine.inertia_kgm2
            + g.carrier_inertia_kgm2
            + g.planet_inertia_kgm2 * (1.0 - i24) ** 2
            + g.planet_mass_kg * g.planet_orbit_radius_m**2
            + (g.sun_inertia_kgm2 + p.mg1.inertia_kgm2) * (1.0 + i) ** 2
        )
        self.integral = 0.0
        self.w_ref: float | None = None
        self.lock_engaged = False
        self._last_speeds: tuple[float, float] | None = None
        self._pred_speeds: tuple[float, float] | None = None
        self.max_brake_nm = p.vehicle.max_brake_torque_nm

    def reset_loop(self) -> None:
        self.integral = 0.0
        self.w_ref = None

    def _reference(self, target: float, w_e: float, window: tuple[float, float], dt: float) -> tuple[float, float]:
        """Engine speed reference ramped toward ``target`` at most engine_accel_max_rad_s2 and kept
        inside MG1's speed window; returns (reference, its rate of change)."""
        a = self.a.engine_accel_max_rad_s2
        old = w_e if self.w_ref is None else self.w_ref
        new = old + min(a * dt, max(-a * dt, target - old))
        lo, hi = window
        if lo <= hi:
            new = min(max(new, lo), hi)
        self.w_ref = new
        return new, (new - old) / dt

    # -- pieces ------------------------------------------------------------------------------
    def _speed_loop(self, target: float, omega: float, dt: float, integrate: bool = True) -> float:
        a = self.a
        e = target - omega
        if integrate:
            self.integral += e * dt
            lim = 200.0 / max(a.engine_speed_ki_per_s2, 1e-9)  # |ki ∫e| <= 200 rad/s²
            self.integral = min(lim, max(-lim, self.integral))
        return self.j_carrier * (a.engine_speed_kp_per_s * e + a.engine_speed_ki_per_s2 * self.integral)

    def _limits(self, machine, omega: float, predicted: float | None) -> tuple[float, float]:
        """Torque limits valid over the coming period: at the present and the predicted speed."""
        lo, hi = self.lim.mg_limits(machine, omega)
        if predicted is not None:
            lo2, hi2 = self.lim.mg_limits(machine, predicted)
            lo, hi = max(lo, lo2), min(hi, hi2)
            if lo > hi:
                lo = hi = 0.0
        return lo, hi

    def _mg1(self, omega_mg1: float, m3: float) -> tuple[float, bool]:
        lo, hi = self._limits(self.mg1, omega_mg1, self._pred_speeds[0] if self._pred_speeds else None)
        c = min(hi, max(lo, m3))
        return c, c != m3

    def predict(self, obs: Observation) -> None:
        """Remember the machine speeds; the next period's battery check also uses the speeds
        extrapolated one period ahead (the plant checks its limits every physics step)."""
        prev = self._last_speeds
        self._last_speeds = (obs.omega_mg1, obs.omega_mg2)
        if prev is None:
            self._pred_speeds = self._last_speeds
        else:
            self._pred_speeds = (2.0 * obs.omega_mg1 - prev[0], 2.0 * obs.omega_mg2 - prev[1])

    def _mg2_and_battery(self, obs: Observation, soc: float, m3: float, m4_ring: float) -> tuple[float, float]:
        """MG2 shaft torque from the wanted ring torque, within MG2 and battery limits (at the
        present speeds and those predicted for the end of the period); bus power."""
        lim = self.lim
        lo, hi = self._limits(self.mg2, obs.omega_mg2, self._pred_speeds[1] if self._pred_speeds else None)
        m2 = min(hi, max(lo, m4_ring / self.k2))
        blo, bhi = lim.battery_limits_w(soc)
        now = (obs.omega_mg1, obs.omega_mg2)
        bus = None  # at the present speeds with the final m2
        for w1, w2 in (now, self._pred_speeds or now):
            b = lim.bus_power_w(w1, m3, w2, m2)
            if b > bhi or b < blo:
                m2 = lim.mg2_torque_for_bus_power(bhi if b > bhi else blo, w1, m3, w2, m2)
                bus = None
            elif bus is None and (w1, w2) is now:
                bus = b
        if bus is None:
            bus = lim.bus_power_w(obs.omega_mg1, m3, obs.omega_mg2, m2)
        return m2, bus

    def _fit_battery(self, obs: Observation, m3: float, t_ring: float) -> tuple[float, float, float]:
        """(m3, m2, bus): MG2 within limits and the battery; if MG1 alone still drives the bus
        beyond the battery's limits, MG1's torque is scaled toward 0 (bisection)."""
        m2, bus = self._mg2_and_battery(obs, obs.soc, m3, t_ring + self.i * m3)
        blo, bhi = self.lim.battery_limits_w(obs.soc)
        blo, bhi = blo - 1.0, bhi + 1.0  # 1 W tolerance: MG2's bisection lands on the limit itself
        if blo <= bus <= bhi or m3 == 0.0:
            return m3, m2, bus
        lo, hi = 0.0, 1.0
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            _, b = self._mg2_and_battery(obs, obs.soc, m3 * mid, t_ring + self.i * m3 * mid)
            if blo <= b <= bhi:
                lo = mid
            else:
                hi = mid
        m3 *= lo
        m2, bus = self._mg2_and_battery(obs, obs.soc, m3, t_ring + self.i * m3)
        return m3, m2, bus

    def regen_fade(self, speed: float) -> float:
        """Share of the braking MG2 may regenerate at this speed, m/s (friction takes over when slow)."""
        a = self.a
        s = abs(speed)
        if s >= a.regen_full_speed_mps:
            return 1.0
        if s <= a.regen_zero_speed_mps:
            return 0.0
        return (s - a.regen_zero_speed_mps) / (a.regen_full_speed_mps - a.regen_zero_speed_mps)

    # -- regimes -----------------------------------------------------------------------------
    def electric(self, regime: Regime, obs: Observation, wheel_nm: float, hold: bool, hold_brake_nm: float, dt: float) -> Allocation:
        """EV_LAUNCH, REGEN_BRAKING, REVERSE: engine unfuelled and stopped (pulled down by MG1 if it
        still turns, or kept at the lowest speed that keeps MG1 within its speed limit), MG1 free,
        MG2 propels or regenerates, friction brakes blend in beyond the regeneration limits, at
        low speed and to hold the car at rest."""
        a = self.a
        omega_ring = obs.omega_mg2 / self.k2
        floor = self.lim.engine_off_speed_floor(omega_ring)
        if floor > 0.0:
            floor += 10.0  # keep clear of MG1's speed limit
        m3 = 0.0
        w_e = obs.omega_engine
        if floor > 0.0 or w_e > a.engine_stopped_rad_s:
            target = floor
            # proportional only (no integral to wind up while the engine coasts down to the target)
            gain = a.spin_down_kp_per_s if floor == 0.0 else a.engine_speed_kp_per_s
            q1 = self.j_carrier * gain * (target - w_e)
            q_max = self.j_carrier * a.engine_accel_max_rad_s2
            q1 = min(q_max, max(-q_max, q1))
            m3, _ = self._mg1(obs.omega_mg1, (q1 + self.eng.friction_torque_nm(w_e)) / (1.0 + self.i))
        else:
            self.reset_loop()
        t_ring = wheel_nm / self.it
        brake = 0.0
        regen = 0.0
        v = obs.speed_mps
        forward = regime is not Regime.REVERSE
        if hold:
            brake = hold_brake_nm
            t_ring = 0.0
        elif forward and wheel_nm < 0.0:
            # braking: the electric share, limited by MG2, the battery (below) and the low-speed fade
            lo, _ = self.lim.mg_limits(self.mg2, obs.omega_mg2)
            t_ring = max(t_ring, lo * self.k2 * self.regen_fade(v))
        elif not forward and wheel_nm > 0.0 and v < 0.0:
            _, hi = self.lim.mg_limits(self.mg2, obs.omega_mg2)
            t_ring = min(t_ring, hi * self.k2 * self.regen_fade(v))
        m3, m2, bus = self._fit_battery(obs, m3, t_ring)
        ring_out = m2 * self.k2 - self.i * m3
        delivered = ring_out * self.it
        if not hold:
            if forward and wheel_nm < 0.0:
                regen = max(0.0, -delivered)
                brake = min(self.max_brake_nm, max(0.0, delivered - wheel_nm))
            elif not forward and wheel_nm > 0.0 and v < 0.0:
                regen = max(0.0, delivered)
                brake = min(self.max_brake_nm, max(0.0, wheel_nm - delivered))
        wheel_out = delivered - brake if (forward or v >= 0.0) else delivered + brake
        return Allocation(0.0, m3, m2, brake, False, floor, wheel_out, regen, bus)

    def engine_start(self, obs: Observation, wheel_nm: float, hold: bool, hold_brake_nm: float, dt: float) -> Allocation:
        """ENGINE_START: MG1 cranks the unfuelled engine to above its firing speed while MG2 keeps
        propelling and compensates MG1's reaction on the ring (fuel comes on in the next regime)."""
        a = self.a
        w_e = obs.omega_engine
        target = self.eng.firing_speed_rad_s * a.crank_overshoot
        q1 = self.j_carrier * min(a.crank_accel_rad_s2, max(-a.crank_accel_rad_s2, 20.0 * (target - w_e)))
        m3, _ = self._mg1(obs.omega_mg1, (q1 + self.eng.friction_torque_nm(w_e) + (self.eng.hold_capacity_nm if w_e < 1.0 else 0.0)) / (1.0 + self.i))
        t_ring = 0.0 if hold else wheel_nm / self.it
        # the sun accelerates with the carrier while cranking: check the battery at the sun speed
        # the crank reaches by the end of the period (the extrapolation from the last period does
        # not know the crank has begun)
        if self._pred_speeds is not None:
            w3_end = obs.omega_mg1 + 2.0 * (1.0 + self.i) * a.crank_accel_rad_s2 * dt  # 2x: breakaway
            self._pred_speeds = (w3_end, self._pred_speeds[1])
        m3, m2, bus = self._fit_battery(obs, m3, t_ring)
        delivered = (m2 * self.k2 - self.i * m3) * self.it
        brake = hold_brake_nm if hold else (min(self.max_brake_nm, max(0.0, delivered - wheel_nm)) if wheel_nm < 0.0 else 0.0)
        return Allocation(0.0, m3, m2, brake, False, target, delivered - brake, 0.0, bus)

    def engine_on(self, regime: Regime, obs: Observation, wheel_nm: float, setpoint: EngineSetpoint, hold: bool, hold_brake_nm: float, dt: float) -> Allocation:
        """POWER_SPLIT, MAX_POWER and MG1_LOCKED. The engine at the strategy's set point (speed and
        torque; with MG1 locked the speed is the lock's), capped to what the engine gives and MG1
        can react now; MG1 reacts it and sets the engine speed (or is locked), MG2 fills the rest."""
        a = self.a
        lim = self.lim
        omega_ring = obs.omega_mg2 / self.k2
        w_e = obs.omega_engine
        fired = w_e >= self.eng.firing_speed_rad_s
        t_full = self.eng.max_torque_nm(w_e) * lim.p.limit_margin  # full load now, with margin
        t_ring = 0.0 if hold else wheel_nm / self.it
        lock = False
        w_t, t_e = setpoint.speed_rad_s, max(setpoint.torque_nm, 0.0)
        if regime is Regime.MG1_LOCKED:
            w_t = self.lock_ratio * omega_ring
            if self.lock_engaged or abs(obs.omega_mg1) < a.lock_sync_rad_s:
                self.lock_engaged = True
                lock = True
            t_e = min(t_e, t_full)
        if regime is not Regime.MG1_LOCKED:
            self.lock_engaged = False
        if fired:
            t_e = min(t_e, t_full)
            if not lock:
                t_e = min(t_e, lim.engine_torque_cap_nm(w_e, omega_ring))
        t_e_eff = t_e if fired else 0.0
        blo, bhi = lim.battery_limits_w(obs.soc)
        battery_limited = False
        if not lock:
            w_ref, dw_ref = self._reference(w_t, w_e, lim.engine_speed_window(omega_ring), dt)
            q1 = self.j_carrier * dw_ref + self._speed_loop(w_ref, w_e, dt, integrate=False)
            q_max = self.j_carrier * 2.0 * a.engine_accel_max_rad_s2
            q1 = min(q_max, max(-q_max, q1))
            # MG1 near its speed limit: pull the engine back whatever the loop says
            w_hi = (self.i * omega_ring + self.mg1.max_speed_rad_s * 0.985) / (1.0 + self.i)
            if w_e > w_hi:
                q1 = min(q1, -self.j_carrier * a.engine_accel_max_rad_s2)
        for _ in range(4):
            if lock:
                m3 = 0.0
                m4_ring = t_ring - t_e_eff * self.lock_ratio
                self.reset_loop()
            else:
                m3_want = (q1 - t_e_eff) / (1.0 + self.i)
                m3, clipped = self._mg1(obs.omega_mg1, m3_want)
                if clipped and m3_want < m3 and fired:
                    # MG1 cannot react the engine torque (its torque or power limit): the engine gives
                    # only what keeps the carrier balance of the speed loop, or it would race past its limit
                    t_e_eff = t_e = max(0.0, min(t_e_eff, q1 - (1.0 + self.i) * m3))
                m4_ring = t_ring + self.i * m3
            m2, bus = self._mg2_and_battery(obs, obs.soc, m3, m4_ring)
            if blo * 0.999 <= bus <= bhi * 1.001 + 1e-6 or w_e <= 0.0:
                break
            if not lock and m3 != 0.0:
                # beyond the battery's limits with MG2 already limited: MG1 takes less torque
                # (bisection toward 0, MG2 following), and the engine torque drops so that the
                # carrier balance keeps the (limited) speed-loop torque: the engine does not run away
                m3, m2, bus = self._fit_battery(obs, m3, t_ring)
                m4_ring = t_ring + self.i * m3
                t_e_eff = t_e = max(0.0, min(t_e_eff, q1 - (1.0 + self.i) * m3))
                battery_limited = True
                break
            # locked (or MG1 idle): the engine takes up what the battery cannot
            if bus < blo:
                t_e_eff = max(0.0, t_e_eff - (blo - bus) / w_e)
            else:
                t_e_eff = min(t_full if fired else 0.0,
                              t_e_eff + (bus - bhi) / w_e)
            t_e = t_e_eff
        if not lock:
            # integrate the speed loop once, with anti-windup on MG1's limits
            e = w_ref - w_e
            if not battery_limited and (not clipped or (e > 0.0) != (m3_want > m3)):
                self._speed_loop(w_ref, w_e, dt, integrate=True)
        ring_out = m2 * self.k2 + (t_e_eff * self.lock_ratio if lock else -self.i * m3)
        delivered = ring_out * self.it
        brake = hold_brake_nm if hold else (min(self.max_brake_nm, max(0.0, delivered - wheel_nm)) if wheel_nm < 0.0 else 0.0)
        return Allocation(t_e, m3, m2, brake, lock, w_t, delivered - brake, 0.0, bus)

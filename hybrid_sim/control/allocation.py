"""Per-regime torque allocation from the steady-state torque balance of the gear set (eq. 11:
Q1 = M1 + (1+i)·M3, Q4 = M4 − i·M3): MG1 reacts the engine and sets its speed, MG2 fills the ring
torque the driver asks and the carrier's inertial coupling −B·α (eq. 30, 32). Signed torques; M1
engine on the carrier, M3 MG1 on the sun, M4 MG2 on the ring (docs/control.md, "Regimes").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybrid_sim.control.limits import Limits
from hybrid_sim.control.observation import Observation
from hybrid_sim.control import kernel as ck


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
    spin_down_accel_rad_s2: float = 0.0       # a stop's deceleration limit; 0: the one of least energy (Allocator)

    def validate(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"allocation parameter {name} must be finite and >= 0, got {v!r}")
        if self.regen_zero_speed_mps >= self.regen_full_speed_mps:
            raise ValueError("allocation parameter regen_zero_speed_mps must be below regen_full_speed_mps")


SPIN_DOWN_CANDIDATES_RAD_S2 = (20.0, 30.0, 45.0, 60.0, 90.0, 120.0, 180.0, 250.0, 350.0, 500.0, 700.0, 1000.0)  # assumed grid
STOP_RING_SPEEDS = (0.0, 0.25, 0.5, 0.75, 1.0)  # shares of the highest ring speed in EV (assumed grid)
STOP_ENGINE_SPEEDS = (1.0, 1.5, 2.0)  # running speeds before a stop, × the crank's target (assumed grid)


class Allocator:
    """Holds the plant constants and the state of the carrier speed loop. Reads the limits; takes
    the engine set point from the strategy as an argument (never calls a strategy). The arithmetic
    is :mod:`hybrid_sim.control.kernel`'s (``alloc_*``); ``AK`` holds the parameters, ``AX`` the
    state (speed loop, lock engagement, machine speeds of the last period), ``AO`` the allocation
    of the last period (slots ``ck.A_*``, written in place by the controller's and the compiled
    loop's steps)."""

    def __init__(self, p, limits: Limits, params: AllocationParams) -> None:
        params.validate()
        self.a = params
        self.lim = limits
        g = p.gear
        self.i = g.i
        self.k2 = g.mg2_ratio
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
        self.b_coupling = p.mass.b  # the carrier–ring coupling B of the kinetic energy (eq. 30), kg·m²
        self.spin_down_accel_rad_s2 = params.spin_down_accel_rad_s2 or self.least_energy_spin_down()
        self.AK = ck.fields_array(params, ck.ALLOCATION_FIELDS, self.j_carrier, self.lock_ratio, self.b_coupling,
                                  self.spin_down_accel_rad_s2)
        self.AX = ck.as_array([0.0] * ck.N_AX)
        self.AO = ck.as_array([0.0] * ck.N_ALLOC)
        self._obs = ck.as_array([0.0] * ck.N_OBS)

    def start_energy_j(self, omega_ring: float = 0.0) -> float:
        """Battery energy, J, of one engine start with the ring at ``omega_ring`` (rad/s): MG1 cranks
        the carrier from the engine-off speed to firing × overshoot (``event_energy_j``)."""
        return self.event_energy_j(omega_ring, self.engine_off_speed(omega_ring), self._crank_target(omega_ring))

    def stop_energy_j(self, omega_ring: float = 0.0) -> float:
        """Battery energy, J (< 0: recovered), of one engine stop with the ring at ``omega_ring``
        (rad/s), from firing × overshoot (assumed: the quasi-static model has no running speed before
        a stop) down to the engine-off speed (``event_energy_j``)."""
        return self.event_energy_j(omega_ring, self._crank_target(omega_ring), self.engine_off_speed(omega_ring))

    def start_loss_j(self, omega_ring: float = 0.0) -> float:
        """``start_energy_j`` less its kinetic part (``kinetic_change_j``): the friction's work and
        the machines' losses of one start with the ring at ``omega_ring`` (rad/s), J."""
        w_off, w_on = self.engine_off_speed(omega_ring), self._crank_target(omega_ring)
        return self.event_energy_j(omega_ring, w_off, w_on) - self.kinetic_change_j(omega_ring, w_off, w_on)

    def stop_loss_j(self, omega_ring: float = 0.0) -> float:
        """``stop_energy_j`` less its kinetic part: the friction's work and the machines' losses of
        one stop with the ring at ``omega_ring`` (rad/s), J."""
        w_off, w_on = self.engine_off_speed(omega_ring), self._crank_target(omega_ring)
        return self.event_energy_j(omega_ring, w_on, w_off) - self.kinetic_change_j(omega_ring, w_on, w_off)

    def kinetic_change_j(self, omega_ring: float, w_from: float, w_to: float) -> float:
        """Change of the gear set's kinetic energy, J, as the carrier goes from ``w_from`` to
        ``w_to`` (rad/s) with the ring at ``omega_ring``: ½A(w_to² − w_from²) − B·ω4·(w_to − w_from)
        (eq. 30; ½Cω4², the car's, does not change)."""
        return 0.5 * self.j_carrier * (w_to**2 - w_from**2) - self.b_coupling * omega_ring * (w_to - w_from)

    def engine_off_speed(self, omega_ring: float) -> float:
        """Speed, rad/s, of the unfuelled engine in EV at this ring speed (``kernel.engine_off_speed``,
        as ``alloc_electric`` holds it): 0, or above MG1's speed limit clear of it."""
        return ck.engine_off_speed(self.lim.LK, float(omega_ring))

    def _crank_target(self, omega_ring: float) -> float:
        """Speed, rad/s, a start hands over at: firing × overshoot (or the engine-off speed above it)."""
        return max(self.engine_off_speed(omega_ring), self.eng.firing_speed_rad_s * self.a.crank_overshoot)

    def event_energy_j(self, omega_ring: float, w_from: float, w_to: float, n: int = 200, *, electric: bool = True,
                       spin_down_accel: float | None = None) -> float:
        """Battery energy, J, of taking the unfuelled engine from ``w_from`` to ``w_to`` (rad/s) with
        the ring held at ``omega_ring``, as the allocation drives it (eq. 11, 30, 32; docs/control.md,
        "Engine starts and stops"): the spin-down at most ``spin_down_accel`` rad/s² (default the
        allocation's); ``electric`` False: the machines' mechanical work, no losses."""
        if w_to == w_from:  # the engine spun unfuelled (above MG1's speed limit): no event
            return 0.0
        power, steps, _, _ = self._event_profile(omega_ring, w_from, w_to, n, electric, spin_down_accel)
        energy = 0.0
        for x in (power * steps).tolist():  # in order, as a time integral
            energy += x
        return energy

    def _event_profile(self, omega_ring: float, w_from: float, w_to: float, n: int, electric: bool,
                       spin_down_accel: float | None):
        """``event_energy_j``'s n steps: (battery power W, duration s, MG1 torque N·m, MG1 speed rad/s)."""
        a, e, i, k2 = self.a, self.eng, self.i, self.k2
        if w_to > w_from:
            speeds = w_from + (np.arange(n) + 0.5) * (w_to - w_from) / n
            alphas = np.full(n, a.crank_accel_rad_s2)
            steps = (w_to - w_from) / n / alphas
            hold = np.where(speeds < 1.0, e.hold_capacity_nm, 0.0)
        else:  # ω̇ = −min(a_max, kp·(ω − w_to)) down to w_to + engine_stopped_rad_s
            a_max = self.spin_down_accel_rad_s2 if spin_down_accel is None else spin_down_accel
            w_end = w_to + min(a.engine_stopped_rad_s, w_from - w_to)
            dw = (w_from - w_end) / n
            speeds = w_from - (np.arange(n) + 0.5) * dw
            alphas = -np.minimum(a_max, a.spin_down_kp_per_s * (speeds - w_to))
            steps = dw / -alphas
            hold = np.zeros(n)
        m3 = (self.j_carrier * alphas + e.friction_torque_nm(speeds) + hold) / (1.0 + i)
        w3 = speeds * (1.0 + i) - i * omega_ring
        power = self.mg1.electric_power_w(w3, m3) if electric else w3 * m3
        if omega_ring > 0.0:
            w2 = np.full(n, omega_ring * k2)
            m2 = (i * m3 - self.b_coupling * alphas) / k2
            power = power + (self.mg2.electric_power_w(w2, m2) - self.mg2.electric_power_w(w2, 0.0 * w2) if electric else w2 * m2)
        return power, steps, m3, w3

    def least_energy_spin_down(self) -> float:
        """The stop's deceleration limit, rad/s², of least battery energy in ``event_energy_j``: of
        SPIN_DOWN_CANDIDATES_RAD_S2 within MG1's torque limit and the battery's discharge limit (at
        SOC 0.60, assumed), the one whose stops over STOP_RING_SPEEDS × STOP_ENGINE_SPEEDS sum to the
        least (docs/control.md, "Engine starts and stops")."""
        _, p_hi = self.lim.battery_limits_w(0.6)
        w_crank = self.eng.firing_speed_rad_s * self.a.crank_overshoot
        w4_max = self.mg1.max_speed_rad_s * self.lim.p.mg1_speed_margin / self.i  # engine_off_speed_floor's zero
        best, best_energy = SPIN_DOWN_CANDIDATES_RAD_S2[0], math.inf
        for accel in SPIN_DOWN_CANDIDATES_RAD_S2:
            total = 0.0
            for share in STOP_RING_SPEEDS:
                w4 = share * w4_max
                w_off = self.engine_off_speed(w4)
                for factor in STOP_ENGINE_SPEEDS:
                    w_run = factor * w_crank
                    if w_run <= w_off:
                        continue
                    power, steps, m3, w3 = self._event_profile(w4, w_run, w_off, 200, True, accel)
                    lo, _ = self.lim.mg_limits_many(self.mg1, w3)
                    if np.any(m3 < lo) or np.any(power > p_hi):
                        total = math.inf
                        break
                    total += float(np.sum(power * steps))
                if total == math.inf:
                    break
            if total < best_energy:
                best, best_energy = accel, total
        return float(best)

    def observation_array(self, obs: Observation):
        """``obs`` as the kernel's observation array (slots ``ck.O_*``, t_s in place of the stamp),
        in one buffer the allocator reuses every period."""
        o = self._obs
        o[ck.O_T] = obs.t_s
        (_, o[ck.O_W_ENGINE], o[ck.O_W_PLANET], o[ck.O_W_MG1], o[ck.O_W_MG2], o[ck.O_W_WHEEL], o[ck.O_ENGINE_NM],
         o[ck.O_MG1_NM], o[ck.O_MG2_NM], o[ck.O_BRAKE_NM], o[ck.O_SPEED], o[ck.O_SOC], o[ck.O_VOLTAGE],
         o[ck.O_CURRENT]) = obs
        return o

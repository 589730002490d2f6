"""The controller's arithmetic, once: plain functions on floats and flat arrays (layouts ``*K``
parameters, ``*X`` state, indices below), compiled with numba as :mod:`hybrid_sim.model.kernel`
(docs/control.md, "One implementation, compiled").
"""

from __future__ import annotations

import math

from hybrid_sim import jit

from hybrid_sim.model.kernel import (M_MAX_SPEED, bisect_right, engine_friction_nm, interp, machine_electric_w,
                                     machine_limits_nm, map2, py_max, py_min)

# ---- regimes (the order of control.regimes.Regime)
R_EV_LAUNCH, R_ENGINE_START, R_POWER_SPLIT, R_MG1_LOCKED, R_MAX_POWER, R_REGEN_BRAKING, R_REVERSE = 0, 1, 2, 3, 4, 5, 6

# ---- observation (control.observation.Observation, t_s in place of the stamp)
O_T, O_W_ENGINE, O_W_PLANET, O_W_MG1, O_W_MG2, O_W_WHEEL = 0, 1, 2, 3, 4, 5
O_ENGINE_NM, O_MG1_NM, O_MG2_NM, O_BRAKE_NM, O_SPEED, O_SOC, O_VOLTAGE, O_CURRENT = 6, 7, 8, 9, 10, 11, 12, 13
N_OBS = 14

# ---- LK: limits and the plant constants the controller reads
L_I = 0  # i = z4/z3
L_K2 = 1  # MG2 reduction
L_IT = 2  # final ratio
L_M1 = 3  # MG1 block in the plant kernel's layout (M_MAX_T, M_MAX_P, M_MAX_SPEED, M_MAP, M_POWER_CURVE), 5 floats
L_M2 = 8  # MG2 block
L_E = 13  # engine block in the plant kernel's layout (pack_engine): speeds, friction c0 + c1|ω| + c2ω²
L_E_MIN_RUN, L_E_MAX_SPEED, L_E_FIRING, L_E_C0, L_E_C1, L_E_C2 = range(L_E, L_E + 6)
L_E_HOLD_CAP = 19
L_E_LHV_G = 20  # J/g
L_MAP_FUEL = 21  # offset of the packed fuel map
L_E_FULL = 22  # offset of the full-load table: n speeds, then n torques
L_E_FULL_N = 23
L_B = 24  # battery block in the plant kernel's layout (pack_battery)
L_B_AUX, L_B_P_DIS, L_B_P_CHG, L_B_SOC_MIN, L_B_SOC_MAX = range(L_B, L_B + 5)
L_V = 29  # vehicle block in the plant kernel's layout (pack_vehicle): rolling N, grade N, ½ρc_xA kg/m, max brake
L_V_ROLLING, L_V_GRADE, L_V_AERO, L_V_MAX_BRAKE = range(L_V, L_V + 4)
L_SOC_TAPER = 33
L_MARGIN = 34
L_MG1_SPEED_MARGIN = 35
L_RUN_MIN = 36
L_RUN_MAX = 37
L_MAX_POWER_W = 38
L_MAX_POWER_OMEGA = 39
N_LK = 40

# ---- SK: rule strategy (STRATEGY_FIELDS of EnergyParams, then the car's facts: dt, m_eq, J per unit
# SOC, the SOC floor, the coast-down force F_0 (rolling + grade, N), B (the transaxle's spin drag at
# the wheels, N/(m/s)), c (½ρc_xA, kg/m), the supervisor's engine start power (W) and low-SOC start;
# S_LINE: offset of the best-efficiency line, n powers, n speeds, n - 1 slopes; S_STOPS: offset of
# the trace's stops, m end times (s), then m decelerations (m/s², RuleStrategy.stops); m = S_STOPS_N,
# 0 without a trace)
STRATEGY_FIELDS = ("soc_target", "recovery_learning_rate", "soc_gain_w", "charge_power_max_w", "engine_min_power_w",
                   "engine_power_tau_s", "engine_power_tau_down_s", "drivetrain_loss_fraction", "equivalence_factor",
                   "setpoint_period_s", "stop_deceleration_mps2", "soc_integral_time_s")
(S_SOC_TARGET, S_LEARNING_RATE, S_SOC_GAIN, S_CHARGE_MAX, S_MIN_POWER, S_TAU_UP, S_TAU_DOWN, S_LOSS, S_EQUIVALENCE,
 S_PERIOD, S_STOP_DECEL, S_INTEGRAL_TIME, S_DT, S_MASS_EQ, S_J_PER_SOC, S_SOC_FLOOR, S_ROAD_FORCE, S_ROAD_LINEAR,
 S_ROAD_AERO, S_START_POWER, S_SOC_START, S_LINE, S_LINE_N, S_STOPS, S_STOPS_N) = range(25)
N_SK = 25

# ---- SX: rule strategy state (a "has" flag stands for Python's None)
SX_P_ENGINE, SX_HAS_P_ENGINE, SX_OMEGA, SX_HAS_OMEGA, SX_AGE = 0, 1, 2, 3, 4
SX_RECOVERY, SX_BRAKING_E, SX_BRAKING_SOC, SX_HAS_BRAKING, SX_LAST_E, SX_LAST_SOC, SX_REQUEST = 5, 6, 7, 8, 9, 10, 11
SX_INTEGRAL = 12  # integral of the SOC error over time, s
SX_STOP_DECEL = 13  # the deceleration of the stop the SOC target leaves room for, m/s²
N_SX = 14

# ---- AK: allocation (ALLOCATION_FIELDS of AllocationParams, three plant facts, the stop's deceleration limit)
ALLOCATION_FIELDS = ("engine_speed_kp_per_s", "engine_speed_ki_per_s2", "crank_accel_rad_s2", "engine_accel_max_rad_s2",
                     "crank_overshoot", "spin_down_kp_per_s", "engine_stopped_rad_s", "lock_sync_rad_s",
                     "regen_full_speed_mps", "regen_zero_speed_mps")
A_KP, A_KI, A_CRANK_ACCEL, A_ACCEL_MAX, A_CRANK_OVERSHOOT, A_SPIN_DOWN_KP = 0, 1, 2, 3, 4, 5
A_STOPPED, A_LOCK_SYNC, A_REGEN_FULL, A_REGEN_ZERO = 6, 7, 8, 9
A_J_CARRIER, A_LOCK_RATIO, A_B_COUPLING, A_SPIN_DOWN_ACCEL = 10, 11, 12, 13
N_AK = 14

# ---- AX: allocation state
AX_INTEGRAL, AX_W_REF, AX_HAS_W_REF, AX_LOCK_ENGAGED = 0, 1, 2, 3
AX_LAST1, AX_LAST2, AX_HAS_LAST, AX_PRED1, AX_PRED2, AX_HAS_PRED = 4, 5, 6, 7, 8, 9
N_AX = 10

# ---- out: an allocation (shaft torques N·m as model.Command, the lock, the speed target, wheel, regen, bus)
A_ENGINE_NM, A_MG1_NM, A_MG2_NM, A_BRAKE_NM, A_LOCK, A_W_TARGET, A_WHEEL_NM, A_REGEN_NM, A_BUS_W = 0, 1, 2, 3, 4, 5, 6, 7, 8
N_ALLOC = 9

# ---- DK / DX: driver (DRIVER_FIELDS of DriverParams, then the car's and the loop's facts)
DRIVER_FIELDS = ("kp_per_s", "ki_per_s2", "integral_limit_m", "integral_zone_mps", "stop_speed_mps")
D_KP, D_KI, D_INTEGRAL_LIMIT, D_INTEGRAL_ZONE, D_STOP_SPEED, D_MASS_EQ, D_R, D_DT, D_SPEED_LIMIT = 0, 1, 2, 3, 4, 5, 6, 7, 8
N_DK = 9
DX_INTEGRAL, DX_SAT_HIGH, DX_SAT_LOW = 0, 1, 2
N_DX = 3

# ---- VK: supervisor (SupervisorParams in declaration order, then the plant facts)
(V_START_SPEED, V_STOP_SPEED, V_START_POWER, V_STOP_POWER, V_SOC_START, V_SOC_STOP, V_STRATEGY_SOC_FLOOR,
 V_START_TIMEOUT, V_LOCK_SPEED, V_UNLOCK_SPEED, V_LOCK_MAX_ACCEL, V_LOCK_MAX_TORQUE_FRACTION, V_MAX_POWER_ENTER,
 V_MAX_POWER_EXIT, V_REGEN_ENTER, V_REGEN_EXIT, V_REGEN_MIN_DWELL, V_START_ABORT, V_REVERSE_SPEED, V_MIN_DWELL,
 V_SPEED_RULE, V_FIRING, V_LOCK_RATIO, V_MG2_RATIO) = range(24)
SUPERVISOR_FIELDS = ("engine_start_speed_mps", "engine_stop_speed_mps", "engine_start_power_w", "engine_stop_power_w",
                     "soc_start", "soc_stop", "strategy_soc_floor", "engine_start_timeout_s", "mg1_lock_speed_mps",
                     "mg1_unlock_speed_mps", "mg1_lock_max_accel_mps2", "mg1_lock_max_torque_fraction",
                     "max_power_enter_w", "max_power_exit_w", "regen_enter_torque_nm", "regen_exit_torque_nm",
                     "regen_min_dwell_s", "start_abort_torque_nm", "reverse_speed_mps", "min_dwell_s",
                     "engine_speed_rule")

WANTED_NONE = -1  # Demand.engine_wanted None as an integer (False 0, True 1)


jit_enabled = jit.enabled  # True when these functions run compiled


# =============================================================================== plant facts
@jit.compile_inline
def omega_sun(LK, omega_carrier, omega_ring):
    """Sun (MG1) speed, rad/s, eq. (4): ω3 = ω1(1 + i) − i·ω4."""
    i = LK[L_I]
    return omega_carrier * (1.0 + i) - i * omega_ring


@jit.compile
def engine_max_torque(LK, omega):
    """Full-load brake torque, N·m (Engine.max_torque_nm): 0 outside the running range."""
    if omega < LK[L_E_MIN_RUN] or omega > LK[L_E_MAX_SPEED]:
        return 0.0
    b = int(LK[L_E_FULL])
    n = int(LK[L_E_FULL_N])
    return interp(omega, LK[b:b + n], LK[b + n:b + 2 * n])


@jit.compile_inline
def fuel_power(LK, omega, torque):
    """Fuel chemical power, W, of the fuelled engine at (ω, T) (Engine.fuel_power_w)."""
    return map2(LK, int(LK[L_MAP_FUEL]), omega, torque) * LK[L_E_LHV_G]


@jit.compile
def road_load(LK, speed):
    """Steady road load resisting forward motion, N (Vehicle.road_load_n): rolling + aero + grade."""
    roll = math.copysign(LK[L_V_ROLLING], speed) if speed != 0.0 else 0.0
    return roll + LK[L_V_AERO] * speed * abs(speed) + LK[L_V_GRADE]


@jit.compile_inline
def np_interp(x, T, bx, by, bs, n):
    """``numpy.interp(x, T[bx:bx+n], T[by:by+n])`` for a scalar, with the segment slopes at T[bs:]
    (the arithmetic of ``hybrid_sim.cycles.interp.interp_scalar``)."""
    if x != x:
        return x
    if x < T[bx]:
        return T[by]
    if x > T[bx + n - 1]:
        return T[by + n - 1]
    j = bisect_right(x, T, bx, n) - 1
    if j == n - 1 or T[bx + j] == x:
        return T[by + j]
    slope = T[bs + j]
    y = slope * (x - T[bx + j]) + T[by + j]
    if math.isnan(y):
        y = slope * (x - T[bx + j + 1]) + T[by + j + 1]
        if math.isnan(y) and T[by + j] == T[by + j + 1]:
            y = T[by + j]
    return y


# =============================================================================== limits
@jit.compile
def engine_speed_window(LK, omega_ring):
    """Engine speeds (rad/s) that keep MG1 within its speed limit and the engine in its running range."""
    i = LK[L_I]
    w3 = LK[L_M1 + M_MAX_SPEED] * LK[L_MG1_SPEED_MARGIN]
    lo = (i * omega_ring - w3) / (1.0 + i)
    hi = (i * omega_ring + w3) / (1.0 + i)
    return py_max(lo, LK[L_RUN_MIN]), py_min(hi, LK[L_RUN_MAX])


@jit.compile
def engine_off_speed_floor(LK, omega_ring):
    """Lowest speed, rad/s, of an unfuelled engine that keeps MG1 within its speed limit."""
    i = LK[L_I]
    return py_max(0.0, (i * omega_ring - LK[L_M1 + M_MAX_SPEED] * LK[L_MG1_SPEED_MARGIN]) / (1.0 + i))


ENGINE_OFF_CLEARANCE_RAD_S = 10.0  # an unfuelled engine spun above the floor by this much (assumed)


@jit.compile
def engine_off_speed(LK, omega_ring):
    """Speed, rad/s, at which the allocation holds the unfuelled engine in EV at this ring speed:
    0 where it may stand still, else engine_off_speed_floor + ENGINE_OFF_CLEARANCE_RAD_S (clear of
    MG1's speed limit)."""
    floor = engine_off_speed_floor(LK, omega_ring)
    return floor + ENGINE_OFF_CLEARANCE_RAD_S if floor > 0.0 else 0.0


@jit.compile
def engine_torque_cap(LK, omega_engine, omega_ring):
    """Largest engine torque the engine gives (full load, with margin) and MG1 can react, N·m."""
    m = LK[L_MARGIN]
    lo = machine_limits_nm(LK, L_M1, omega_sun(LK, omega_engine, omega_ring))[0] * m
    return py_min(engine_max_torque(LK, omega_engine) * m, -(1.0 + LK[L_I]) * lo)


@jit.compile
def max_power_point(LK, omega_ring):
    """(speed, torque) of the largest engine power reachable at this ring speed."""
    lo, hi = engine_speed_window(LK, omega_ring)
    if lo > hi:
        w = LK[L_MAX_POWER_OMEGA]
        return w, engine_torque_cap(LK, w, omega_ring)
    best_p, best_w, best_t = 0.0, lo, 0.0
    for k in range(25):
        w = lo + (hi - lo) * k / 24.0
        t = engine_torque_cap(LK, w, omega_ring)
        if t * w > best_p:
            best_p, best_w, best_t = t * w, w, t
    return best_w, best_t


@jit.compile_inline
def mg_limits(LK, block, omega):
    """(min, max) torque of the machine at LK[block:], N·m, with the margin."""
    lo, hi = machine_limits_nm(LK, block, omega)
    m = LK[L_MARGIN]
    return lo * m, hi * m


@jit.compile
def mg_limits_many(LK, block, omegas, lo, hi):
    """mg_limits at every omegas[k] into lo[k], hi[k] (for the allocation's build-time searches)."""
    for k in range(len(omegas)):
        lo[k], hi[k] = mg_limits(LK, block, omegas[k])


@jit.compile
def battery_limits(LK, soc):
    """(min, max) bus power, W, the controller allows, margins applied and tapered at the SOC window's edges."""
    m = LK[L_MARGIN]
    w = LK[L_SOC_TAPER]
    soc_min, soc_max = LK[L_B_SOC_MIN], LK[L_B_SOC_MAX]
    lo, hi = -LK[L_B_P_CHG] * m, LK[L_B_P_DIS] * m
    if w > 0.0:
        lo *= py_min(1.0, py_max(0.0, (soc_max - soc) / w))
        hi *= py_min(1.0, py_max(0.0, (soc - soc_min) / w))
    plo = -LK[L_B_P_CHG] if soc < soc_max else 0.0
    phi = LK[L_B_P_DIS] if soc > soc_min else 0.0
    return py_max(lo, plo), py_min(hi, phi)


@jit.compile
def bus_power(LK, omega_mg1, mg1_nm, omega_mg2, mg2_nm):
    """Battery terminal power, W, for these machine torques (aux load included)."""
    return machine_electric_w(LK, L_M1, omega_mg1, mg1_nm) + machine_electric_w(LK, L_M2, omega_mg2, mg2_nm) + LK[L_B_AUX]


@jit.compile_inline
def _bus_error(LK, fixed, omega_mg2, t, target):
    return fixed + machine_electric_w(LK, L_M2, omega_mg2, t) - target


@jit.compile
def mg2_torque_for_bus_power(LK, target_w, omega_mg1, mg1_nm, omega_mg2, mg2_nm):
    """The MG2 torque nearest ``mg2_nm`` (same sign side) at which the bus power equals ``target_w``."""
    fixed = machine_electric_w(LK, L_M1, omega_mg1, mg1_nm) + LK[L_B_AUX]
    if mg2_nm >= 0.0:
        lo, hi = 0.0, mg2_nm
    else:
        lo, hi = mg2_nm, 0.0
    flo = _bus_error(LK, fixed, omega_mg2, lo, target_w)
    fhi = _bus_error(LK, fixed, omega_mg2, hi, target_w)
    if flo * fhi > 0.0:
        return lo if abs(flo) < abs(fhi) else hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        fm = _bus_error(LK, fixed, omega_mg2, mid, target_w)
        if (fm > 0.0) == (fhi > 0.0):
            hi, fhi = mid, fm
        else:
            lo, flo = mid, fm
    return lo if abs(flo) <= abs(fhi) else hi


# =============================================================================== rule strategy
@jit.compile
def system_bus_power(LK, omega_engine, torque, omega_ring, ring_nm):
    """Bus power, W, of the steady-state split (MG1 reacts the engine, MG2 the rest), or inf."""
    i = LK[L_I]
    k2 = LK[L_K2]
    w3 = omega_sun(LK, omega_engine, omega_ring)
    m3 = -torque / (1.0 + i)
    lo, hi = mg_limits(LK, L_M1, w3)
    if not (lo <= m3 <= hi):
        return math.inf
    m2 = (ring_nm + i * m3) / k2
    w2 = omega_ring * k2
    lo, hi = mg_limits(LK, L_M2, w2)
    if not (lo <= m2 <= hi):
        return math.inf
    return machine_electric_w(LK, L_M1, w3, m3) + machine_electric_w(LK, L_M2, w2, m2) + LK[L_B_AUX]


@jit.compile
def system_cost(LK, s, omega_engine, torque, omega_ring, ring_nm):
    """Equivalent fuel power, W: fuel power + s × bus power of the steady-state split."""
    bus = system_bus_power(LK, omega_engine, torque, omega_ring, ring_nm)
    if torque > 0.0:
        return fuel_power(LK, omega_engine, torque) + s * bus
    return s * bus


@jit.compile
def braking_energy(SK, SX, speed):
    """Energy, J, that a stop from ``speed`` at the deceleration SX_STOP_DECEL asks of the brakes
    (regenerative and friction): the kinetic energy ½·m_eq·v² less the road-load work over the stop,
    ∫ F(u)·u du / a with F = F_0 + B·u + c·u² = (F_0·v²/2 + B·v³/3 + c·v⁴/4) / a (never negative)."""
    v2 = speed * speed
    road = (SK[S_ROAD_FORCE] * v2 * 0.5 + SK[S_ROAD_LINEAR] * v2 * abs(speed) / 3.0
            + SK[S_ROAD_AERO] * v2 * v2 * 0.25) / SX[SX_STOP_DECEL]
    return py_max(0.0, 0.5 * SK[S_MASS_EQ] * v2 - road)


@jit.compile
def next_stop_deceleration(SK, SX, t_s):
    """Set SX_STOP_DECEL to the deceleration of the trace's next stop (the first whose end is after
    ``t_s``); past the last stop, or without a trace, the assumed S_STOP_DECEL."""
    n = int(SK[S_STOPS_N])
    b = int(SK[S_STOPS])
    k = bisect_right(t_s, SK, b, n)
    SX[SX_STOP_DECEL] = SK[b + n + k] if k < n else SK[S_STOP_DECEL]


@jit.compile
def soc_target_at(SK, SX, speed):
    """SOC target at this speed: the target at rest less the stored energy a stop will bring back
    (the learnt share of the stop's braking energy)."""
    return py_max(SK[S_SOC_FLOOR], SK[S_SOC_TARGET] - SX[SX_RECOVERY] * braking_energy(SK, SX, speed) / SK[S_J_PER_SOC])


@jit.compile
def learn_recovery(SK, SX, speed, soc, wheel_power):
    """Learn the share of the braking energy a braking brings back (stored gained / the braking
    energy the model gives for its speeds, braking_energy(v0) − braking_energy(v1))."""
    j = SK[S_J_PER_SOC]
    e_brake = braking_energy(SK, SX, speed)
    if wheel_power < 0.0 and speed > 0.5:
        if SX[SX_HAS_BRAKING] == 0.0:
            SX[SX_BRAKING_E], SX[SX_BRAKING_SOC] = SX[SX_LAST_E], SX[SX_LAST_SOC]
            SX[SX_HAS_BRAKING] = 1.0
    elif SX[SX_HAS_BRAKING] != 0.0:
        e0, soc0 = SX[SX_BRAKING_E], SX[SX_BRAKING_SOC]
        SX[SX_HAS_BRAKING] = 0.0
        lost = e0 - e_brake
        if lost > 0.02 * j:
            share = py_min(1.0, py_max(0.0, (soc - soc0) * j / lost))
            SX[SX_RECOVERY] += SK[S_LEARNING_RATE] * (share - SX[SX_RECOVERY])
    SX[SX_LAST_E], SX[SX_LAST_SOC] = e_brake, soc


@jit.compile
def charge_power(SK, SX, soc, speed):
    """Battery charge power asked of the engine, W (negative = discharge allowed): proportional-integral
    on the SOC error, gain × (error + ∫error dt / integral time), limited to ±S_CHARGE_MAX."""
    c = SK[S_CHARGE_MAX]
    error = soc_target_at(SK, SX, speed) - soc
    return py_min(c, py_max(-c, SK[S_SOC_GAIN] * (error + SX[SX_INTEGRAL] / SK[S_INTEGRAL_TIME])))


@jit.compile
def integrate_soc_error(SK, SX, soc, speed):
    """Advance the SOC controller's integral by one period; held where its share alone would
    exceed the charge-power limit (no wind-up over a long electric stretch)."""
    bound = SK[S_CHARGE_MAX] / SK[S_SOC_GAIN] * SK[S_INTEGRAL_TIME]
    SX[SX_INTEGRAL] = py_min(bound, py_max(-bound, SX[SX_INTEGRAL] + (soc_target_at(SK, SX, speed) - soc) * SK[S_DT]))


@jit.compile
def rule_power_request(LK, SK, SX, t_s, speed, soc, wheel_power):
    """The power request the supervisor reads (engine on/off, maximum power, the MG1 lock), W: the
    wheel power with the electric path's margin and the aux load, plus the start power × the SOC
    error / (target − the low-SOC start), held within ±S_CHARGE_MAX (docs/control.md, "Energy
    management"). The engine's own request (the SOC controller's charge power in place of that
    term) is kept in SX_REQUEST for the set point."""
    next_stop_deceleration(SK, SX, t_s)
    learn_recovery(SK, SX, speed, soc, wheel_power)
    integrate_soc_error(SK, SX, soc, speed)
    drive = py_max(wheel_power, 0.0) * (1.0 + SK[S_LOSS]) + LK[L_B_AUX]
    SX[SX_REQUEST] = drive + charge_power(SK, SX, soc, speed)
    target = soc_target_at(SK, SX, speed)
    c = SK[S_CHARGE_MAX]
    return drive + py_min(c, py_max(-c, SK[S_START_POWER] * (target - soc) / py_max(0.01, target - SK[S_SOC_START])))


@jit.compile
def line_speed(LK, SK, power):
    """Engine speed, rad/s, of the engine-alone best-efficiency line at this power."""
    pw = py_min(py_max(power, 0.0), LK[L_MAX_POWER_W])
    b = int(SK[S_LINE])
    n = int(SK[S_LINE_N])
    return np_interp(pw, SK, b, b + n, b + 2 * n, n)


@jit.compile
def system_speed(LK, SK, power, omega_ring, ring_nm):
    """The engine speed in MG1's window delivering ``power`` at the least equivalent fuel power."""
    lo, hi = engine_speed_window(LK, omega_ring)
    w_line = line_speed(LK, SK, power)
    if lo > hi:
        return w_line
    s = SK[S_EQUIVALENCE]
    w_line_in = py_min(py_max(w_line, lo), hi)
    best_w, best_c = w_line_in, math.inf
    n = 16
    for k in range(n + 1):
        w = w_line_in if k == n else lo + (hi - lo) * k / (n - 1)
        t = power / w
        if t > engine_torque_cap(LK, w, omega_ring):
            continue
        c = system_cost(LK, s, w, t, omega_ring, ring_nm)
        if c < best_c:
            best_c, best_w = c, w
    return best_w


@jit.compile
def filtered_power(LK, SK, SX, request, wheel_power, soc, entered):
    """The low-pass filtered engine power, W, never above the wheels plus what the battery may absorb."""
    p_min = SK[S_MIN_POWER]
    p_req = py_max(request, p_min)
    if entered and SX[SX_HAS_P_ENGINE] == 0.0:
        SX[SX_P_ENGINE], SX[SX_HAS_P_ENGINE] = p_min, 1.0
    prev = p_req if SX[SX_HAS_P_ENGINE] == 0.0 else SX[SX_P_ENGINE]
    tau = SK[S_TAU_UP] if p_req > prev else SK[S_TAU_DOWN]
    k = py_min(1.0, SK[S_DT] / tau) if tau > 0 else 1.0
    pe = prev + k * (p_req - prev)
    blo, _ = battery_limits(LK, soc)
    SX[SX_P_ENGINE] = py_min(pe, py_max(py_max(wheel_power, 0.0) + 0.5 * (-blo), 0.0))
    SX[SX_HAS_P_ENGINE] = 1.0
    return SX[SX_P_ENGINE]


@jit.compile
def capped(LK, omega, power, omega_ring):
    """(speed, torque): speed kept in MG1's window, torque = power / speed capped to what MG1 reacts."""
    lo, hi = engine_speed_window(LK, omega_ring)
    w = py_min(py_max(omega, lo), hi) if lo <= hi else omega
    t = py_max(power, 0.0) / w if w > 0.0 else 0.0
    return w, py_min(t, engine_torque_cap(LK, w, omega_ring))


@jit.compile
def rule_reset(SX):
    """Forget the engine power filter and the speed choice (engine off)."""
    SX[SX_HAS_P_ENGINE] = 0.0
    SX[SX_HAS_OMEGA] = 0.0
    SX[SX_AGE] = math.inf


@jit.compile
def rule_setpoint(LK, SK, SX, regime, omega_mg2, omega_engine, soc, wheel_nm, wheel_power, entered):
    """The rule strategy's engine set point (speed rad/s, torque N·m) for an engine-on regime."""
    i = LK[L_I]
    omega_ring = omega_mg2 / LK[L_K2]
    if regime == R_MAX_POWER:
        filtered_power(LK, SK, SX, SX[SX_REQUEST], wheel_power, soc, entered)
        return max_power_point(LK, omega_ring)
    pe = filtered_power(LK, SK, SX, SX[SX_REQUEST], wheel_power, soc, entered)
    if regime == R_MG1_LOCKED:
        w_lock = i / (1.0 + i) * omega_ring
        return w_lock, py_max(pe, 0.0) / py_max(omega_engine, 1.0)
    SX[SX_AGE] += SK[S_DT]
    ring_nm = wheel_nm / LK[L_IT]
    if entered or SX[SX_HAS_OMEGA] == 0.0 or SX[SX_AGE] >= SK[S_PERIOD] - 1e-9:
        SX[SX_OMEGA] = system_speed(LK, SK, pe, omega_ring, ring_nm)
        SX[SX_HAS_OMEGA] = 1.0
        SX[SX_AGE] = 0.0
    return capped(LK, SX[SX_OMEGA], pe, omega_ring)


# =============================================================================== driver
@jit.compile
def driver_governed(DK, target, ref, ref_accel):
    """(target, ref, ref accel) capped at the vehicle's top speed (the speed governor)."""
    lim = DK[D_SPEED_LIMIT]
    if target > lim:
        target = lim
    if ref >= lim:
        ref, ref_accel = lim, 0.0
    return target, ref, ref_accel


@jit.compile
def driver_law(DK, DX, speed, target, ref, ref_accel, road_n):
    """Feedforward + PI with conditional integration; ``road_n`` = the road load at ``ref``.

    Returns (wheel torque N·m, feedforward N·m, hold). At rest with a zero target: hold (0, 0, True)."""
    if ref == 0.0 and target == 0.0 and abs(speed) < DK[D_STOP_SPEED]:
        DX[DX_INTEGRAL] = 0.0
        DX[DX_SAT_HIGH] = 0.0
        DX[DX_SAT_LOW] = 0.0
        return 0.0, 0.0, True
    err = ref - speed
    if abs(err) < DK[D_INTEGRAL_ZONE] and not ((err > 0.0 and DX[DX_SAT_HIGH] != 0.0) or (err < 0.0 and DX[DX_SAT_LOW] != 0.0)):
        DX[DX_INTEGRAL] += err * DK[D_DT]
        lim = DK[D_INTEGRAL_LIMIT]
        DX[DX_INTEGRAL] = py_min(lim, py_max(-lim, DX[DX_INTEGRAL]))
    m = DK[D_MASS_EQ]
    ff_force = m * ref_accel + road_n
    fb_force = m * (DK[D_KP] * err + DK[D_KI] * DX[DX_INTEGRAL])
    ff_nm = ff_force * DK[D_R]
    return ff_nm + fb_force * DK[D_R], ff_nm, False


# =============================================================================== supervisor
@jit.compile_inline
def _engine_on(regime):
    return regime == R_POWER_SPLIT or regime == R_MG1_LOCKED or regime == R_MAX_POWER


@jit.compile
def engine_needed(VK, speed, soc, power_request, wanted, engine_on):
    """Start (engine off) / keep running (engine on) conditions, with hysteresis; ``wanted`` is the
    strategy's decision (WANTED_NONE, 0 or 1). The speed thresholds apply with V_SPEED_RULE only."""
    if wanted != WANTED_NONE:
        return wanted == 1 or soc < VK[V_STRATEGY_SOC_FLOOR]
    speed_rule = VK[V_SPEED_RULE] != 0.0
    if engine_on:
        return (speed_rule and speed >= VK[V_STOP_SPEED]) or power_request >= VK[V_STOP_POWER] or soc < VK[V_SOC_STOP]
    return (speed_rule and speed > VK[V_START_SPEED]) or power_request > VK[V_START_POWER] or soc < VK[V_SOC_START]


@jit.compile
def lock_ok(VK, speed, omega_mg2, ref_accel, power_request, t_max_at_lock, locked):
    """The MG1 lock may be (stay) engaged; ``t_max_at_lock`` = full-load torque at the lock's engine speed."""
    if speed < (VK[V_UNLOCK_SPEED] if locked else VK[V_LOCK_SPEED]):
        return False
    if abs(ref_accel) > VK[V_LOCK_MAX_ACCEL] * (2.0 if locked else 1.0):
        return False
    omega_e = omega_mg2 / VK[V_MG2_RATIO] * VK[V_LOCK_RATIO]
    if omega_e <= 0.0:
        return False
    t_req = py_max(0.0, power_request) / omega_e
    return t_req <= VK[V_LOCK_MAX_TORQUE_FRACTION] * t_max_at_lock


@jit.compile
def next_regime(VK, current, speed, omega_engine, omega_mg2, soc, target_speed, ref_accel, wheel_nm,
                power_request, full_demand, wanted, t_max_at_lock, dwell_s):
    """The regime code for the next control period: a pure function (docs/control.md, "Supervisor")."""
    dwell_ok = dwell_s >= VK[V_MIN_DWELL]
    v = speed
    braking = wheel_nm < VK[V_REGEN_ENTER] and v > 0.0
    propelling = wheel_nm > VK[V_REGEN_EXIT]
    engine_spinning = omega_engine >= VK[V_FIRING]

    if target_speed < VK[V_REVERSE_SPEED] or (current == R_REVERSE and (v < -0.05 or target_speed < 0.0)):
        return R_REVERSE
    if current == R_REVERSE:
        return R_EV_LAUNCH

    if current == R_ENGINE_START:
        if wheel_nm < VK[V_START_ABORT] and v > 0.0:
            return R_REGEN_BRAKING
        if engine_spinning:
            return R_MAX_POWER if full_demand or power_request > VK[V_MAX_POWER_ENTER] else R_POWER_SPLIT
        if dwell_s >= VK[V_START_TIMEOUT]:
            return R_EV_LAUNCH
        return R_ENGINE_START

    if _engine_on(current):
        if braking:
            return R_REGEN_BRAKING
        if not engine_needed(VK, v, soc, power_request, wanted, True) and dwell_ok:
            return R_EV_LAUNCH
        if current == R_MAX_POWER:
            if full_demand or power_request >= VK[V_MAX_POWER_EXIT] or not dwell_ok:
                return R_MAX_POWER
            return R_POWER_SPLIT
        if full_demand or power_request > VK[V_MAX_POWER_ENTER]:
            return R_MAX_POWER
        if current == R_MG1_LOCKED:
            if lock_ok(VK, v, omega_mg2, ref_accel, power_request, t_max_at_lock, True) or not dwell_ok:
                return R_MG1_LOCKED
            return R_POWER_SPLIT
        if dwell_ok and lock_ok(VK, v, omega_mg2, ref_accel, power_request, t_max_at_lock, False):
            return R_MG1_LOCKED
        return R_POWER_SPLIT

    if current == R_REGEN_BRAKING:
        if not propelling or (dwell_s < VK[V_REGEN_MIN_DWELL] and v > 0.5):
            return R_REGEN_BRAKING if v > 0.0 or target_speed > 0.0 else R_EV_LAUNCH
        if engine_needed(VK, v, soc, power_request, wanted, engine_spinning):
            return R_POWER_SPLIT if engine_spinning else R_ENGINE_START
        return R_EV_LAUNCH

    if braking and v > 0.5:
        return R_REGEN_BRAKING
    if (dwell_ok or full_demand) and engine_needed(VK, v, soc, power_request, wanted, False) and not braking:
        return R_ENGINE_START
    return R_EV_LAUNCH


# =============================================================================== allocation
@jit.compile
def alloc_reset_loop(AX):
    """Reset the carrier speed loop (integral and reference)."""
    AX[AX_INTEGRAL] = 0.0
    AX[AX_HAS_W_REF] = 0.0


@jit.compile
def alloc_predict(AX, omega_mg1, omega_mg2):
    """Remember the machine speeds and extrapolate them one period ahead."""
    if AX[AX_HAS_LAST] == 0.0:
        AX[AX_PRED1], AX[AX_PRED2] = omega_mg1, omega_mg2
    else:
        AX[AX_PRED1], AX[AX_PRED2] = 2.0 * omega_mg1 - AX[AX_LAST1], 2.0 * omega_mg2 - AX[AX_LAST2]
    AX[AX_HAS_PRED] = 1.0
    AX[AX_LAST1], AX[AX_LAST2] = omega_mg1, omega_mg2
    AX[AX_HAS_LAST] = 1.0


@jit.compile
def _reference(AK, AX, target, w_e, lo, hi, dt):
    """Engine speed reference ramped toward ``target`` and kept in MG1's window; (reference, rate)."""
    a = AK[A_ACCEL_MAX]
    old = w_e if AX[AX_HAS_W_REF] == 0.0 else AX[AX_W_REF]
    new = old + py_min(a * dt, py_max(-a * dt, target - old))
    if lo <= hi:
        new = py_min(py_max(new, lo), hi)
    AX[AX_W_REF] = new
    AX[AX_HAS_W_REF] = 1.0
    return new, (new - old) / dt


@jit.compile
def _speed_loop(AK, AX, target, omega, dt, integrate):
    e = target - omega
    if integrate:
        AX[AX_INTEGRAL] += e * dt
        lim = 200.0 / py_max(AK[A_KI], 1e-9)
        AX[AX_INTEGRAL] = py_min(lim, py_max(-lim, AX[AX_INTEGRAL]))
    return AK[A_J_CARRIER] * (AK[A_KP] * e + AK[A_KI] * AX[AX_INTEGRAL])


@jit.compile
def _period_limits(LK, block, omega, has_pred, predicted):
    """Torque limits valid over the coming period: at the present and the predicted speed."""
    lo, hi = mg_limits(LK, block, omega)
    if has_pred:
        lo2, hi2 = mg_limits(LK, block, predicted)
        lo, hi = py_max(lo, lo2), py_min(hi, hi2)
        if lo > hi:
            lo = hi = 0.0
    return lo, hi


@jit.compile
def _mg1(LK, AX, omega_mg1, m3):
    lo, hi = _period_limits(LK, L_M1, omega_mg1, AX[AX_HAS_PRED] != 0.0, AX[AX_PRED1])
    c = py_min(hi, py_max(lo, m3))
    return c, c != m3


@jit.compile
def _mg2_and_battery(LK, AX, omega_mg1, omega_mg2, soc, m3, m4_ring):
    """MG2 shaft torque from the wanted ring torque within MG2 and battery limits (at the present
    speeds and at those predicted for the end of the period); the bus power at the present speeds
    (computed again only if MG2's torque changed after it was computed there)."""
    has_pred = AX[AX_HAS_PRED] != 0.0
    lo, hi = _period_limits(LK, L_M2, omega_mg2, has_pred, AX[AX_PRED2])
    m2 = py_min(hi, py_max(lo, m4_ring / LK[L_K2]))
    blo, bhi = battery_limits(LK, soc)
    bus, stale = 0.0, True
    for which in range(2):
        present = which == 0 or not has_pred
        if present:
            w1, w2 = omega_mg1, omega_mg2
        else:
            w1, w2 = AX[AX_PRED1], AX[AX_PRED2]
        b = bus_power(LK, w1, m3, w2, m2)
        if present:
            bus, stale = b, False
        if b > bhi or b < blo:
            m2 = mg2_torque_for_bus_power(LK, bhi if b > bhi else blo, w1, m3, w2, m2)
            stale = True
    if stale:
        bus = bus_power(LK, omega_mg1, m3, omega_mg2, m2)
    return m2, bus


@jit.compile
def _fit_battery(LK, AX, omega_mg1, omega_mg2, soc, m3, t_ring):
    """(m3, m2, bus): MG2 within limits and the battery; MG1 scaled toward 0 (bisection) if it
    alone still drives the bus beyond the battery's limits."""
    i = LK[L_I]
    m2, bus = _mg2_and_battery(LK, AX, omega_mg1, omega_mg2, soc, m3, t_ring + i * m3)
    blo, bhi = battery_limits(LK, soc)
    blo, bhi = blo - 1.0, bhi + 1.0
    if blo <= bus <= bhi or m3 == 0.0:
        return m3, m2, bus
    lo, hi = 0.0, 1.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        _, b = _mg2_and_battery(LK, AX, omega_mg1, omega_mg2, soc, m3 * mid, t_ring + i * m3 * mid)
        if blo <= b <= bhi:
            lo = mid
        else:
            hi = mid
    m3 *= lo
    m2, bus = _mg2_and_battery(LK, AX, omega_mg1, omega_mg2, soc, m3, t_ring + i * m3)
    return m3, m2, bus


@jit.compile
def regen_fade(AK, speed):
    """Share of the braking MG2 may regenerate at this speed (friction takes over when slow)."""
    s = abs(speed)
    if s >= AK[A_REGEN_FULL]:
        return 1.0
    if s <= AK[A_REGEN_ZERO]:
        return 0.0
    return (s - AK[A_REGEN_ZERO]) / (AK[A_REGEN_FULL] - AK[A_REGEN_ZERO])


@jit.compile
def _write(out, engine_nm, mg1_nm, mg2_nm, brake_nm, lock, w_target, wheel_nm, regen_nm, bus_w):
    out[A_ENGINE_NM], out[A_MG1_NM], out[A_MG2_NM], out[A_BRAKE_NM] = engine_nm, mg1_nm, mg2_nm, brake_nm
    out[A_LOCK] = 1.0 if lock else 0.0
    out[A_W_TARGET], out[A_WHEEL_NM], out[A_REGEN_NM], out[A_BUS_W] = w_target, wheel_nm, regen_nm, bus_w


@jit.compile
def alloc_electric(LK, AK, AX, regime, obs, wheel_nm, hold, hold_brake_nm, dt, out):
    """EV_LAUNCH, REGEN_BRAKING, REVERSE: the engine unfuelled (pulled down by MG1, or held at the
    engine-off speed), MG2 propels or regenerates, friction brakes blend in beyond its limits, at low
    speed and to hold the car at rest."""
    i, k2, it = LK[L_I], LK[L_K2], LK[L_IT]
    omega_ring = obs[O_W_MG2] / k2
    floor = engine_off_speed(LK, omega_ring)
    m3 = 0.0
    ring_inertial = 0.0  # −B·α: the ring torque that holds the ring while the carrier accelerates at α (eq. 32)
    w_e = obs[O_W_ENGINE]
    if floor > 0.0 or w_e > AK[A_STOPPED]:
        target = floor
        stopping = floor == 0.0
        gain = AK[A_SPIN_DOWN_KP] if stopping else AK[A_KP]
        j = AK[A_J_CARRIER]
        q1 = j * gain * (target - w_e)
        q_max = j * (AK[A_SPIN_DOWN_ACCEL] if stopping else AK[A_ACCEL_MAX])
        q1 = py_min(q_max, py_max(-q_max, q1))
        friction = engine_friction_nm(LK, L_E_C0, w_e)
        m3, _ = _mg1(LK, AX, obs[O_W_MG1], (q1 + friction) / (1.0 + i))
        ring_inertial = -AK[A_B_COUPLING] * ((1.0 + i) * m3 - friction) / j
    else:
        alloc_reset_loop(AX)
    t_ring = wheel_nm / it + ring_inertial
    brake = 0.0
    regen = 0.0
    v = obs[O_SPEED]
    forward = regime != R_REVERSE
    if hold:
        brake = hold_brake_nm
        t_ring = 0.0
    elif forward and wheel_nm < 0.0:
        lo, _ = mg_limits(LK, L_M2, obs[O_W_MG2])
        t_ring = py_max(t_ring, lo * k2 * regen_fade(AK, v))
    elif not forward and wheel_nm > 0.0 and v < 0.0:
        _, hi = mg_limits(LK, L_M2, obs[O_W_MG2])
        t_ring = py_min(t_ring, hi * k2 * regen_fade(AK, v))
    m3, m2, bus = _fit_battery(LK, AX, obs[O_W_MG1], obs[O_W_MG2], obs[O_SOC], m3, t_ring)
    ring_out = m2 * k2 - i * m3 - ring_inertial
    delivered = ring_out * it
    max_brake = LK[L_V_MAX_BRAKE]
    if not hold:
        if forward and wheel_nm < 0.0:
            regen = py_max(0.0, -delivered)
            brake = py_min(max_brake, py_max(0.0, delivered - wheel_nm))
        elif not forward and wheel_nm > 0.0 and v < 0.0:
            regen = py_max(0.0, delivered)
            brake = py_min(max_brake, py_max(0.0, wheel_nm - delivered))
    wheel_out = delivered - brake if (forward or v >= 0.0) else delivered + brake
    _write(out, 0.0, m3, m2, brake, False, floor, wheel_out, regen, bus)


@jit.compile
def alloc_engine_start(LK, AK, AX, obs, wheel_nm, hold, hold_brake_nm, dt, out):
    """ENGINE_START: MG1 cranks the unfuelled engine, MG2 keeps propelling and compensates MG1's
    reaction on the ring (the battery check at the sun speed the crank reaches by the period's end)."""
    i, k2, it = LK[L_I], LK[L_K2], LK[L_IT]
    w_e = obs[O_W_ENGINE]
    target = LK[L_E_FIRING] * AK[A_CRANK_OVERSHOOT]
    j = AK[A_J_CARRIER]
    ca = AK[A_CRANK_ACCEL]
    q1 = j * py_min(ca, py_max(-ca, 20.0 * (target - w_e)))
    resist = engine_friction_nm(LK, L_E_C0, w_e) + (LK[L_E_HOLD_CAP] if w_e < 1.0 else 0.0)
    m3, _ = _mg1(LK, AX, obs[O_W_MG1], (q1 + resist) / (1.0 + i))
    ring_inertial = 0.0 if hold else -AK[A_B_COUPLING] * py_max(0.0, (1.0 + i) * m3 - resist) / j  # −B·α (eq. 32)
    t_ring = 0.0 if hold else wheel_nm / it + ring_inertial
    if AX[AX_HAS_PRED] != 0.0:
        AX[AX_PRED1] = obs[O_W_MG1] + 2.0 * (1.0 + i) * ca * dt
    m3, m2, bus = _fit_battery(LK, AX, obs[O_W_MG1], obs[O_W_MG2], obs[O_SOC], m3, t_ring)
    delivered = (m2 * k2 - i * m3 - ring_inertial) * it
    max_brake = LK[L_V_MAX_BRAKE]
    if hold:
        brake = hold_brake_nm
    else:
        brake = py_min(max_brake, py_max(0.0, delivered - wheel_nm)) if wheel_nm < 0.0 else 0.0
    _write(out, 0.0, m3, m2, brake, False, target, delivered - brake, 0.0, bus)


@jit.compile
def alloc_engine_on(LK, AK, AX, regime, obs, wheel_nm, sp_speed, sp_torque, hold, hold_brake_nm, dt, out):
    """POWER_SPLIT, MAX_POWER and MG1_LOCKED: the engine at the set point,
    capped; MG1 reacts it and sets the engine speed (or is locked), MG2 fills the rest."""
    i, k2, it = LK[L_I], LK[L_K2], LK[L_IT]
    j = AK[A_J_CARRIER]
    lock_ratio = AK[A_LOCK_RATIO]
    omega_ring = obs[O_W_MG2] / k2
    w_e = obs[O_W_ENGINE]
    soc = obs[O_SOC]
    fired = w_e >= LK[L_E_FIRING]
    t_full = engine_max_torque(LK, w_e) * LK[L_MARGIN]
    t_ring = 0.0 if hold else wheel_nm / it
    lock = False
    w_t, t_e = sp_speed, py_max(sp_torque, 0.0)
    if regime == R_MG1_LOCKED:
        w_t = lock_ratio * omega_ring
        if AX[AX_LOCK_ENGAGED] != 0.0 or abs(obs[O_W_MG1]) < AK[A_LOCK_SYNC]:
            AX[AX_LOCK_ENGAGED] = 1.0
            lock = True
        t_e = py_min(t_e, t_full)
    if regime != R_MG1_LOCKED:
        AX[AX_LOCK_ENGAGED] = 0.0
    if fired:
        t_e = py_min(t_e, t_full)
        if not lock:
            t_e = py_min(t_e, engine_torque_cap(LK, w_e, omega_ring))
    t_e_eff = t_e if fired else 0.0
    blo, bhi = battery_limits(LK, soc)
    battery_limited = False
    w_ref = 0.0
    dw_ref = 0.0
    q1 = 0.0
    m3_want = 0.0
    clipped = False
    if not lock:
        lo_w, hi_w = engine_speed_window(LK, omega_ring)
        w_ref, dw_ref = _reference(AK, AX, w_t, w_e, lo_w, hi_w, dt)
        q1 = j * dw_ref + _speed_loop(AK, AX, w_ref, w_e, dt, False)
        q_max = j * 2.0 * AK[A_ACCEL_MAX]
        q1 = py_min(q_max, py_max(-q_max, q1))
        w_hi = (i * omega_ring + LK[L_M1 + M_MAX_SPEED] * 0.985) / (1.0 + i)
        if w_e > w_hi:
            q1 = py_min(q1, -j * AK[A_ACCEL_MAX])
    ring_inertial = 0.0 if hold or lock else -AK[A_B_COUPLING] * dw_ref  # −B·α at the reference's rate (eq. 32)
    t_ring += ring_inertial
    m3 = 0.0
    m2 = 0.0
    bus = 0.0
    for _ in range(4):
        if lock:
            m3 = 0.0
            m4_ring = t_ring - t_e_eff * lock_ratio
            alloc_reset_loop(AX)
        else:
            m3_want = (q1 - t_e_eff) / (1.0 + i)
            m3, clipped = _mg1(LK, AX, obs[O_W_MG1], m3_want)
            if clipped and m3_want < m3 and fired:
                t_e_eff = t_e = py_max(0.0, py_min(t_e_eff, q1 - (1.0 + i) * m3))
            m4_ring = t_ring + i * m3
        m2, bus = _mg2_and_battery(LK, AX, obs[O_W_MG1], obs[O_W_MG2], soc, m3, m4_ring)
        if blo * 0.999 <= bus <= bhi * 1.001 + 1e-6 or w_e <= 0.0:
            break
        if not lock and m3 != 0.0:
            m3, m2, bus = _fit_battery(LK, AX, obs[O_W_MG1], obs[O_W_MG2], soc, m3, t_ring)
            m4_ring = t_ring + i * m3
            t_e_eff = t_e = py_max(0.0, py_min(t_e_eff, q1 - (1.0 + i) * m3))
            battery_limited = True
            break
        if bus < blo:
            t_e_eff = py_max(0.0, t_e_eff - (blo - bus) / w_e)
        else:
            t_e_eff = py_min(t_full if fired else 0.0, t_e_eff + (bus - bhi) / w_e)
        t_e = t_e_eff
    if not lock:
        e = w_ref - w_e
        if not battery_limited and (not clipped or (e > 0.0) != (m3_want > m3)):
            _speed_loop(AK, AX, w_ref, w_e, dt, True)
    ring_out = m2 * k2 + (t_e_eff * lock_ratio if lock else -i * m3) - ring_inertial
    delivered = ring_out * it
    max_brake = LK[L_V_MAX_BRAKE]
    if hold:
        brake = hold_brake_nm
    else:
        brake = py_min(max_brake, py_max(0.0, delivered - wheel_nm)) if wheel_nm < 0.0 else 0.0
    _write(out, t_e, m3, m2, brake, lock, w_t, delivered - brake, 0.0, bus)


# =============================================================================== the controller
# ---- CK: the controller's own constants; CX: its state
C_R, C_FULL_DEMAND, C_HOLD_BRAKE, C_DT, C_DURATION = 0, 1, 2, 3, 4
N_CK = 5
CX_REGIME, CX_ENTERED, CX_HAS_ENTERED = 0, 1, 2
N_CX = 3
# ---- co: what the controller decided (control.controller.ControllerOutput), after the allocation in ``alloc``
(CO_REGIME, CO_TARGET, CO_WHEEL_DEMAND, CO_POWER_REQUEST, CO_DONE, CO_WHEEL_NM, CO_HOLD, CO_REF_ACCEL,
 CO_WHEEL_POWER) = range(9)
N_CO = 9


@jit.compile
def control_begin(LK, DK, DX, CK, CX, obs, target, ref, ref_accel, co):
    """The driver's demand at obs[O_T] from the trace (target at t, reference and its slope at t +
    lookahead), with the full-demand pedal; into co (target, wheel torque, hold, ref accel, wheel power)."""
    t = obs[O_T]
    if CX[CX_HAS_ENTERED] == 0.0:
        CX[CX_ENTERED] = t
        CX[CX_HAS_ENTERED] = 1.0
    speed = obs[O_SPEED]
    target, ref, ref_accel = driver_governed(DK, target, ref, ref_accel)
    wheel_nm, _, hold = driver_law(DK, DX, speed, target, ref, ref_accel, road_load(LK, ref))
    if hold:
        ref_accel = 0.0
    if CK[C_FULL_DEMAND] != 0.0 and ref > speed + 0.5 and not hold:
        wheel_nm = 1e5
    co[CO_TARGET] = target
    co[CO_WHEEL_NM] = wheel_nm
    co[CO_HOLD] = 1.0 if hold else 0.0
    co[CO_REF_ACCEL] = ref_accel
    co[CO_WHEEL_POWER] = wheel_nm * speed / CK[C_R]
    return CK[C_FULL_DEMAND] != 0.0 and ref > speed + 0.5  # full demand


@jit.compile
def control_regime(LK, AX, VK, CX, obs, co, full_demand, power_request, wanted):
    """The supervisor's regime for this period (and its bookkeeping: entry time, the speed loop reset
    on a change); returns (regime code, changed)."""
    t = obs[O_T]
    current = int(CX[CX_REGIME])
    omega_lock = obs[O_W_MG2] / VK[V_MG2_RATIO] * VK[V_LOCK_RATIO]
    new = next_regime(VK, current, obs[O_SPEED], obs[O_W_ENGINE], obs[O_W_MG2], obs[O_SOC], co[CO_TARGET],
                      co[CO_REF_ACCEL], co[CO_WHEEL_NM], power_request, full_demand, wanted,
                      engine_max_torque(LK, omega_lock), t - CX[CX_ENTERED])
    changed = new != current
    if changed:
        CX[CX_REGIME] = new
        CX[CX_ENTERED] = t
        alloc_reset_loop(AX)
    co[CO_REGIME] = new
    co[CO_POWER_REQUEST] = power_request
    alloc_predict(AX, obs[O_W_MG1], obs[O_W_MG2])
    return new, changed


@jit.compile
def control_end(AX, DX, CK, obs, co, regime, alloc):
    """Tell the driver what could not be delivered; the published wheel demand and the end of the cycle."""
    if regime != R_MG1_LOCKED:
        AX[AX_LOCK_ENGAGED] = 0.0
    tol = 1.0
    wheel_nm = co[CO_WHEEL_NM]
    delivered = alloc[A_WHEEL_NM]
    DX[DX_SAT_HIGH] = 1.0 if (wheel_nm > 0.0 and delivered < wheel_nm - tol) else 0.0
    DX[DX_SAT_LOW] = 1.0 if (wheel_nm < 0.0 and delivered > wheel_nm + tol) else 0.0
    co[CO_WHEEL_DEMAND] = py_min(wheel_nm, 1e5)
    co[CO_DONE] = 1.0 if obs[O_T] >= CK[C_DURATION] - 1e-9 else 0.0


# =============================================================================== A-ECMS
# ---- EK: the ECMS tables (control.tables, control.ecms); grid tables at T_* offsets hold
# x0, dx, nx, y0, dy, ny, then the nx·ny values (row-major, x outer)
E_N_SPEED, E_N_TORQUE, E_FRAC, E_FUEL, E_MG1_POWER, E_MG2_POWER, E_MG2_LIM, E_MG2_LIM_N = 0, 1, 2, 3, 4, 5, 6, 7
E_SOC_GAIN, E_SWITCH_MARGIN, E_START_COST = 8, 9, 10
E_OCV, E_OCV_N, E_R_DIS, E_R_CHG = 11, 12, 13, 14  # battery: OCV(SOC) table (socs, volts, slopes), R
# the preview: the cycle's trace (times, speeds, slopes) at E_PREVIEW, its length, the horizon and
# the spacing of its samples (s), the equivalent mass (kg), the wheel radius (m), the cap on a
# sample's margin (W); E_START_COST is the battery energy of one engine start (J), E_MIN_RUN the
# supervisor's minimum dwell (s)
E_PREVIEW, E_PREVIEW_N, E_PREVIEW_S, E_PREVIEW_STEP, E_MASS_EQ, E_R_WHEEL, E_MARGIN_CAP = 15, 16, 17, 18, 19, 20, 21
E_MIN_RUN = 22
E_SOC_INTEGRAL_TIME = 23  # integral time of the equivalence factor's SOC feedback, s (0: proportional only)
E_SOC_INTEGRAL_CAP = 24   # bound on the integral's share, ∫e dt / T_i, in units of SOC
# the SOC plan (ecms_plan): offset of its SOC change from the start at the trace's samples, then the
# segments' slopes (0: no plan, the rule strategy's SOC target); the nominal equivalence factor s0
# (the plan's when there is one); the battery's charge capacity, C
E_PLAN, E_S0, E_CAPACITY = 25, 26, 27
N_EK = 28
# ---- EX: the ECMS state (the last decision and its age; the margins, W, that keep a running
# engine on and that start a stopped one)
EX_ON, EX_W, EX_T, EX_MARGIN, EX_AGE, EX_START_MARGIN = 0, 1, 2, 3, 4, 5
EX_INTEGRAL = 6  # ∫ (SOC_target(v) − SOC) dt, s
N_EX = 7


@jit.compile_inline
def _clip(x, lo, hi):
    """numpy.clip of a scalar (NaN propagates)."""
    if x != x:
        return x
    return py_min(py_max(x, lo), hi)


@jit.compile
def grid_table(EK, b, x, y):
    """Bilinear interpolation of the grid table at EK[b:] (the arithmetic of control.tables.GridTable)."""
    x0, dx, nx, y0, dy, ny = EK[b], EK[b + 1], EK[b + 2], EK[b + 3], EK[b + 4], EK[b + 5]
    u = _clip((x - x0) / dx, 0.0, nx - 1.000001)
    v = _clip((y - y0) / dy, 0.0, ny - 1.000001)
    i, j = int(u), int(v)
    fu, fv = u - i, v - j
    n = int(ny)
    base = b + 6
    t00, t01 = EK[base + i * n + j], EK[base + i * n + j + 1]
    t10, t11 = EK[base + (i + 1) * n + j], EK[base + (i + 1) * n + j + 1]
    return (t00 * (1.0 - fv) + t01 * fv) * (1.0 - fu) + (t10 * (1.0 - fv) + t11 * fv) * fu


@jit.compile
def ecms_soc_target(SK, SX, EK, t_s, speed):
    """The SOC the equivalence factor steers to at t_s (s) and speed (m/s): the target at rest plus
    the plan's SOC change at t_s where there is a plan (ecms_plan), else the rule strategy's
    speed-dependent target."""
    b = int(EK[E_PLAN])
    if b > 0:
        bt, n = int(EK[E_PREVIEW]), int(EK[E_PREVIEW_N])
        return SK[S_SOC_TARGET] + np_interp(t_s, EK, bt, b, b + n, n)
    return soc_target_at(SK, SX, speed)


@jit.compile
def ecms_equivalence(SK, SX, EK, EX, t_s, speed, soc):
    """The adapted equivalence factor s = s0 · (1 + k · (e + ∫e dt / T_i)), e = ecms_soc_target − SOC,
    at least 0.5 (proportional-integral; proportional only where E_SOC_INTEGRAL_TIME is 0)."""
    e = ecms_soc_target(SK, SX, EK, t_s, speed) - soc
    if EK[E_SOC_INTEGRAL_TIME] > 0.0:
        e += EX[EX_INTEGRAL] / EK[E_SOC_INTEGRAL_TIME]
    return py_max(0.5, EK[E_S0] * (1.0 + EK[E_SOC_GAIN] * e))


@jit.compile
def ecms_integrate_soc_error(SK, SX, EK, EX, t_s, speed, soc):
    """Advance the equivalence factor's SOC integral by one period, its share ∫e dt / T_i held
    within ±E_SOC_INTEGRAL_CAP (no wind-up over a long stretch away from the target)."""
    if EK[E_SOC_INTEGRAL_TIME] > 0.0:
        bound = EK[E_SOC_INTEGRAL_CAP] * EK[E_SOC_INTEGRAL_TIME]
        e = ecms_soc_target(SK, SX, EK, t_s, speed) - soc
        EX[EX_INTEGRAL] = py_min(bound, py_max(-bound, EX[EX_INTEGRAL] + e * SK[S_DT]))


@jit.compile_inline
def ecms_chemical_w(EK, voc, bus_w):
    """The battery's chemical (SOC) power V_oc·I, W, that delivers bus_w at its terminals
    (P = V_oc·I − R·I², Battery.current_a): what the SOC pays, I²R included."""
    r = EK[E_R_DIS] if bus_w > 0.0 else EK[E_R_CHG]
    disc = voc * voc - 4.0 * r * bus_w
    if disc < 0.0:
        disc = 0.0
    return voc * 2.0 * bus_w / (voc + math.sqrt(disc))


@jit.compile_inline
def ecms_bus_w(EK, w3, m3, w2, m2, aux):
    """Bus power, W (> 0 discharging), of MG1 at (w3, m3) and MG2 at (w2, m2) (rad/s, N·m) and the
    aux load aux (W), from the tabulated loss maps."""
    return grid_table(EK, int(EK[E_MG1_POWER]), w3, m3) + grid_table(EK, int(EK[E_MG2_POWER]), w2, m2) + aux


@jit.compile
def ecms_compare(LK, EK, s, omega_mg2, soc, wheel_nm):
    """(engine on is cheaper, ω, T of the best running point, cost off − cost on in W) at the
    equivalence factor s, for the MG2 speed omega_mg2 (rad/s) and the wheel torque wheel_nm (N·m).
    A demand that neither the battery alone nor any running point meets wants the engine (ω = T = 0:
    the set point falls back to the system speed, or the maximum-power point)."""
    i, k2 = LK[L_I], LK[L_K2]
    w_r = omega_mg2 / k2
    t_r = wheel_nm / LK[L_IT]
    w2 = omega_mg2
    bl = int(EK[E_MG2_LIM])
    nl = int(EK[E_MG2_LIM_N])
    lo2 = np_interp(w2, EK, bl, bl + nl, bl + 3 * nl, nl)
    hi2 = np_interp(w2, EK, bl, bl + 2 * nl, bl + 3 * nl + nl - 1, nl)
    blo, bhi = battery_limits(LK, soc)
    aux = LK[L_B_AUX]
    bo, no = int(EK[E_OCV]), int(EK[E_OCV_N])
    voc = np_interp(soc, EK, bo, bo + no, bo + 2 * no, no)
    m2_off = t_r / k2
    if m2_off < lo2:
        m2_off = lo2
    cost_off = math.inf
    if m2_off <= hi2:
        bus_off = grid_table(EK, int(EK[E_MG2_POWER]), w2, m2_off) + aux
        if bus_off <= bhi:
            cost_off = s * ecms_chemical_w(EK, voc, py_max(bus_off, blo))
    lo, hi = engine_speed_window(LK, w_r)
    if lo > hi:
        return False, 0.0, 0.0, -math.inf
    ns, nt = int(EK[E_N_SPEED]), int(EK[E_N_TORQUE])
    bf = int(EK[E_FRAC])
    div = ns - 1
    delta = hi - lo
    step = delta / div
    best_k, best_c, best_w, best_t = -1, math.inf, 0.0, 0.0
    nan_found = False
    any_ok = False
    for a in range(ns):  # numpy.linspace(lo, hi, ns)
        if a == ns - 1:
            w = hi
        elif step == 0.0:
            w = a / div * delta + lo
        else:
            w = a * step + lo
        cap = engine_torque_cap(LK, w, w_r)
        w3 = w * (1.0 + i) - i * w_r
        for b in range(nt):
            t = cap * EK[bf + b]
            m3 = -t / (1.0 + i)
            m2 = (t_r + i * m3) / k2
            bus = ecms_bus_w(EK, w3, m3, w2, m2, aux)
            ok = (t > 0.0) and (m2 >= lo2) and (m2 <= hi2) and (bus >= blo) and (bus <= bhi)
            if not ok:
                c = math.inf
            else:
                any_ok = True
                c = grid_table(EK, int(EK[E_FUEL]), w, t) + s * ecms_chemical_w(EK, voc, bus)
            if nan_found:
                continue
            if c != c:  # numpy.argmin: the first NaN
                nan_found = True
                best_k, best_c, best_w, best_t = a * nt + b, c, w, t
            elif best_k < 0 or c < best_c:
                best_k, best_c, best_w, best_t = a * nt + b, c, w, t
    if not any_ok:
        # no running point meets the demand on the grid: the engine is wanted if the battery alone
        # cannot meet it either (a demand beyond both, e.g. full demand: the most power is running)
        if cost_off == math.inf:
            return True, 0.0, 0.0, math.inf
        return False, 0.0, 0.0, -math.inf
    return best_c < cost_off, best_w, best_t, cost_off - best_c


@jit.compile
def ecms_plan(LK, EK, s, soc0):
    """The SOC change over the trace at E_PREVIEW of the steady-state ECMS at the constant
    equivalence factor s, from soc0 (the SOC plan, docs/control.md, "Energy management"; eq. 11):
    writes the change at each sample and the segments' slopes at E_PLAN, returns the change at the end."""
    b, n = int(EK[E_PREVIEW]), int(EK[E_PREVIEW_N])
    out = int(EK[E_PLAN])
    i, k2 = LK[L_I], LK[L_K2]
    r = EK[E_R_WHEEL]
    aux = LK[L_B_AUX]
    bo, no = int(EK[E_OCV]), int(EK[E_OCV_N])
    bl, nl = int(EK[E_MG2_LIM]), int(EK[E_MG2_LIM_N])
    soc = soc0
    start = s * EK[E_START_COST]
    cap = EK[E_MARGIN_CAP]
    v_on, v_off = 0.0, 0.0
    for j in range(n - 2, -1, -1):  # the on/off plan, backwards: EK[out + n + j] = V_on − V_off at j
        dt = EK[b + j + 1] - EK[b + j]
        speed = 0.5 * (EK[b + n + j] + EK[b + n + j + 1])
        wheel_nm = (road_load(LK, speed) + EK[E_MASS_EQ] * EK[b + 2 * n + j]) * r
        _, _, _, margin = ecms_compare(LK, EK, s, speed / r * LK[L_IT] * k2, soc0, wheel_nm)
        margin = -cap if speed <= 0.0 else py_min(cap, py_max(-cap, margin))
        v_on, v_off = on_off_step_back(v_on, v_off, margin, dt, start)
        EK[out + n + j] = v_on - v_off
    EK[out] = 0.0
    running = False
    for j in range(n - 1):
        dt = EK[b + j + 1] - EK[b + j]
        speed = 0.5 * (EK[b + n + j] + EK[b + n + j + 1])
        wheel_nm = (road_load(LK, speed) + EK[E_MASS_EQ] * EK[b + 2 * n + j]) * r
        w2 = speed / r * LK[L_IT] * k2
        t_r = wheel_nm / LK[L_IT]
        _, w, t, _ = ecms_compare(LK, EK, s, w2, soc, wheel_nm)
        d = EK[out + n + j]
        running = (d <= 0.0 if running else d + start <= 0.0) and w > 0.0 and speed > 0.0
        if speed <= 0.0:
            bus = aux
        elif running:
            bus = ecms_bus_w(EK, w * (1.0 + i) - i * w2 / k2, -t / (1.0 + i), w2, (t_r - i * t / (1.0 + i)) / k2, aux)
        else:
            m2 = py_max(t_r / k2, np_interp(w2, EK, bl, bl + nl, bl + 3 * nl, nl))
            blo, _ = battery_limits(LK, soc)
            bus = py_max(grid_table(EK, int(EK[E_MG2_POWER]), w2, m2) + aux, blo)
        voc = np_interp(soc, EK, bo, bo + no, bo + 2 * no, no)
        soc -= ecms_chemical_w(EK, voc, bus) / voc * dt / EK[E_CAPACITY]
        EK[out + j + 1] = soc - soc0
    for j in range(n - 1):
        EK[out + n + j] = (EK[out + j + 1] - EK[out + j]) / (EK[b + j + 1] - EK[b + j])
    return soc - soc0


@jit.compile
def preview_trace(EK, t_s):
    """The cycle's target speed (m/s) and its slope (m/s²) at t_s, from the trace at E_PREVIEW
    (numpy.interp; the slope of the segment holding t_s, 0 outside the trace)."""
    b, n = int(EK[E_PREVIEW]), int(EK[E_PREVIEW_N])
    speed = np_interp(t_s, EK, b, b + n, b + 2 * n, n)
    if t_s < EK[b] or t_s >= EK[b + n - 1]:
        return speed, 0.0
    return speed, EK[b + 2 * n + bisect_right(t_s, EK, b, n) - 1]


@jit.compile_inline
def on_off_step_back(v_on, v_off, margin, dt, start):
    """One step back of the engine's two-state on/off programme (ecms_preview_margins, ecms_plan):
    (V_on, V_off), the least costs from a step of dt (s) on with the engine on and off, from those
    after it, for the step's cost margin (W, cost off − cost on); a start costs ``start``, a stop
    nothing."""
    return -margin * dt + py_min(v_on, v_off), py_min(v_off, start + v_on)


@jit.compile
def ecms_preview_margins(LK, EK, s, t_s, soc, margin_now):
    """(keep-on margin, start margin), W, of the on/off choice over now and the cycle's next
    E_PREVIEW_S seconds, a sample every E_PREVIEW_STEP seconds (the on/off preview, docs/control.md,
    "Energy management"). Without a preview: the instant's margin, the start's cost spread over
    E_MIN_RUN. An infinite margin now decides alone."""
    start = s * EK[E_START_COST]
    n = int(EK[E_PREVIEW_S] / EK[E_PREVIEW_STEP] + 0.5) if EK[E_PREVIEW_N] > 0.0 else 0
    if not math.isfinite(margin_now):
        return margin_now, margin_now
    if n == 0:
        return margin_now, margin_now - start / EK[E_MIN_RUN]
    cap = EK[E_MARGIN_CAP]
    r = EK[E_R_WHEEL]
    step = EK[E_PREVIEW_STEP]
    v_on, v_off = 0.0, 0.0
    for j in range(n, -1, -1):
        if j == 0:
            margin = margin_now
        else:
            speed, accel = preview_trace(EK, t_s + j * step)
            wheel_nm = (road_load(LK, speed) + EK[E_MASS_EQ] * accel) * r
            _, _, _, margin = ecms_compare(LK, EK, s, speed / r * LK[L_IT] * LK[L_K2], soc, wheel_nm)
        margin = py_min(cap, py_max(-cap, margin))
        v_on, v_off = on_off_step_back(v_on, v_off, margin, step, start)
    return (v_off - v_on) / step, (v_off - start - v_on) / step


@jit.compile
def ecms_engine_wanted(LK, SK, SX, EK, EX, t_s, omega_mg2, speed, soc, wheel_nm, engine_on):
    """The on/off decision at t_s (s) on the margins over the preview (refreshed every
    setpoint_period_s with the operating point of now; the SOC target's next stop as the rule
    strategy's), with the hysteresis ecms_switch_margin_w: a running engine stays on while its
    keep-on margin is above −hysteresis, a stopped one starts when its start margin (the start's cost
    counted) is above it."""
    next_stop_deceleration(SK, SX, t_s)
    EX[EX_AGE] += SK[S_DT]
    if EX[EX_AGE] >= SK[S_PERIOD] - 1e-9:
        s = ecms_equivalence(SK, SX, EK, EX, t_s, speed, soc)
        on, w, t, margin = ecms_compare(LK, EK, s, omega_mg2, soc, wheel_nm)
        EX[EX_ON] = 1.0 if on else 0.0
        EX[EX_W], EX[EX_T] = w, t
        EX[EX_MARGIN], EX[EX_START_MARGIN] = ecms_preview_margins(LK, EK, s, t_s, soc, margin)
        EX[EX_AGE] = 0.0
    m = EK[E_SWITCH_MARGIN]
    if engine_on:
        return EX[EX_MARGIN] > -m
    return EX[EX_START_MARGIN] > m


@jit.compile
def ecms_power_request(SK, SX, EK, EX, t_s, speed, soc, wheel_power):
    """The engine power of the last decision, W (the recovery share is learnt as the rule's; the
    equivalence factor's SOC integral advances)."""
    learn_recovery(SK, SX, speed, soc, wheel_power)
    ecms_integrate_soc_error(SK, SX, EK, EX, t_s, speed, soc)
    request = EX[EX_W] * EX[EX_T]
    SX[SX_REQUEST] = request
    return request


@jit.compile
def ecms_setpoint(LK, SK, EX, regime, omega_mg2, omega_engine, wheel_nm, wheel_power):
    """The ECMS engine set point (speed rad/s, torque N·m) for an engine-on regime."""
    i = LK[L_I]
    omega_ring = omega_mg2 / LK[L_K2]
    if regime == R_MAX_POWER:
        return max_power_point(LK, omega_ring)
    w, t = EX[EX_W], EX[EX_T]
    if regime == R_MG1_LOCKED:
        return i / (1.0 + i) * omega_ring, w * t / py_max(omega_engine, 1.0)
    if w <= 0.0:
        power = py_max(wheel_power, 0.0) + LK[L_B_AUX]
        return capped(LK, system_speed(LK, SK, power, omega_ring, wheel_nm / LK[L_IT]), power, omega_ring)
    return capped(LK, w, w * t, omega_ring)


# =============================================================================== dp replay
# ---- RK: the optimal trajectory the ``dp`` strategy follows (control.replay): n steps, then the
# columns t_s, engine_on (0/1), engine speed, engine torque, SOC and the SOC's segment slopes
T_N, T_LEAD = 0, 1
T_COLUMNS = 2
N_RK = 2


@jit.compile_inline
def dp_step(RK, t_s):
    """Index of the trajectory step holding time t_s (numpy.searchsorted(side="right") − 1, held in range)."""
    n = int(RK[T_N])
    return py_min(py_max(bisect_right(t_s, RK, T_COLUMNS, n) - 1, 0), n - 1)


@jit.compile
def dp_power_request(RK, SX, t_s):
    """The trajectory's engine power at t, W (0 where it runs the engine off)."""
    k = dp_step(RK, t_s)
    n = int(RK[T_N])
    b = T_COLUMNS
    request = RK[b + 2 * n + k] * RK[b + 3 * n + k] if RK[b + n + k] > 0.5 else 0.0
    SX[SX_REQUEST] = request
    return request


@jit.compile
def dp_engine_wanted(RK, t_s, engine_on):
    """The engine on where the trajectory runs it (crank_lead_s earlier while it is off)."""
    n = int(RK[T_N])
    k = dp_step(RK, t_s) if engine_on else dp_step(RK, t_s + RK[T_LEAD])
    return RK[T_COLUMNS + n + k] > 0.5


@jit.compile
def dp_setpoint(LK, SK, RK, regime, t_s, omega_mg2, omega_engine, soc, wheel_nm):
    """The trajectory's operating point with the SOC held on the trajectory's (DpReplayStrategy.setpoint)."""
    i = LK[L_I]
    omega_ring = omega_mg2 / LK[L_K2]
    if regime == R_MAX_POWER:
        return max_power_point(LK, omega_ring)
    n = int(RK[T_N])
    b = T_COLUMNS
    k = dp_step(RK, t_s)
    if RK[b + n + k] > 0.5:
        w, t = RK[b + 2 * n + k], RK[b + 3 * n + k]
    else:
        w, t = line_speed(LK, SK, SK[S_MIN_POWER]), 0.0
    c = SK[S_CHARGE_MAX]
    soc_ref = np_interp(t_s, RK, b, b + 4 * n, b + 5 * n, n)
    correction = py_min(c, py_max(-c, SK[S_SOC_GAIN] * (soc_ref - soc)))
    power = py_max(w * t + correction, 0.0)
    if regime == R_MG1_LOCKED:
        return i / (1.0 + i) * omega_ring, power / py_max(omega_engine, 1.0)
    if not math.isfinite(w) or w <= 0.0:
        return capped(LK, system_speed(LK, SK, power, omega_ring, wheel_nm / LK[L_IT]), power, omega_ring)
    return capped(LK, w, power, omega_ring)


STEP_RULE, STEP_ECMS, STEP_DP = 0, 1, 2  # the strategy whose step control_step runs


@jit.compile
def control_step(strategy, LK, SK, SX, EK, EX, RK, AK, AX, DK, DX, VK, CK, CX, obs, target, ref, ref_accel, alloc, co):
    """One control period (Controller.command) with the strategy ``strategy`` (STEP_*; EK, EX are
    ECMS's, RK the DP replay's): the driver, the strategy's power request (and with ``ecms`` and
    ``dp`` its on/off decision), the supervisor, the set point and the allocation."""
    full = control_begin(LK, DK, DX, CK, CX, obs, target, ref, ref_accel, co)
    t_s = obs[O_T]
    wanted = WANTED_NONE
    if strategy == STEP_ECMS:
        on = ecms_engine_wanted(LK, SK, SX, EK, EX, t_s, obs[O_W_MG2], obs[O_SPEED], obs[O_SOC], co[CO_WHEEL_NM],
                                _engine_on(int(CX[CX_REGIME])))
        wanted = 1 if on else 0
        p_req = ecms_power_request(SK, SX, EK, EX, t_s, obs[O_SPEED], obs[O_SOC], co[CO_WHEEL_POWER])
    elif strategy == STEP_DP:
        wanted = 1 if dp_engine_wanted(RK, t_s, _engine_on(int(CX[CX_REGIME]))) else 0
        p_req = dp_power_request(RK, SX, t_s)
    else:
        p_req = rule_power_request(LK, SK, SX, t_s, obs[O_SPEED], obs[O_SOC], co[CO_WHEEL_POWER])
    regime, changed = control_regime(LK, AX, VK, CX, obs, co, full, p_req, wanted)
    wheel_nm, hold = co[CO_WHEEL_NM], co[CO_HOLD] != 0.0
    if _engine_on(regime):
        if strategy == STEP_ECMS:
            w, t = ecms_setpoint(LK, SK, EX, regime, obs[O_W_MG2], obs[O_W_ENGINE], wheel_nm, co[CO_WHEEL_POWER])
        elif strategy == STEP_DP:
            w, t = dp_setpoint(LK, SK, RK, regime, t_s, obs[O_W_MG2], obs[O_W_ENGINE], obs[O_SOC], wheel_nm)
        else:
            w, t = rule_setpoint(LK, SK, SX, regime, obs[O_W_MG2], obs[O_W_ENGINE], obs[O_SOC], wheel_nm,
                                 co[CO_WHEEL_POWER], changed)
        alloc_engine_on(LK, AK, AX, regime, obs, wheel_nm, w, t, hold, CK[C_HOLD_BRAKE], CK[C_DT], alloc)
    else:
        rule_reset(SX)
        if regime == R_ENGINE_START:
            alloc_engine_start(LK, AK, AX, obs, wheel_nm, hold, CK[C_HOLD_BRAKE], CK[C_DT], alloc)
        else:
            alloc_electric(LK, AK, AX, regime, obs, wheel_nm, hold, CK[C_HOLD_BRAKE], CK[C_DT], alloc)
    control_end(AX, DX, CK, obs, co, regime, alloc)


@jit.compile
def control_step_from_python(strategy, LK, SK, SX, EK, EX, RK, AK, AX, DK, DX, VK, CK, CX, obs, target, ref, ref_accel,
                             alloc, co):
    """:func:`control_step`, called from Python (``Controller.command``): the arrays passed down as
    ``jit.pointer`` (indexed only) or ``jit.borrowed`` (LK, which ``engine_max_torque`` slices)."""
    p, b = jit.pointer, jit.borrowed
    control_step(strategy, b(LK), p(SK), p(SX), p(EK), p(EX), p(RK), p(AK), p(AX), p(DK), p(DX), p(VK), p(CK), p(CX),
                 p(obs), target, ref, ref_accel, p(alloc), p(co))


def as_array(values):
    """``values`` as the functions want them: a float64 numpy array when compiled, a list of
    floats otherwise (faster to index in CPython)."""
    import numpy as np

    array = np.asarray(values, dtype=float)
    return array if jit.enabled() else array.tolist()


def append_columns(values, slot, *columns) -> None:
    """Append ``columns`` (sequences of numbers) to the layout ``values`` as floats, one after
    another, their offset at values[slot] (a table of an ``*K`` layout)."""
    values[slot] = float(len(values))
    for column in columns:
        values.extend(float(x) for x in column)


def fields_array(params, names, *extra):
    """A parameter layout (``AK``, ``DK``, ``VK``): the attributes ``names`` of ``params`` in that
    order, then ``extra``, as :func:`as_array`."""
    return as_array([float(getattr(params, name)) for name in names] + [float(x) for x in extra])

"""The 1 ms step of :class:`~hybrid_sim.model.powertrain.Powertrain`: every equation the integrator
evaluates, once, as plain functions on floats and flat arrays, compiled with numba or run as Python
with the same floats (docs/model.md, "One implementation of the step, compiled").

Data layout (built by ``Powertrain``; see ``pack_params``):
    P      float[N_P]      constants of the car (indices ``P_*`` below), SI units
    S      float[8·10]     per set of stuck elements (bit mask: 1 engine, 2 sun, 4 wheel):
                           q̈ = [[S0, S1], [S2, S3]]·Q and λ_k = S[4+2k]·Q1 + S[5+2k]·Q4 (Gauss)
    tables engine full-load torque (speed rad/s → N·m) and OCV (SOC → V)
    Y      float[4][N_Y]   row 0 = the state [θ1, θ4, ω1, ω4, SOC, ledger accumulators…],
                           rows 1–3 scratch
    dirs   int[3]          release direction of each friction element while its slip speed is 0
    flags  int[1]          engine fuelled in the last step (0/1)
    wk     float[4·N_R]    RK4 stage rates;  c float[N_C]: the constants of one interval
    out    float[16]       applied torques [0:4] (engine, MG1, MG2 N·m, brake N·m),
                           reactions [4:7] (engine N·m on the carrier, sun N·m, wheels N·m),
                           peak speed ratios [11:14] (|ω|/ω_max of engine, MG1, MG2 over an advance),
                           the machines' losses W at the step's start [14:16] (-1.0: not evaluated)

With numba the arrays are numpy arrays; without it, Python lists (much faster to index in CPython).
"""

from __future__ import annotations

import math

from hybrid_sim import jit

ENGINE, SUN, WHEEL = 0, 1, 2
# A slip speed this small (rad/s) counts as zero: the element may stick.
ZERO_SLIP_RAD_S = 1e-9
MAX_EVENTS_PER_STEP = 8

# clamp bits returned by ``advance`` (names in powertrain.CLAMP_NAMES)
CLAMP_ENGINE, CLAMP_MG1, CLAMP_MG2, CLAMP_BRAKE, CLAMP_BATTERY = 1, 2, 4, 8, 16
# overspeed bits returned by ``advance``: the member turned faster than its maximum speed at the end
# of some step (the plant does not prevent it: a car pushed downhill spins its machines past it)
OVERSPEED_ENGINE, OVERSPEED_MG1, OVERSPEED_MG2 = 32, 64, 128
# out[OUT_SPEED_RATIO + k]: the largest |ω|/ω_max of member k (engine, MG1, MG2) over an advance
OUT_SPEED_RATIO = 11
# out[OUT_LOSS_MG1], out[OUT_LOSS_MG2]: the machines' losses, W, at the step's start (applied_torques)
OUT_LOSS_MG1, OUT_LOSS_MG2 = 14, 15

# the ledger accumulators integrated with the state, y[5:] (W -> J; distance m/s -> m, fuel g/s -> g)
ACCUMULATORS = ("fuel_chemical_j", "engine_shaft_j", "mg1_shaft_j", "mg1_electric_j", "mg2_shaft_j", "mg2_electric_j",
                "battery_chemical_j", "battery_loss_j", "aux_load_j", "rolling_j", "aero_j", "grade_j", "brake_j",
                "lock_friction_j", "distance_m", "fuel_g", "transaxle_loss_j")
N_ACC = len(ACCUMULATORS)
Y_DISTANCE = 5 + ACCUMULATORS.index("distance_m")  # y index of the distance driven, m
Y_FUEL_G = 5 + ACCUMULATORS.index("fuel_g")  # y index of the fuel burnt, g
N_Y = 5 + N_ACC  # θ1, θ4, ω1, ω4, SOC, accumulators
N_R = N_Y - 2  # rates: θ̈1, θ̈4, dSOC/dt, accumulator rates
N_OUT = 16

# ---- P: constants of the car
P_I = 0  # i = z4/z3
P_ONE_I = 1  # 1 + i
P_K = 2  # MG2 reduction
P_IT = 3  # final ratio i_t
P_R = 4  # wheel radius, m
P_R_IT = 5  # r / i_t, m
P_DT = 6  # nominal step, s
P_E = 7  # engine block (E_* offsets, pack_engine): min running speed, max speed, firing speed rad/s, friction
P_E_MIN_RUN, P_E_MAX_SPEED, P_E_FIRING, P_E_C0, P_E_C1, P_E_C2 = range(P_E, P_E + 6)  # c0 N·m, c1, c2 per rad/s, (rad/s)²
P_E_LHV_G = 13  # fuel lower heating value, J/g
P_MAP_FUEL = 14  # offset in P of the packed engine fuel map (rad/s, N·m -> g/s; model.maps)
P_E_INV_LHV_G = 15  # 1000/LHV, g/J
P_E_HOLD_LO = 16  # engine hold reaction bounds, N·m
P_E_HOLD_HI = 17
P_M1 = 18  # MG1 block: max torque N·m, max power W, max speed rad/s, offset of its packed loss map and of its
P_M2 = 23  # maximum-power curve (0: none, max power holds at every speed; pack_power_curve); MG2 block, same layout
M_MAX_T, M_MAX_P, M_MAX_SPEED, M_MAP, M_POWER_CURVE = 0, 1, 2, 3, 4
P_B = 28  # battery block (pack_battery): aux load W, max discharge and charge power W (positive), SOC window
P_B_AUX, P_B_P_DIS, P_B_P_CHG, P_B_SOC_MIN, P_B_SOC_MAX = range(P_B, P_B + 5)
P_B_INV_CAP = 33  # 1/capacity, 1/C
P_B_R_DIS = 34  # Ω
P_B_R_CHG = 35
P_V = 36  # vehicle block (pack_vehicle): rolling force magnitude N, grade force N, ½ρc_xA kg/m, max brake N·m
P_V_ROLLING, P_V_GRADE, P_V_AERO, P_V_MAX_BRAKE = range(P_V, P_V + 4)
P_SUN_CAP = 40  # sun lock capacity, N·m
P_SNAP = 41  # per element k: (M⁻¹g)_0, (M⁻¹g)_1, g·M⁻¹g at P_SNAP + 3k
P_TX_MESH_LOSS = 50  # transaxle: 1 − mesh efficiency of the gear train ring → wheels
P_TX_SPIN = 51  # transaxle spin (drag) loss at the ring, N·m per rad/s
N_P = 52  # the packed maps and curves follow the constants (their offsets at P_MAP_FUEL, P_M1/P_M2 + M_MAP, + M_POWER_CURVE)

# ---- c: the constants of one integration interval (contact set, slip directions, OCV held)
C_Q1, C_Q4, C_P11, C_P12, C_P21, C_P22 = 0, 1, 2, 3, 4, 5
C_D_ENGINE, C_FUELLED, C_ENGINE_NM, C_MG1_NM, C_MG2_NM = 6, 7, 8, 9, 10
C_TX_MESH = 11  # transaxle mesh loss torque at the ring, N·m, signed: −d_wheel·(1 − η)·|k·M_mg2 − i·M3|
C_LOSS_MG1, C_LOSS_MG2 = 12, 13  # the machines' losses at the interval's start, W (the first RK4 stage's)
C_OCV = 15
C_SUN_FRICTION, C_D_WHEEL, C_WHEEL_CAP, C_BRAKE_PER_V = 18, 19, 20, 21
N_C = 22


jit_enabled = jit.enabled  # True when these functions run compiled


# ---- the blocks both kernels' layouts share (P here, the controller's LK), written once
def pack_engine(values, b, e) -> None:
    """Engine ``e``'s speeds and friction coefficients at values[b:b + 6] (P_E_* - P_E)."""
    values[b:b + 6] = [e.min_running_speed_rad_s, e.max_speed_rad_s, e.firing_speed_rad_s, e.friction_nm,
                       e.friction_nm_per_rad_s, e.friction_nm_per_rad_s2]


def pack_machine(values, b, m) -> None:
    """Machine ``m``'s torque, power and speed limits at values[b + M_MAX_T:] (the map offset is the caller's)."""
    values[b + M_MAX_T], values[b + M_MAX_P], values[b + M_MAX_SPEED] = m.max_torque_nm, m.max_power_w, m.max_speed_rad_s


def pack_power_curve(values, b, m) -> None:
    """Machine ``m``'s maximum-power curve appended to ``values`` as [n, speeds rad/s (n), powers W (n)],
    its offset at values[b + M_POWER_CURVE]; nothing (the slot stays 0) for a machine without one."""
    if m.max_power_curve_w:
        values[b + M_POWER_CURVE] = float(len(values))
        values.append(float(len(m.max_power_curve_w)))
        values.extend(float(x) for x in m.max_power_curve_speed_rad_s)
        values.extend(float(x) for x in m.max_power_curve_w)


def pack_battery(values, b, bat) -> None:
    """Battery ``bat``'s auxiliary load, power limits and SOC window at values[b:b + 5] (P_B_* - P_B)."""
    values[b:b + 5] = [bat.aux_load_w, bat.max_discharge_power_w, bat.max_charge_power_w, bat.soc_min, bat.soc_max]


def pack_vehicle(values, b, v) -> None:
    """Vehicle ``v``'s road-load forces and brake capacity at values[b:b + 4] (P_V_* - P_V)."""
    values[b:b + 4] = [v.rolling_force_n(), v.grade_force_n(), 0.5 * v.air_density_kg_m3 * v.drag_coefficient * v.frontal_area_m2,
                       v.max_brake_torque_nm]


@jit.compile_inline
def py_min(a, b):
    """Python's two-argument ``min`` (returns a on ties, so the sign of zero matches)."""
    return b if b < a else a


@jit.compile_inline
def py_max(a, b):
    """Python's two-argument ``max``."""
    return b if b > a else a


@jit.compile_inline
def bisect_right(x, T, bx, n):
    """``bisect.bisect_right(T[bx:bx+n], x)``: the index after the last of the sorted breakpoints <= x."""
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if x < T[bx + mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@jit.compile_inline
def interp(x, xs, ys):
    """Piecewise-linear table lookup, held constant outside; the arithmetic of components.interp."""
    n = len(xs)
    if x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    lo = bisect_right(x, xs, 0, n)
    x0, x1 = xs[lo - 1], xs[lo]
    return ys[lo - 1] + (ys[lo] - ys[lo - 1]) * (x - x0) / (x1 - x0)


@jit.compile
def interp_many(values, xs, ys, out):
    """:func:`interp` at every values[k] into out[k] (a NaN stays NaN)."""
    for k in range(len(values)):
        x = values[k]
        out[k] = x if x != x else interp(x, xs, ys)


@jit.compile_inline
def segment(M, base, n, x):
    """Index lo in [0, n-2] of the grid segment M[base+lo] <= x < M[base+lo+1] (bisection)."""
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if x < M[base + mid]:
            hi = mid
        else:
            lo = mid
    return lo


@jit.compile_inline
def segment_near(M, base, n, x, guess):
    """:func:`segment` of x, tried first at ``guess`` (the segment of a nearby argument; -1: none):
    the same index, without the bisection when x is still in that segment."""
    if 0 <= guess <= n - 2 and M[base + guess] <= x and (x < M[base + guess + 1] or guess == n - 2):
        return guess
    return segment(M, base, n, x)


@jit.compile
def map2_near(M, b, x, y, gi, gj):
    """Bicubic Hermite interpolation of the packed map at M[b:] (layout in model.maps), C¹, and its
    grid cell: (value, i, j). The arguments are held at the grid's edges; the cell is searched
    first at (gi, gj) (the cell of an evaluation at a nearby point; -1: none)."""
    nx = int(M[b])
    ny = int(M[b + 1])
    bx = b + 2
    by = bx + nx
    bf = by + ny
    nn = nx * ny
    x = py_min(py_max(x, M[bx]), M[bx + nx - 1])
    y = py_min(py_max(y, M[by]), M[by + ny - 1])
    i = segment_near(M, bx, nx, x, gi)
    j = segment_near(M, by, ny, y, gj)
    hx = M[bx + i + 1] - M[bx + i]
    hy = M[by + j + 1] - M[by + j]
    u = (x - M[bx + i]) / hx
    v = (y - M[by + j]) / hy
    u2, v2 = u * u, v * v
    u3, v3 = u2 * u, v2 * v
    a0, a1 = 2.0 * u3 - 3.0 * u2 + 1.0, 3.0 * u2 - 2.0 * u3
    c0, c1 = (u3 - 2.0 * u2 + u) * hx, (u3 - u2) * hx
    b0, b1 = 2.0 * v3 - 3.0 * v2 + 1.0, 3.0 * v2 - 2.0 * v3
    d0, d1 = (v3 - 2.0 * v2 + v) * hy, (v3 - v2) * hy
    k00 = bf + i * ny + j
    k10 = k00 + ny
    value = (M[k00] * a0 * b0 + M[k10] * a1 * b0 + M[k00 + 1] * a0 * b1 + M[k10 + 1] * a1 * b1)
    k = k00 + nn
    value += M[k] * c0 * b0 + M[k + ny] * c1 * b0 + M[k + 1] * c0 * b1 + M[k + ny + 1] * c1 * b1
    k += nn
    value += M[k] * a0 * d0 + M[k + ny] * a1 * d0 + M[k + 1] * a0 * d1 + M[k + ny + 1] * a1 * d1
    k += nn
    value += M[k] * c0 * d0 + M[k + ny] * c1 * d0 + M[k + 1] * c0 * d1 + M[k + ny + 1] * c1 * d1
    return value, i, j


@jit.compile
def map2(M, b, x, y):
    """The value of :func:`map2_near` at (x, y), the cell found by bisection."""
    return map2_near(M, b, x, y, -1, -1)[0]


@jit.compile
def loss_map_near_w(M, b, omega_rad_s, torque_nm, gi, gj):
    """Machine + inverter loss, W, >= 0, from the packed loss map at M[b:] over (|ω|, signed torque),
    and the map cell (loss, i, j; :func:`map2_near`): the map is stored for ω >= 0; a machine
    turning backwards has the losses of (−ω, −T)."""
    if omega_rad_s < 0.0:
        value, i, j = map2_near(M, b, -omega_rad_s, -torque_nm, gi, gj)
    else:
        value, i, j = map2_near(M, b, omega_rad_s, torque_nm, gi, gj)
    return py_max(value, 0.0), i, j


@jit.compile
def loss_map_w(M, b, omega_rad_s, torque_nm):
    """The loss of :func:`loss_map_near_w`, W, the cell found by bisection."""
    return loss_map_near_w(M, b, omega_rad_s, torque_nm, -1, -1)[0]


@jit.compile
def map2_many(M, b, xs, ys, out):
    """map2 at every (xs[k], ys[k]) into out[k] (the vectorised component API), each cell searched
    first at the previous point's (:func:`map2_near`: the same cell, so the same value); the map
    read through a ``jit.pointer`` (no index checks)."""
    m = jit.pointer(M)
    gi, gj = -1, -1
    for k in range(len(xs)):
        out[k], gi, gj = map2_near(m, b, xs[k], ys[k], gi, gj)


@jit.compile
def loss_map_many(M, b, omegas, torques, out):
    """loss_map_w at every (omegas[k], torques[k]) into out[k], each cell searched first at the
    previous point's (:func:`loss_map_near_w`), the map read as in :func:`map2_many`."""
    m = jit.pointer(M)
    gi, gj = -1, -1
    for k in range(len(omegas)):
        out[k], gi, gj = loss_map_near_w(m, b, omegas[k], torques[k], gi, gj)


@jit.compile
def power_many(xs, y, out):
    """``math.pow(xs[k], y)`` into out[k], as Python's ``x ** y`` (libm ``pow``): ``y`` comes at run
    time, so the compiler cannot fold ``pow(x, 2.0)`` into ``x * x`` (which differs in the last bit)."""
    for k in range(len(xs)):
        out[k] = math.pow(xs[k], y)


@jit.compile_inline
def engine_friction_nm(P, b, omega_rad_s):
    """Friction (drag) torque magnitude T_f(ω) = c0 + c1|ω| + c2ω², N·m, with (c0, c1, c2) at
    P[b:b + 3] (b = P_E_C0 here, the controller's L_E_C0)."""
    w = abs(omega_rad_s)
    return P[b] + w * (P[b + 1] + w * P[b + 2])


@jit.compile_inline
def table_interp(x, T, b):
    """Piecewise-linear lookup in the table packed at T[b:] as [n, xs (n), ys (n)], held constant
    outside; the arithmetic of :func:`interp`."""
    n = int(T[b])
    bx = b + 1
    by = bx + n
    if x <= T[bx]:
        return T[by]
    if x >= T[bx + n - 1]:
        return T[by + n - 1]
    lo = bisect_right(x, T, bx, n)
    x0, x1 = T[bx + lo - 1], T[bx + lo]
    return T[by + lo - 1] + (T[by + lo] - T[by + lo - 1]) * (x - x0) / (x1 - x0)


@jit.compile_inline
def machine_max_power_w(P, block, w):
    """Largest shaft power, W, of the machine at P[block:] at speed |ω| = w: its maximum-power curve
    P(w) (linear, held beyond its ends) when it has one, else its constant max power."""
    curve = int(P[block + M_POWER_CURVE])
    if curve == 0:
        return P[block + M_MAX_P]
    return table_interp(w, P, curve)


@jit.compile_inline
def machine_limits_nm(P, block, omega_rad_s):
    """(min, max) torque, N·m, of the machine at P[block:] at shaft speed ω: torque, power, speed limits,
    |T| <= min(max torque, P(|ω|)/|ω|)."""
    w = abs(omega_rad_s)
    p_max = machine_max_power_w(P, block, w)
    t_max = P[block + M_MAX_T]
    if w * t_max > p_max:
        t_max = p_max / w
    lo, hi = -t_max, t_max
    if omega_rad_s >= P[block + M_MAX_SPEED]:
        hi = py_min(hi, 0.0)
    elif omega_rad_s <= -P[block + M_MAX_SPEED]:
        lo = py_max(lo, 0.0)
    return lo, hi


@jit.compile_inline
def machine_power_w(P, block, omega_rad_s, torque_nm):
    """(electrical power drawn from the bus, W, = T·ω + loss; the loss, W) of the machine at P[block:],
    from its loss map (components.ElectricMachine)."""
    loss = loss_map_w(P, int(P[block + M_MAP]), omega_rad_s, torque_nm)
    return torque_nm * omega_rad_s + loss, loss


@jit.compile_inline
def machine_electric_w(P, block, omega_rad_s, torque_nm):
    """Electrical power drawn from the bus, W, of :func:`machine_power_w`."""
    return machine_power_w(P, block, omega_rad_s, torque_nm)[0]


@jit.compile_inline
def battery_current_a(P, ocv_v, p_bus_w):
    """(current, A, positive = discharge; the internal resistance it flows through, Ω) that delivers
    p_bus_w at the terminals: P = V_oc·I − R·I² (components.Battery.current_a), the current at the
    maximum power V_oc²/(4R) beyond it."""
    r_int = P[P_B_R_DIS] if p_bus_w > 0.0 else P[P_B_R_CHG]
    disc = ocv_v * ocv_v - 4.0 * r_int * p_bus_w
    return 2.0 * p_bus_w / (ocv_v + math.sqrt(disc if disc > 0.0 else 0.0)), r_int


@jit.compile
def battery_limited(P, soc, w3, w_mg2, t3, t_mg2):
    """Scale the machine torques that push the bus power beyond the battery's power limits.

    Returns (MG1 N·m, MG2 N·m, limited, MG1 loss W, MG2 loss W): the machines' losses at the returned
    torques, or -1.0 where limited. The auxiliary load is always served; only the machines
    pushing past the violated limit are scaled (by bisection on one common factor)."""
    p_min = -P[P_B_P_CHG] if soc < P[P_B_SOC_MAX] else 0.0
    p_max = P[P_B_P_DIS] if soc > P[P_B_SOC_MIN] else 0.0
    e1, loss1 = machine_power_w(P, P_M1, w3, t3)
    e2, loss2 = machine_power_w(P, P_M2, w_mg2, t_mg2)
    p_bus = P[P_B_AUX] + e1 + e2
    if p_min <= p_bus <= p_max:
        return t3, t_mg2, False, loss1, loss2
    over = p_bus > p_max
    scale1 = (e1 > 0.0) == over and t3 != 0.0
    scale2 = (e2 > 0.0) == over and t_mg2 != 0.0
    lo_k, hi_k = 0.0, 1.0
    for _ in range(40):
        mid = 0.5 * (lo_k + hi_k)
        value = P[P_B_AUX]
        value += machine_electric_w(P, P_M1, w3, t3 * mid if scale1 else t3)
        value += machine_electric_w(P, P_M2, w_mg2, t_mg2 * mid if scale2 else t_mg2)
        if (value > p_max) if over else (value < p_min):
            hi_k = mid
        else:
            lo_k = mid
    return (t3 * lo_k if scale1 else t3), (t_mg2 * lo_k if scale2 else t_mg2), True, -1.0, -1.0


@jit.compile
def applied_torques(P, eng_w, eng_t, y, was_fuelled, engine_cmd, mg1_cmd, mg2_cmd, brake_cmd, out):
    """Torques applied over the coming step after the engine, machine, brake and battery limits.

    Writes out[0:4] = engine N·m (0 when not fuelled), MG1 N·m, MG2 N·m, brake N·m, and the
    machines' losses at y with those torques into out[OUT_LOSS_MG1], out[OUT_LOSS_MG2] (W; -1.0: not
    evaluated); returns (fuelled, clamp bits). Fuel flows when engine_cmd > 0 within the running range and the engine
    already fires or turns at or above its firing speed."""
    w1, w4, soc = y[2], y[3], y[4]
    clamp = 0
    if engine_cmd > 0.0 and P[P_E_MIN_RUN] <= w1 <= P[P_E_MAX_SPEED] and (was_fuelled or w1 >= P[P_E_FIRING]):
        fuelled = True
        engine_nm = py_min(engine_cmd, interp(w1, eng_w, eng_t))
        if engine_nm < engine_cmd:
            clamp |= CLAMP_ENGINE
    else:
        fuelled = False
        engine_nm = 0.0
        if engine_cmd > 0.0 and w1 > P[P_E_MAX_SPEED]:
            clamp |= CLAMP_ENGINE
    w3 = P[P_ONE_I] * w1 - P[P_I] * w4
    w_mg2 = P[P_K] * w4
    lo, hi = machine_limits_nm(P, P_M1, w3)
    mg1_nm = py_min(py_max(mg1_cmd, lo), hi)
    if mg1_nm != mg1_cmd:
        clamp |= CLAMP_MG1
    lo, hi = machine_limits_nm(P, P_M2, w_mg2)
    mg2_nm = py_min(py_max(mg2_cmd, lo), hi)
    if mg2_nm != mg2_cmd:
        clamp |= CLAMP_MG2
    brake_nm = py_min(py_max(brake_cmd, 0.0), P[P_V_MAX_BRAKE])
    if brake_nm != brake_cmd:
        clamp |= CLAMP_BRAKE
    mg1_nm, mg2_nm, limited, out[OUT_LOSS_MG1], out[OUT_LOSS_MG2] = battery_limited(P, soc, w3, w_mg2, mg1_nm, mg2_nm)
    if limited:
        clamp |= CLAMP_BATTERY
    out[0], out[1], out[2], out[3] = engine_nm, mg1_nm, mg2_nm, brake_nm
    return fuelled, clamp


@jit.compile_inline
def wheel_capacity(P, brake_nm):
    """Holding capacity of the wheels as a generalized torque at the ring, N·m: (brake + f·m·g·r)/i_t."""
    return (brake_nm + P[P_V_ROLLING] * P[P_R]) / P[P_IT]


@jit.compile_inline
def can_stick(k, lock):
    """Whether element k has a friction element at all (the sun only while the lock is engaged)."""
    return k != SUN or lock


@jit.compile_inline
def reaction_bounds(P, k, cap_w):
    """(lo, hi) reaction bounds of element k: engine hold (one-way clutch: hi = ∞), sun lock, wheels."""
    if k == ENGINE:
        return P[P_E_HOLD_LO], P[P_E_HOLD_HI]
    if k == SUN:
        return -P[P_SUN_CAP], P[P_SUN_CAP]
    return -cap_w, cap_w


@jit.compile_inline
def slip_speed(P, k, w1, w4):
    """Slip speed of element k, rad/s: ω1 (engine), ω3 (sun, eq. 4), ω4 (wheels, at the ring)."""
    if k == ENGINE:
        return w1
    if k == SUN:
        return P[P_ONE_I] * w1 - P[P_I] * w4
    return w4


@jit.compile_inline
def direction(speed, held_dir):
    """Sign of a slip speed, or the release direction while the speed is (numerically) zero."""
    if held_dir != 0 and abs(speed) <= ZERO_SLIP_RAD_S:
        return held_dir
    if speed > 0.0:
        return 1
    if speed < 0.0:
        return -1
    return held_dir


@jit.compile
def direction_many(speeds, held_dirs, out):
    """:func:`direction` of every (speeds[k], held_dirs[k]) into out[k]."""
    for k in range(len(speeds)):
        out[k] = direction(speeds[k], held_dirs[k])


@jit.compile_inline
def independent(mask):
    """Drop the redundant constraint: all three stuck = engine and wheels stuck (both DOF locked)."""
    return 5 if mask == 7 else mask


@jit.compile_inline
def transaxle_mesh_nm(P, mg2_nm, m3):
    """Magnitude of the transaxle's mesh loss torque at the ring, N·m: (1 − η)·|k·M_mg2 − i·M3|, the
    share of the torque the machines put through the gear train to the wheels (Coulomb-like: it
    opposes the motion, and a held car has none)."""
    return P[P_TX_MESH_LOSS] * abs(P[P_K] * mg2_nm - P[P_I] * m3)


@jit.compile
def generalized_forces(P, w1, w4, engine_nm, mg1_nm, mg2_nm, fuelled, lock, cap_w, mask, d0, d1, d2):
    """Q1, Q4 of eq. (28), corrected, with the Coulomb friction of slipping elements; also M1 applied.

    Q1 = M1 + (1 + i)·M3,  Q4 = k·M_mg2 − i·M3 − (r/i_t)·(F_aero + F_grade) + τ_wheel − τ_transaxle.
    d0, d1, d2 are the slip directions (frozen over an interval: a sign change is an event)."""
    i = P[P_I]
    if fuelled:
        m1 = engine_nm
    elif mask & 1:
        m1 = 0.0
    else:
        m1 = -d0 * engine_friction_nm(P, P_E_C0, w1)
    m3 = mg1_nm
    if lock and not mask & 2:
        m3 -= d1 * P[P_SUN_CAP]
    v = w4 / P[P_IT] * P[P_R]
    aero_n = P[P_V_AERO] * v * abs(v)
    q4 = P[P_K] * mg2_nm - i * m3 - P[P_R] / P[P_IT] * (aero_n + P[P_V_GRADE]) - P[P_TX_SPIN] * w4
    if not mask & 4:
        q4 -= d2 * (cap_w + transaxle_mesh_nm(P, mg2_nm, m3))
    return m1 + (1.0 + i) * m3, q4, m1


@jit.compile
def solve(P, S, y, dirs, engine_nm, mg1_nm, mg2_nm, fuelled, lock, cap_w, mask, out):
    """Accelerations (θ̈1, θ̈4) with the elements of ``mask`` stuck; reactions λ into out[8:11]."""
    w1, w4 = y[2], y[3]
    w3 = P[P_ONE_I] * w1 - P[P_I] * w4
    d0, d1, d2 = direction(w1, dirs[0]), direction(w3, dirs[1]), direction(w4, dirs[2])
    q1, q4, _ = generalized_forces(P, w1, w4, engine_nm, mg1_nm, mg2_nm, fuelled, lock, cap_w, mask, d0, d1, d2)
    base = 10 * independent(mask)
    for k in range(3):
        if independent(mask) & (1 << k):
            out[8 + k] = S[base + 4 + 2 * k] * q1 + S[base + 5 + 2 * k] * q4
        else:
            out[8 + k] = 0.0
    return S[base] * q1 + S[base + 1] * q4, S[base + 2] * q1 + S[base + 3] * q4


@jit.compile
def resolve_contacts(P, S, y, dirs, engine_nm, mg1_nm, mg2_nm, fuelled, lock, cap_w, out):
    """Stick every element at zero slip speed whose holding reaction is within capacity; returns the mask.

    Elements whose required reaction exceeds capacity are released one at a time (largest excess
    first) and slip in the direction the net torque drives them (kept in dirs until their speed
    leaves zero). Directions of elements that are clearly slipping are cleared."""
    w1, w4 = y[2], y[3]
    mask = 0
    for k in range(3):
        zero = abs(slip_speed(P, k, w1, w4)) <= ZERO_SLIP_RAD_S
        if can_stick(k, lock) and not (k == ENGINE and fuelled) and zero:
            mask |= 1 << k
        if not zero:
            dirs[k] = 0
    while mask != 0:
        solve(P, S, y, dirs, engine_nm, mg1_nm, mg2_nm, fuelled, lock, cap_w, mask, out)
        worst, worst_excess = -1, 0.0
        for k in range(3):
            if independent(mask) & (1 << k):
                lo, hi = reaction_bounds(P, k, cap_w)
                value = out[8 + k]
                excess = value - hi if value > hi else (lo - value if value < lo else 0.0)
                if excess > worst_excess + 1e-12:
                    worst, worst_excess = k, excess
        if worst < 0:
            break
        mask &= ~(1 << worst)
        dirs[worst] = -1 if out[8 + worst] > 0.0 else 1
    return mask


@jit.compile
def interval_constants(P, S, ocv_s, ocv_v, y0, dirs, engine_nm, mg1_nm, mg2_nm, brake_nm, fuelled, lock, cap_w, mask,
                       loss_mg1, loss_mg2, c):
    """The constants of the rates over one interval from y0: contact set, slip directions and OCV held
    (the OCV at the interval's start: SOC moves by ~1e-7 per step), and the machines' losses at y0
    (loss_mg1, loss_mg2 W where the caller has them at y0 with these torques, else negative)."""
    i = P[P_I]
    w1, w4 = y0[2], y0[3]
    w3 = P[P_ONE_I] * w1 - P[P_I] * w4
    d0, d1, d2 = direction(w1, dirs[0]), direction(w3, dirs[1]), direction(w4, dirs[2])
    ocv = interp(y0[4], ocv_s, ocv_v)
    d_engine = d0 if (not fuelled and not mask & 1) else 0
    sun_friction_nm = d1 * P[P_SUN_CAP] if (lock and not mask & 2) else 0.0
    d_wheel = d2 if not mask & 4 else 0
    m3 = mg1_nm - sun_friction_nm
    base = 10 * independent(mask)
    c[C_Q1] = (engine_nm if fuelled else 0.0) + P[P_ONE_I] * m3
    c[C_TX_MESH] = -d_wheel * transaxle_mesh_nm(P, mg2_nm, m3)
    c[C_Q4] = P[P_K] * mg2_nm - i * m3 - P[P_R_IT] * P[P_V_GRADE] - d_wheel * cap_w + c[C_TX_MESH]
    c[C_P11], c[C_P12], c[C_P21], c[C_P22] = S[base], S[base + 1], S[base + 2], S[base + 3]
    c[C_D_ENGINE] = d_engine
    c[C_FUELLED] = 1.0 if fuelled else 0.0
    c[C_ENGINE_NM], c[C_MG1_NM], c[C_MG2_NM] = engine_nm, mg1_nm, mg2_nm
    c[C_OCV] = ocv
    c[C_SUN_FRICTION] = sun_friction_nm
    c[C_D_WHEEL] = d_wheel
    c[C_WHEEL_CAP] = cap_w
    c[C_BRAKE_PER_V] = brake_nm / P[P_R]
    c[C_LOSS_MG1] = loss_mg1 if loss_mg1 >= 0.0 else loss_map_w(P, int(P[P_M1 + M_MAP]), w3, mg1_nm)
    c[C_LOSS_MG2] = loss_mg2 if loss_mg2 >= 0.0 else loss_map_w(P, int(P[P_M2 + M_MAP]), P[P_K] * w4, mg2_nm)


@jit.compile_inline
def rates(P, c, w1, w4, out, o, near, at_start):
    """Rates at (ω1, ω4) into out[o:o+N_R]: θ̈1, θ̈4 (eq. 32 with the contact set of c; eq. 28 of
    ``generalized_forces`` inlined with the interval constants, a test checks both agree), dSOC/dt,
    then the ledger powers in the order of ACCUMULATORS (W, m/s for distance, g/s for fuel).
    ``at_start``: (ω1, ω4) is the interval's start, whose machine losses are in c. ``near``: the map
    cells (i, j) of the last stage's MG1, MG2 and fuel map evaluations (-1: none); returns this stage's."""
    i = P[P_I]
    v = w4 * P[P_R_IT]
    aero_n = P[P_V_AERO] * v * abs(v)
    d_engine = c[C_D_ENGINE]
    fuelled = c[C_FUELLED] != 0.0
    engine_nm = c[C_ENGINE_NM]
    c0, c1, c2 = P[P_E_C0], P[P_E_C1], P[P_E_C2]
    if d_engine != 0.0:
        aw1 = abs(w1)
        m1 = -d_engine * (c0 + aw1 * (c1 + aw1 * c2))
    else:
        m1 = engine_nm if fuelled else 0.0
    q1 = c[C_Q1] + (m1 if d_engine != 0.0 else 0.0)
    spin_nm = P[P_TX_SPIN] * w4
    q4 = c[C_Q4] - P[P_R_IT] * aero_n - spin_nm
    w3 = P[P_ONE_I] * w1 - i * w4
    w_mg2 = P[P_K] * w4
    pm1 = c[C_MG1_NM] * w3
    pm2 = c[C_MG2_NM] * w_mg2
    if at_start:
        loss1, i1, j1 = c[C_LOSS_MG1], near[0], near[1]
        loss2, i2, j2 = c[C_LOSS_MG2], near[2], near[3]
    else:
        loss1, i1, j1 = loss_map_near_w(P, int(P[P_M1 + M_MAP]), w3, c[C_MG1_NM], near[0], near[1])
        loss2, i2, j2 = loss_map_near_w(P, int(P[P_M2 + M_MAP]), w_mg2, c[C_MG2_NM], near[2], near[3])
    pe1 = pm1 + loss1
    pe2 = pm2 + loss2
    aux = P[P_B_AUX]
    p_bus = pe1 + pe2 + aux
    ocv = c[C_OCV]
    current, r_int = battery_current_a(P, ocv, p_bus)
    if fuelled:
        fuel_g, i0, j0 = map2_near(P, int(P[P_MAP_FUEL]), w1, engine_nm, near[4], near[5])
    else:
        fuel_g, i0, j0 = 0.0, near[4], near[5]
    fuel_w = fuel_g * P[P_E_LHV_G]
    speed = c[C_D_WHEEL] * v  # |v| while slipping in direction d_wheel
    out[o] = c[C_P11] * q1 + c[C_P12] * q4
    out[o + 1] = c[C_P21] * q1 + c[C_P22] * q4
    out[o + 2] = -current * P[P_B_INV_CAP]
    out[o + 3] = fuel_w  # fuel_chemical
    out[o + 4] = m1 * w1  # engine_shaft
    out[o + 5] = pm1  # mg1_shaft
    out[o + 6] = pe1  # mg1_electric
    out[o + 7] = pm2  # mg2_shaft
    out[o + 8] = pe2  # mg2_electric
    out[o + 9] = ocv * current  # battery_chemical
    out[o + 10] = r_int * current * current  # battery_loss
    out[o + 11] = aux
    out[o + 12] = P[P_V_ROLLING] * speed
    out[o + 13] = aero_n * v
    out[o + 14] = P[P_V_GRADE] * v
    out[o + 15] = c[C_BRAKE_PER_V] * speed
    out[o + 16] = c[C_SUN_FRICTION] * w3  # lock_friction
    out[o + 17] = speed  # distance
    out[o + 18] = fuel_g  # fuel_g
    out[o + 19] = (spin_nm - c[C_TX_MESH]) * w4  # transaxle_loss (mesh + spin), >= 0
    return i1, j1, i2, j2, i0, j0


@jit.compile_inline
def same_float(a, b):
    """Whether a and b are the same float, the sign of zero included (NaN never is)."""
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


@jit.compile_inline
def stage_rates(P, c, w1, w4, prev_w1, prev_w4, wk, o, near):
    """:func:`rates` of an RK4 stage at (ω1, ω4) into wk[o:o+N_R]: a copy of the previous stage's
    (wk[o-N_R:o], at (prev_w1, prev_w4)) where the speeds are the same floats (a car held still)."""
    if same_float(w1, prev_w1) and same_float(w4, prev_w4):
        for r in range(N_R):
            wk[o + r] = wk[o - N_R + r]
        return near
    return rates(P, c, w1, w4, wk, o, near, False)


@jit.compile
def rk4(P, c, y, h, wk, y_out):
    """One classical Runge–Kutta step of size h from y into y_out (the rates depend on ω only)."""
    w1, w4 = y[2], y[3]
    hh = 0.5 * h
    near = rates(P, c, w1, w4, wk, 0, (-1, -1, -1, -1, -1, -1), True)
    w1b, w4b = w1 + hh * wk[0], w4 + hh * wk[1]
    near = stage_rates(P, c, w1b, w4b, w1, w4, wk, N_R, near)
    w1c, w4c = w1 + hh * wk[N_R], w4 + hh * wk[N_R + 1]
    near = stage_rates(P, c, w1c, w4c, w1b, w4b, wk, 2 * N_R, near)
    w1d, w4d = w1 + h * wk[2 * N_R], w4 + h * wk[2 * N_R + 1]
    stage_rates(P, c, w1d, w4d, w1c, w4c, wk, 3 * N_R, near)
    h6 = h / 6.0
    y_out[0] = y[0] + h6 * (w1 + 2.0 * (w1b + w1c) + w1d)
    y_out[1] = y[1] + h6 * (w4 + 2.0 * (w4b + w4c) + w4d)
    y_out[2] = w1 + h6 * (wk[0] + 2.0 * (wk[N_R] + wk[2 * N_R]) + wk[3 * N_R])
    y_out[3] = w4 + h6 * (wk[1] + 2.0 * (wk[N_R + 1] + wk[2 * N_R + 1]) + wk[3 * N_R + 1])
    for j in range(4, N_Y):
        r = j - 2
        y_out[j] = y[j] + h6 * (wk[r] + 2.0 * (wk[N_R + r] + wk[2 * N_R + r]) + wk[3 * N_R + r])


@jit.compile_inline
def enforce(P, y, mask):
    """Remove round-off from the speeds of stuck elements (exact constraints)."""
    if mask & 1:
        y[2] = 0.0
    if mask & 4:
        y[3] = 0.0
    if mask & 2 and not mask & 1:
        y[2] = P[P_I] * y[3] / (1.0 + P[P_I])


@jit.compile
def first_crossing(P, y0, y1, dirs, mask, fuelled, lock):
    """The slipping element whose slip speed reaches zero first inside the interval, or -1."""
    best, best_frac = -1, 2.0
    for k in range(3):
        if mask & (1 << k) or not can_stick(k, lock) or (k == ENGINE and fuelled):
            continue
        s0 = slip_speed(P, k, y0[2], y0[3])
        s1 = slip_speed(P, k, y1[2], y1[3])
        d = direction(s0, dirs[k])
        if d == 0 or d * s1 > 0.0:
            continue
        frac = s0 / (s0 - s1) if s0 != s1 else 0.0
        if frac < best_frac:
            best, best_frac = k, frac
    return best


@jit.compile
def locate(P, c, y0, h_total, k, dirs, wk, y_tmp):
    """Time into the interval, s, at which element k's slip speed reaches zero (regula falsi)."""
    s0 = slip_speed(P, k, y0[2], y0[3])
    d = direction(s0, dirs[k])
    lo, f_lo = 0.0, d * s0
    rk4(P, c, y0, h_total, wk, y_tmp)
    hi, f_hi = h_total, d * slip_speed(P, k, y_tmp[2], y_tmp[3])
    h = hi
    for _ in range(30):
        if f_lo <= 0.0:
            return lo
        h = lo + (hi - lo) * f_lo / (f_lo - f_hi) if f_lo != f_hi else hi
        rk4(P, c, y0, h, wk, y_tmp)
        f_h = d * slip_speed(P, k, y_tmp[2], y_tmp[3])
        if abs(f_h) < 1e-12 or (hi - lo) < 1e-12:
            return h
        if f_h > 0.0:
            lo, f_lo = h, f_h
        else:
            hi, f_hi = h, f_h
    return h


@jit.compile
def snap(P, y, k, dirs):
    """Set element k's slip speed to zero by the smallest impulse along M⁻¹gᵀ (a round-off sized change)."""
    s = slip_speed(P, k, y[2], y[3])
    base = P_SNAP + 3 * k
    mu = -s / P[base + 2]
    y[2] += mu * P[base]
    y[3] += mu * P[base + 1]
    enforce(P, y, 1 << k)
    dirs[k] = 0


@jit.compile_inline
def overspeed(P, y, out):
    """Overspeed bits of the state y (|ω| above the member's maximum speed); keeps the largest
    speed ratio |ω|/ω_max of each member in out[OUT_SPEED_RATIO:OUT_SPEED_RATIO + 3]."""
    w1, w4 = y[2], y[3]
    bits = 0
    r_engine = abs(w1) / P[P_E_MAX_SPEED]
    r_mg1 = abs(P[P_ONE_I] * w1 - P[P_I] * w4) / P[P_M1 + M_MAX_SPEED]
    r_mg2 = abs(P[P_K] * w4) / P[P_M2 + M_MAX_SPEED]
    if r_engine > 1.0:
        bits |= OVERSPEED_ENGINE
    if r_mg1 > 1.0:
        bits |= OVERSPEED_MG1
    if r_mg2 > 1.0:
        bits |= OVERSPEED_MG2
    out[OUT_SPEED_RATIO] = py_max(out[OUT_SPEED_RATIO], r_engine)
    out[OUT_SPEED_RATIO + 1] = py_max(out[OUT_SPEED_RATIO + 1], r_mg1)
    out[OUT_SPEED_RATIO + 2] = py_max(out[OUT_SPEED_RATIO + 2], r_mg2)
    return bits


@jit.compile
def one_step(P, S, eng_w, eng_t, ocv_s, ocv_v, engine_cmd, mg1_cmd, mg2_cmd, brake_cmd, lock, Y, dirs, flags, wk, c, out):
    """Integrate one nominal step dt of the state Y[0] with the command held; returns the clamp bits.

    Integrates to the first zero crossing of a slip speed, sticks or releases there, and goes on
    with the rest of the step (at most MAX_EVENTS_PER_STEP events)."""
    y, y_end, y_tmp = Y[0], Y[1], Y[2]
    fuelled, clamp = applied_torques(P, eng_w, eng_t, y, flags[0] != 0, engine_cmd, mg1_cmd, mg2_cmd, brake_cmd, out)
    flags[0] = 1 if fuelled else 0
    engine_nm, mg1_nm, mg2_nm, brake_nm = out[0], out[1], out[2], out[3]
    cap_w = wheel_capacity(P, brake_nm)
    remaining = P[P_DT]
    loss_mg1, loss_mg2 = out[OUT_LOSS_MG1], out[OUT_LOSS_MG2]  # at y: the first interval's start
    for event in range(MAX_EVENTS_PER_STEP + 1):
        mask = resolve_contacts(P, S, y, dirs, engine_nm, mg1_nm, mg2_nm, fuelled, lock, cap_w, out)
        interval_constants(P, S, ocv_s, ocv_v, y, dirs, engine_nm, mg1_nm, mg2_nm, brake_nm, fuelled, lock, cap_w, mask,
                           loss_mg1, loss_mg2, c)
        loss_mg1 = loss_mg2 = -1.0
        rk4(P, c, y, remaining, wk, y_end)
        enforce(P, y_end, mask)
        k = first_crossing(P, y, y_end, dirs, mask, fuelled, lock)
        if k < 0 or event == MAX_EVENTS_PER_STEP:
            for j in range(N_Y):
                y[j] = y_end[j]
            break
        h = locate(P, c, y, remaining, k, dirs, wk, y_tmp)
        rk4(P, c, y, h, wk, y_tmp)
        snap(P, y_tmp, k, dirs)
        for j in range(N_Y):
            y[j] = y_tmp[j]
        remaining -= h
        if remaining <= 1e-15:
            break
    y[4] = py_min(py_max(y[4], 0.0), 1.0)
    return clamp | overspeed(P, y, out)


@jit.compile
def settle(P, S, y, dirs, engine_nm, mg1_nm, mg2_nm, brake_nm, fuelled, lock, out):
    """Contact set and reactions at the state y with the applied torques: reactions into out[4:7]
    (engine N·m on the carrier, sun N·m, wheels N·m = ring reaction · i_t); returns the stuck mask."""
    cap_w = wheel_capacity(P, brake_nm)
    mask = resolve_contacts(P, S, y, dirs, engine_nm, mg1_nm, mg2_nm, fuelled, lock, cap_w, out)
    solve(P, S, y, dirs, engine_nm, mg1_nm, mg2_nm, fuelled, lock, cap_w, mask, out)
    out[4], out[5], out[6] = out[8], out[9], out[10] * P[P_IT]
    return mask


@jit.compile
def advance(P, S, eng_w, eng_t, ocv_s, ocv_v, engine_cmd, mg1_cmd, mg2_cmd, brake_cmd, lock, steps, Y, dirs, flags, wk, c, out):
    """Integrate ``steps`` steps with the command held, then settle the contacts at the final state.

    Returns clamp and overspeed bits | stuck mask << 8; applied torques in out[0:4], reactions in
    out[4:7], the peak speed ratios over the steps in out[11:14]."""
    clamp = 0
    out[OUT_SPEED_RATIO] = 0.0
    out[OUT_SPEED_RATIO + 1] = 0.0
    out[OUT_SPEED_RATIO + 2] = 0.0
    for _ in range(steps):
        clamp |= one_step(P, S, eng_w, eng_t, ocv_s, ocv_v, engine_cmd, mg1_cmd, mg2_cmd, brake_cmd, lock,
                          Y, dirs, flags, wk, c, out)
    mask = settle(P, S, Y[0], dirs, out[0], out[1], out[2], out[3], flags[0] != 0, lock, out)
    return clamp | (mask << 8)


@jit.compile
def advance_from_python(P, S, eng_w, eng_t, ocv_s, ocv_v, engine_cmd, mg1_cmd, mg2_cmd, brake_cmd, lock, steps,
                        Y, dirs, flags, wk, c, out):
    """:func:`advance`, called from Python (``Powertrain``): the arrays passed down as ``jit.pointer``
    (indexed only) or ``jit.borrowed`` (the tables, whose length ``interp`` reads; Y, whose rows it takes)."""
    p, b = jit.pointer, jit.borrowed
    return advance(p(P), p(S), b(eng_w), b(eng_t), b(ocv_s), b(ocv_v), engine_cmd, mg1_cmd, mg2_cmd, brake_cmd, lock,
                   steps, b(Y), p(dirs), p(flags), p(wk), p(c), p(out))

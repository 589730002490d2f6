"""The compiled closed loop of headless runs: both kernels in one loop over the control periods, the
Python loop's floats (docs/control.md, "Headless runs"); only the bookkeeping is here.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from hybrid_sim import jit
from hybrid_sim.control import kernel as ck
from hybrid_sim.model import kernel as mk

# columns of the series (sim.headless.SERIES_KEYS, in that order): a row per period of a chunk
N_SERIES = 16
# counters (int64)
N_ACCEPTED, N_CLAMPED_PERIODS, N_REJECTED = 0, 1, 2
N_CLAMP_BITS = 3  # then one count per clamp bit (model.kernel CLAMP_*: 1, 2, 4, 8, 16)
N_CLAMP_FIRST = 8  # then the first period each clamp bit was reported in (-1: never)
N_COUNTERS = 13
# the plant's state between chunks (float64): stuck mask, last advance bits
PS_MASK, PS_BITS = 0, 1
N_PS = 2
# a recorded period (snaps[k], for bags): the plant's buffers after the advance that ended at period
# k (model.powertrain.Powertrain.recorded_state): Y[0], out[0:7] (applied torques, reactions),
# out[OUT_SPEED_RATIO:+3], flags[0], dirs[0], the advance's bits
SN_Y, SN_OUT, SN_RATIO = 0, mk.N_Y, mk.N_Y + 7
SN_FUELLED, SN_DIR, SN_BITS = mk.N_Y + 10, mk.N_Y + 11, mk.N_Y + 12
N_SNAP = mk.N_Y + 13
# the limit ratios of check_limits, in its order
RATIO_NAMES = ("mg1_speed", "mg2_speed", "engine_speed", "mg1_torque", "mg2_torque", "battery_discharge",
               "battery_charge", "soc_low", "soc_high")
N_RATIOS = len(RATIO_NAMES)
# the observed state quantities (State fields the messages carry)
Q_ENGINE_NM, Q_MG1_NM, Q_MG2_NM, Q_BRAKE_NM, Q_VOLTS, Q_CURRENT, Q_W3 = 0, 1, 2, 3, 4, 5, 6
N_Q = 7


@jit.compile
def f32(x):
    """``x`` rounded to the nearest float32 (a float32 message field; control.observation.f32)."""
    return float(np.float32(x))


@jit.compile
def observe(P, ocv_s, ocv_v, Y, dirs, flags, mout, mask, r_wheel, i24, t_s, obs, q):
    """The observation the controller builds from the JointState and BatteryState of the plant's
    state Y[0] (control.observation.observation_from_fields of interface.messages' values), and the
    State quantities in q (model.powertrain.State, as the plant builds it after a step)."""
    y = Y[0]
    w1, w4, soc = y[2], y[3], y[4]
    i, k, it = P[mk.P_I], P[mk.P_K], P[mk.P_IT]
    engine_nm, mg1_nm, mg2_nm, brake_nm = mout[0], mout[1], mout[2], mout[3]
    if flags[0] == 0:
        engine_nm = 0.0 if mask & 1 else -mk.direction(w1, dirs[0]) * mk.engine_friction_nm(P, mk.P_E_C0, w1)
    w3 = (1.0 + i) * w1 - i * w4
    pe1 = mk.machine_electric_w(P, mk.P_M1, w3, mg1_nm)
    pe2 = mk.machine_electric_w(P, mk.P_M2, k * w4, mg2_nm)
    p_bus = pe1 + pe2 + P[mk.P_B_AUX]
    ocv = mk.interp(soc, ocv_s, ocv_v)
    current = mk.battery_current_a(P, ocv, p_bus)[0]
    volts = ocv - (P[mk.P_B_R_DIS] if current > 0.0 else P[mk.P_B_R_CHG]) * current
    omega_wheel = w4 / it
    if mask & 4:
        wheel_effort = mout[6]
    elif omega_wheel > 0.0 and brake_nm != 0.0:
        wheel_effort = -brake_nm
    elif omega_wheel < 0.0 and brake_nm != 0.0:
        wheel_effort = brake_nm
    else:
        wheel_effort = 0.0
    obs[ck.O_T] = t_s
    obs[ck.O_W_ENGINE] = w1
    obs[ck.O_W_PLANET] = w1 * (1.0 - i24) + i24 * w4
    obs[ck.O_W_MG1] = w3
    obs[ck.O_W_MG2] = k * w4
    obs[ck.O_W_WHEEL] = omega_wheel
    obs[ck.O_ENGINE_NM] = engine_nm
    obs[ck.O_MG1_NM] = mg1_nm
    obs[ck.O_MG2_NM] = mg2_nm
    obs[ck.O_BRAKE_NM] = wheel_effort
    obs[ck.O_SPEED] = omega_wheel * r_wheel
    obs[ck.O_SOC] = f32(soc)
    obs[ck.O_VOLTAGE] = f32(volts)
    obs[ck.O_CURRENT] = -f32(-current)
    q[Q_ENGINE_NM], q[Q_MG1_NM], q[Q_MG2_NM], q[Q_BRAKE_NM] = engine_nm, mg1_nm, mg2_nm, brake_nm
    q[Q_VOLTS], q[Q_CURRENT], q[Q_W3] = volts, current, w3


@jit.compile
def check_limits(P, omega_engine, omega_mg1, omega_mg2, mg1_nm, mg2_nm, battery_w, soc, ratios):
    """The largest value/limit ratios seen (:data:`RATIO_NAMES`; 1.0 = at the limit, NaN ignored),
    updated in ``ratios`` by one state: speeds rad/s, torques N·m, battery power W (> 0 discharging)."""
    values = (abs(omega_mg1) / P[mk.P_M1 + mk.M_MAX_SPEED], abs(omega_mg2) / P[mk.P_M2 + mk.M_MAX_SPEED],
              abs(omega_engine) / P[mk.P_E_MAX_SPEED], abs(mg1_nm) / P[mk.P_M1 + mk.M_MAX_T],
              abs(mg2_nm) / P[mk.P_M2 + mk.M_MAX_T])
    for j in range(5):
        if values[j] > ratios[j]:
            ratios[j] = values[j]
    if battery_w > 0:
        if battery_w / P[mk.P_B_P_DIS] > ratios[5]:
            ratios[5] = battery_w / P[mk.P_B_P_DIS]
    elif -battery_w / P[mk.P_B_P_CHG] > ratios[6]:
        ratios[6] = -battery_w / P[mk.P_B_P_CHG]
    low = (1.0 - soc) / (1.0 - P[mk.P_B_SOC_MIN])
    if low > ratios[7]:
        ratios[7] = low
    high = soc / P[mk.P_B_SOC_MAX]
    if high > ratios[8]:
        ratios[8] = high


@jit.compile
def periods(k0, k1, n_sub, period_ns, dt_s, r_wheel, i24,
            P, S, eng_w, eng_t, ocv_s, ocv_v, Y, dirs, flags, wk, c, mout, PS,
            LK, SK, SX, EK, EX, RK, AK, AX, DK, DX, VK, CK, CX, obs, alloc, co, q, strategy,
            trace, series, regimes, commands, counters, ratios, snaps):
    """Control periods k0 .. k1 - 1 (or to the end of the cycle); returns the next period, -1 when
    the cycle is done, -2 - k when the gate refused the command of period k.

    Per period k: the observation of the state at k·period (the limit ratios of the states after
    the first), the controller (``control.kernel.control_step`` of ``strategy``, a ``STEP_*``) with the trace values trace[k] (target,
    reference, reference slope), the series row (series[k - k0]) and the command; then the gate and ``advance`` of
    n_sub plant steps with the accepted command held, and with a bag (snaps of one row per period,
    else of none) the plant's buffers after it in snaps[k + 1]."""
    for k in range(k0, k1):
        observe(P, ocv_s, ocv_v, Y, dirs, flags, mout, int(PS[PS_MASK]), r_wheel, i24, (k * period_ns) * 1e-9, obs, q)
        y = Y[0]
        if k > 0:
            check_limits(P, y[2], q[Q_W3], P[mk.P_K] * y[3], q[Q_MG1_NM], q[Q_MG2_NM], q[Q_VOLTS] * q[Q_CURRENT], y[4],
                         ratios)
        ck.control_step(strategy, LK, SK, SX, EK, EX, RK, AK, AX, DK, DX, VK, CK, CX, obs, trace[k, 0], trace[k, 1],
                        trace[k, 2], alloc, co)
        engine, mg1, mg2, brake = alloc[ck.A_ENGINE_NM], alloc[ck.A_MG1_NM], alloc[ck.A_MG2_NM], alloc[ck.A_BRAKE_NM]
        lock = alloc[ck.A_LOCK]
        row = series[k - k0]
        row[0] = (k * n_sub) * dt_s
        row[1] = y[3] / P[mk.P_IT] * P[mk.P_R]
        row[2] = co[ck.CO_TARGET]
        row[3] = y[4]
        row[4] = y[mk.Y_FUEL_G]
        row[5] = y[mk.Y_DISTANCE]
        row[6] = y[2]
        row[7] = q[Q_W3]
        row[8] = P[mk.P_K] * y[3]
        row[9] = q[Q_ENGINE_NM]
        row[10] = q[Q_MG1_NM]
        row[11] = q[Q_MG2_NM]
        row[12] = q[Q_BRAKE_NM]
        row[13] = q[Q_VOLTS] * q[Q_CURRENT]
        row[14] = co[ck.CO_WHEEL_DEMAND]
        row[15] = DX[ck.DX_SAT_HIGH]
        regimes[k] = int(co[ck.CO_REGIME])
        commands[k, 0], commands[k, 1], commands[k, 2], commands[k, 3], commands[k, 4] = engine, mg1, mg2, brake, lock
        if co[ck.CO_DONE] != 0.0:
            return -1
        if not (math.isfinite(engine) and math.isfinite(mg1) and math.isfinite(mg2) and math.isfinite(brake)) or brake < 0.0:
            counters[N_REJECTED] += 1
            return -2 - k
        counters[N_ACCEPTED] += 1
        bits = mk.advance(P, S, eng_w, eng_t, ocv_s, ocv_v, engine, mg1, mg2, brake, lock == 1.0, n_sub,
                          Y, dirs, flags, wk, c, mout)
        PS[PS_MASK] = bits >> 8
        PS[PS_BITS] = bits
        if snaps.shape[0] > 0:
            snap = snaps[k + 1]
            for j in range(mk.N_Y):
                snap[SN_Y + j] = y[j]
            for j in range(7):
                snap[SN_OUT + j] = mout[j]
            for j in range(3):
                snap[SN_RATIO + j] = mout[mk.OUT_SPEED_RATIO + j]
            snap[SN_FUELLED], snap[SN_DIR], snap[SN_BITS] = flags[0], dirs[0], bits
        clamp = bits & 0x1F
        if clamp:
            counters[N_CLAMPED_PERIODS] += 1
            for b in range(5):
                if clamp & (1 << b):
                    counters[N_CLAMP_BITS + b] += 1
                    if counters[N_CLAMP_FIRST + b] < 0:
                        counters[N_CLAMP_FIRST + b] = k
    return k1


@functools.partial(jit.compile, nogil=True)  # a bag's writer thread runs meanwhile (sim.headless)
def run_periods(k0, k1, n_sub, period_ns, dt_s, r_wheel, i24,
                P, S, eng_w, eng_t, ocv_s, ocv_v, Y, dirs, flags, wk, c, mout, PS,
                LK, SK, SX, EK, EX, RK, AK, AX, DK, DX, VK, CK, CX, obs, alloc, co, q, strategy,
                trace, series, regimes, commands, counters, ratios, snaps):
    """:func:`periods`, called from Python: the arrays passed down as ``jit.pointer`` (indexed only)
    or ``jit.borrowed`` (the tables, whose length ``interp`` reads; LK, sliced; the arrays of rows)."""
    p, b = jit.pointer, jit.borrowed
    return periods(k0, k1, n_sub, period_ns, dt_s, r_wheel, i24,
                   p(P), p(S), b(eng_w), b(eng_t), b(ocv_s), b(ocv_v), b(Y), p(dirs), p(flags), p(wk), p(c), p(mout),
                   p(PS), b(LK), p(SK), p(SX), p(EK), p(EX), p(RK), p(AK), p(AX), p(DK), p(DX), p(VK), p(CK), p(CX),
                   p(obs), p(alloc), p(co), p(q), strategy,
                   b(trace), b(series), p(regimes), b(commands), p(counters), p(ratios), b(snaps))


CHUNK_PERIODS = 1000  # periods per call of run_periods (the progress callback runs between calls)


def trace_arrays(cycle, lookahead_s: float, period_ns: int) -> np.ndarray:
    """float[n, 3]: what the driver reads of the trace at each control instant k·period until the
    cycle is done (Controller.command's, vectorised with the same arithmetic: numpy.interp)."""
    t_end = cycle.duration_s - 1e-9
    n = int(math.ceil(max(t_end, 0.0) / (period_ns * 1e-9))) + 2
    t = np.arange(n, dtype=np.int64) * period_ns * 1e-9
    n = int(np.argmax(t >= t_end)) + 1 if (t >= t_end).any() else n
    t = t[:n]
    ts, vs = cycle.time_s, cycle.speed_mps
    slopes = np.diff(vs) / np.diff(ts)
    t_ref = t + lookahead_s
    idx = np.clip(np.searchsorted(ts, t_ref, side="right") - 1, 0, len(slopes) - 1)
    accel = np.where((t_ref < ts[0]) | (t_ref >= ts[-1]), 0.0, slopes[idx])
    return np.ascontiguousarray(np.stack([np.interp(t, ts, vs), np.interp(t_ref, ts, vs), accel], axis=1))


def available() -> bool:
    """The compiled loop runs headless runs (every shipped strategy has its compiled step,
    ``Controller.step_code``): both kernels compiled, with or without a bag."""
    return ck.jit_enabled() and mk.jit_enabled()

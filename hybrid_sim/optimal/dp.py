"""The fuel floor: deterministic dynamic programming over a drive cycle on the quasi-static plant,
the steady state of the dynamic one on the same component functions and controller limits; state
(SOC, engine on/off), control over each 1 s step engine off or on at a grid (speed, torque)
(docs/control.md, "The fuel floor")."""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from hybrid_sim import jit
from hybrid_sim.control import kernel as ck
from hybrid_sim.control.allocation import AllocationParams, Allocator
from hybrid_sim.control.controller import equivalent_mass_kg
from hybrid_sim.control.limits import LimitParams, Limits
from hybrid_sim.control.tables import BatteryTable, MachineTable
from hybrid_sim.optimal.trajectory import Trajectory

_INFEASIBLE = 1.0e7  # cost of an infeasible state or control, g (finite: interpolation stays defined)


@dataclass(frozen=True)
class DpGrid:
    """Resolution of the dynamic programme."""

    soc_step: float = 0.002       # SOC grid spacing
    n_speed: int = 40             # engine speed grid points over the running range
    n_torque: int = 40            # engine torque grid points over 0..full load
    end_soc_weight_g: float = 5000.0  # terminal penalty per unit |SOC_end − SOC_start|, g

    def validate(self) -> None:
        if not (0.0 < self.soc_step <= 0.02):
            raise ValueError(f"DP soc_step must be in (0, 0.02], got {self.soc_step!r}")
        if not (4 <= self.n_speed <= 400 and 4 <= self.n_torque <= 400):
            raise ValueError("DP n_speed and n_torque must be in [4, 400]")


EVENT_RING_SPEEDS_RAD_S = np.linspace(0.0, 800.0, 41)  # the event tables' ring speeds (assumed grid)


class _Plant:
    """The quasi-static plant of one parameter set, on arrays."""

    def __init__(self, p, grid: DpGrid, soc_nodes: np.ndarray) -> None:
        self.p = p
        self.lim = Limits(p, LimitParams())
        self.alloc = Allocator(p, self.lim, AllocationParams())
        m = self.lim.p.limit_margin
        g, e, b = p.gear, p.engine, p.battery
        self.i, self.k2, self.it, self.r = g.i, g.mg2_ratio, g.final_ratio, p.vehicle.wheel_radius_m
        self.m_eq = equivalent_mass_kg(p)
        self.mg1 = MachineTable(p.mg1, m)
        self.mg2 = MachineTable(p.mg2, m)
        self.w3_max = p.mg1.max_speed_rad_s * self.lim.p.mg1_speed_margin
        self.p_min_w, self.p_max_w = -b.max_charge_power_w * m, b.max_discharge_power_w * m
        self.aux_w = b.aux_load_w
        self.bat = BatteryTable(b, soc_nodes, self.p_min_w - 2000.0, self.p_max_w + 2000.0)
        # engine grid: speeds over the running range, torques up to full load (with margin)
        self.w_e = np.linspace(self.lim.omega_run_min, self.lim.omega_run_max, grid.n_speed)
        t_full = np.array([e.max_torque_nm(float(w)) for w in self.w_e]) * m
        frac = np.linspace(0.0, 1.0, grid.n_torque)[1:]  # T = 0 fuelled is never better than off
        self.W = np.repeat(self.w_e, len(frac))
        self.T = (t_full[:, None] * frac[None, :]).ravel()
        self.fuel_gps = e.fuel_rate_g_per_s(self.W, self.T)
        # a start's and a stop's friction work and machine losses at the ring speed (the allocation's
        # crank and spin-down less their kinetic part), tabulated over EVENT_RING_SPEEDS_RAD_S
        self.start_loss_j = np.array([self.alloc.start_loss_j(w) for w in EVENT_RING_SPEEDS_RAD_S])
        self.stop_loss_j = np.array([self.alloc.stop_loss_j(w) for w in EVENT_RING_SPEEDS_RAD_S])

    def event_losses_j(self, w_r: float) -> tuple[float, float]:
        """(start, stop) losses, J, with the ring at ``w_r`` rad/s (linear between the table's speeds)."""
        x = EVENT_RING_SPEEDS_RAD_S
        return float(np.interp(w_r, x, self.start_loss_j)), float(np.interp(w_r, x, self.stop_loss_j))

    def ring_demand(self, v0: float, v1: float, dt: float) -> tuple[float, float, float]:
        """(mean speed m/s, ring speed rad/s, machines' torque at the ring k·M_mg2 − i·M3, N·m)
        over one step: the road's torque plus the transaxle's spin drag and mesh loss (eq. 28's
        τ_transaxle, as the plant: spin·ω_ring, and (1 − η)·|k·M_mg2 − i·M3| while the car moves)."""
        v = 0.5 * (v0 + v1)
        force = self.m_eq * (v1 - v0) / dt + self.p.vehicle.road_load_n(v)
        if v <= 0.0 and force <= 0.0:
            return v, 0.0, 0.0  # at rest: held by the brake
        w_r = v / self.r * self.it
        g = self.p.gear
        need = force * self.r / self.it + g.transaxle_spin_loss_nm_per_rad_s * w_r
        loss = 1.0 - g.transaxle_mesh_efficiency
        # T − loss·|T| = need, with the loss opposing the (forward) motion
        return v, w_r, need / (1.0 - loss) if need >= 0.0 else need / (1.0 + loss)

    def engine_off(self, v: float, w_r: float, t_r: float) -> tuple[float, float] | None:
        """(bus power W, engine speed rad/s) with the engine unfuelled, or None if MG2 and the
        battery cannot give the wheels what they need."""
        i = self.i
        w_e = self.alloc.engine_off_speed(w_r)
        m3 = self.p.engine.friction_torque_nm(w_e) / (1.0 + i) if w_e > 0.0 else 0.0
        w3 = w_e * (1.0 + i) - i * w_r
        w2 = w_r * self.k2
        m2 = (t_r + i * m3) / self.k2
        lo_nm, hi_nm = self.mg2.torque_limits_nm(np.array(w2))
        lo, hi = float(lo_nm), float(hi_nm)
        if t_r < 0.0:
            m2 = max(m2, lo * ck.regen_fade(self.alloc.AK, float(v)))
        elif m2 > hi:
            return None
        pm1, pm2 = self.p.mg1.electric_power_w, self.p.mg2.electric_power_w
        bus = pm1(w3, m3) + pm2(w2, m2) + self.aux_w
        if bus < self.p_min_w and m2 < 0.0:  # regeneration beyond the charge limit: less of it
            lo_t, hi_t = m2, 0.0
            for _ in range(40):
                mid = 0.5 * (lo_t + hi_t)
                if pm1(w3, m3) + pm2(w2, mid) + self.aux_w < self.p_min_w:
                    lo_t = mid
                else:
                    hi_t = mid
            bus = pm1(w3, m3) + pm2(w2, hi_t) + self.aux_w
        if bus > self.p_max_w:
            return None
        return bus, w_e

    def engine_on(self, v: float, w_r: float, t_r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pareto set (fuel g/s, bus power W, candidate index) of the feasible engine-on points:
        none of them burns more fuel and charges less than another."""
        i = self.i
        W, T = self.W, self.T
        w3 = W * (1.0 + i) - i * w_r
        m3 = -T / (1.0 + i)
        lo1, _ = self.mg1.torque_limits_nm(w3)
        w2 = w_r * self.k2
        m2 = (t_r + i * m3) / self.k2
        lo2, hi2 = self.mg2.torque_limits_nm(np.array(w2))
        m2 = np.maximum(m2, float(lo2))  # braking with the engine on: friction takes the excess
        ok = (np.abs(w3) <= self.w3_max) & (m3 >= lo1) & (m2 <= float(hi2))
        if not ok.any():
            return np.empty(0), np.empty(0), np.empty(0, dtype=int)
        idx = np.flatnonzero(ok)
        bus = self.mg1.electric_power_w(w3[idx], m3[idx]) + self.mg2.electric_power_w(np.full(idx.size, w2), m2[idx]) + self.aux_w
        good = (bus >= self.p_min_w) & (bus <= self.p_max_w)
        idx, bus = idx[good], bus[good]
        fuel = self.fuel_gps[idx]
        order = np.lexsort((bus, fuel))
        fuel, bus, idx = fuel[order], bus[order], idx[order]
        keep = bus < np.minimum.accumulate(np.concatenate(([np.inf], bus[:-1])))
        return fuel[keep], bus[keep], idx[keep]


def _best_controls(socs, cur_rows, p0, dp, fuel, bus, dsoc_per_a, shift, value_next, v_soc0, v_step, out_cost, out_arg):
    """For each SOC in ``socs`` (battery current table row ``cur_rows[j]`` over the power grid
    p0 + k·dp): the least of fuel[c] + value_next(SOC after control c), and its c (−1: none
    feasible). ``shift``: SOC taken on top (an engine start). One loop, compiled by numba when
    present (``hybrid_sim.jit``), else the same code as Python."""
    n_p = cur_rows.shape[1]
    n_v = value_next.shape[0]
    for j in range(socs.shape[0]):
        best = _INFEASIBLE
        arg = -1
        for c in range(fuel.shape[0]):
            x = (bus[c] - p0) / dp
            x = min(max(x, 0.0), n_p - 1.000001)
            k = int(x)
            f = x - k
            cur = cur_rows[j, k] * (1.0 - f) + cur_rows[j, k + 1] * f
            u = (socs[j] - cur * dsoc_per_a - shift - v_soc0) / v_step
            if u < 0.0 or u > n_v - 1:
                continue
            kk = min(int(u), n_v - 2)
            ff = u - kk
            cost = fuel[c] + value_next[kk] * (1.0 - ff) + value_next[kk + 1] * ff
            if cost < best:
                best = cost
                arg = c
        out_cost[j] = best
        out_arg[j] = arg


_best_controls = jit.compile(_best_controls)


def solve(params, cycle, *, soc_start: float = 0.60, grid: DpGrid | None = None) -> Trajectory:
    """The minimum-fuel trajectory over ``cycle`` (a ``hybrid_sim.cycles.Cycle``) for parameter set
    ``params``, from ``soc_start`` back to it, with the floor in its summary."""
    from hybrid_sim.analysis.summary import economy

    grid = grid or DpGrid()
    grid.validate()
    t0 = time.perf_counter()
    b = params.battery
    if not (b.soc_min < soc_start < b.soc_max):
        raise ValueError(f"soc_start {soc_start} must lie inside the battery window ({b.soc_min}, {b.soc_max})")
    n_soc = int(math.floor((b.soc_max - b.soc_min) / grid.soc_step)) + 1
    soc_nodes = b.soc_min + grid.soc_step * np.arange(n_soc)
    plant = _Plant(params, grid, soc_nodes)
    t = np.asarray(cycle.time_s, dtype=float)
    v = np.asarray(cycle.speed_mps, dtype=float)
    n_steps = len(t) - 1
    q_c = b.capacity_c
    to_soc = 1.0 / (q_c * b.ocv_v(soc_start))

    steps = []
    for k in range(n_steps):
        dt = t[k + 1] - t[k]
        vm, w_r, t_r = plant.ring_demand(v[k], v[k + 1], dt)
        off = plant.engine_off(vm, w_r, t_r)
        fuel, bus, idx = plant.engine_on(vm, w_r, t_r)
        start_j, stop_j = plant.event_losses_j(w_r)
        steps.append((dt, off, fuel * dt, bus, idx, start_j * to_soc, stop_j * to_soc))

    # forward: from (soc_start, engine off), with the battery's own current at the actual SOC
    soc = np.empty(n_steps + 1)
    soc[0] = soc_start
    on = np.zeros(n_steps, dtype=bool)
    w_out, t_out, bus_out, fuel_out = (np.zeros(n_steps) for _ in range(4))
    e_prev = 0
    starts = 0
    values = _backward(steps, plant, grid, soc_nodes, soc_start)
    bt = plant.bat
    one_cost, one_arg = np.empty(1), np.empty(1, dtype=np.int64)
    for k in range(n_steps):
        dt, off, fuel, bus, idx, ds_start, ds_stop = steps[k]
        s = soc[k]
        nxt = values[k + 1]
        # the battery table's row at this (off-grid) SOC
        u = min(max((s - soc_nodes[0]) / grid.soc_step, 0.0), n_soc - 1.000001)
        r0 = int(u)
        row = (bt.current[r0] * (1.0 - (u - r0)) + bt.current[r0 + 1] * (u - r0))[None, :]
        cost_off = cost_on = math.inf  # the least cost to the end with the engine off / on over the step
        if off is not None:
            _best_controls(np.array([s]), row, bt.p[0], bt.dp, np.zeros(1), np.array([off[0]]), dt / q_c,
                           ds_stop if e_prev == 1 else 0.0, nxt[0], soc_nodes[0], grid.soc_step, one_cost, one_arg)
            if one_arg[0] >= 0:
                cost_off, off_bus, off_speed = float(one_cost[0]), off[0], off[1]
        if fuel.size:
            _best_controls(np.array([s]), row, bt.p[0], bt.dp, fuel, bus, dt / q_c, ds_start if e_prev == 0 else 0.0,
                           nxt[1], soc_nodes[0], grid.soc_step, one_cost, one_arg)
            if one_arg[0] >= 0:
                cost_on, j = float(one_cost[0]), int(one_arg[0])
        if cost_off == cost_on == math.inf:
            raise ValueError(f"the cycle cannot be driven at t = {t[k]:.0f} s (demand beyond the plant's limits)")
        running = cost_on < cost_off
        pb = float(bus[j]) if running else off_bus
        bus_out[k] = pb
        i_now = b.current_a(s, pb)  # the battery's own current at the actual SOC
        soc[k + 1] = s - i_now * dt / q_c
        if running:
            on[k] = True
            w_out[k], t_out[k] = plant.W[idx[j]], plant.T[idx[j]]
            fuel_out[k] = fuel[j]
            if e_prev == 0:
                starts += 1
                soc[k + 1] -= ds_start
            e_prev = 1
        else:
            w_out[k] = off_speed  # the unfuelled engine's speed
            if e_prev == 1:
                soc[k + 1] -= ds_stop
            e_prev = 0
    runtime = time.perf_counter() - t0
    fuel_raw = float(fuel_out.sum())
    # the DP's marginal cost of stored energy at the start, g per unit SOC (central difference)
    j0 = values[0][0]
    k0 = int(round((soc_start - b.soc_min) / grid.soc_step))
    k0 = min(max(k0, 1), n_soc - 2)
    marginal = float(-(j0[k0 + 1] - j0[k0 - 1]) / (2.0 * grid.soc_step))
    fuel_g = fuel_raw + marginal * (soc[-1] - soc_start)
    dist = cycle.distance_m
    l_per_100km, mpg = economy(params, fuel_g, dist)
    summary = {
        "vehicle": params.name, "cycle": cycle.name, "fuel_g": fuel_g, "fuel_g_uncorrected": fuel_raw,
        "fuel_l_per_100km": l_per_100km, "mpg_us": mpg,
        "distance_m": dist, "soc_start": float(soc_start), "soc_end": float(soc[-1]),
        "marginal_g_per_soc": marginal, "engine_starts": int(starts), "engine_on_s": float(np.sum(np.diff(t)[on])),
        "start_loss_j": float(plant.start_loss_j[0]), "stop_loss_j": float(plant.stop_loss_j[0]), "runtime_s": runtime,
        "grid": {**asdict(grid), "n_soc": n_soc, "step_s": float(np.median(np.diff(t)))},
    }
    per_step = {"engine_on": on.astype(float), "engine_speed_rad_s": w_out, "engine_torque_nm": t_out,
                "bus_power_w": bus_out, "fuel_g": fuel_out}  # over the step from each sample: the last row 0
    return Trajectory(summary, {"t_s": t, "speed_mps": v, "soc": soc, **{k: np.append(x, 0.0) for k, x in per_step.items()}})


def _backward(steps, plant, grid, soc_nodes, soc_start) -> list[np.ndarray]:
    """Value functions (g to the end) at every sample: ``out[k][e]`` over the SOC nodes, e = 0
    engine off, 1 engine on when the step into sample k ended."""
    b = plant.p.battery
    q_c = b.capacity_c
    n_soc = len(soc_nodes)
    bt = plant.bat
    terminal = grid.end_soc_weight_g * np.abs(soc_nodes - soc_start)
    value = np.stack([terminal, terminal])
    out = [value]
    c_off, c_stop, c_run, c_start = (np.empty(n_soc) for _ in range(4))
    arg = np.empty(n_soc, dtype=np.int64)
    for k in range(len(steps) - 1, -1, -1):
        dt, off, fuel, bus, _, ds_start, ds_stop = steps[k]
        off_controls = (np.zeros(1), np.array([off[0]])) if off is not None else (np.zeros(0), np.zeros(0))
        # each: its cost, the controls' fuel and bus power, the SOC a stop or start takes on top, the
        # engine after the step (0 off, 1 on)
        cases = ((c_off, off_controls, 0.0, 0), (c_stop, off_controls, ds_stop, 0),
                 (c_run, (fuel, bus), 0.0, 1), (c_start, (fuel, bus), ds_start, 1))
        for cost, (fuel_c, bus_c), shift, after in cases:
            cost[:] = _INFEASIBLE
            if fuel_c.size:
                _best_controls(soc_nodes, bt.current, bt.p[0], bt.dp, fuel_c, bus_c, dt / q_c, shift,
                               value[after], soc_nodes[0], grid.soc_step, cost, arg)
        value = np.stack([np.minimum(c_off, c_start), np.minimum(c_stop, c_run)])
        out.append(value)
    out.reverse()
    return out

"""The plant's component functions tabulated once per solve on a grid of their own arguments (for
ECMS and the dynamic programme), from the component methods themselves, never from copies of their
constants; bilinear in two arguments, linear in one.
"""

from __future__ import annotations

import numpy as np


def on_grid(fn, *axes: np.ndarray) -> np.ndarray:
    """``fn`` evaluated at every point of the grid spanned by ``axes`` (scalar calls, once)."""
    mesh = np.meshgrid(*axes, indexing="ij")
    flat = [m.ravel() for m in mesh]
    out = np.fromiter((fn(*map(float, args)) for args in zip(*flat)), dtype=float, count=flat[0].size)
    return out.reshape(mesh[0].shape)


class GridTable:
    """Bilinear interpolation on a uniform grid (held at the edges): the table of ``fn`` over
    x ∈ [x0, x1], y ∈ [y0, y1]; ``fn`` takes the whole grid at once (a component function whose
    array path gives its scalar calls' floats: the fuel and machine power maps, kernel.map2_many)."""

    def __init__(self, fn, x: np.ndarray, y: np.ndarray) -> None:
        self.values = np.asarray(fn(*np.meshgrid(x, y, indexing="ij")), dtype=float)
        self.x0, self.dx, self.nx = float(x[0]), float(x[1] - x[0]), len(x)
        self.y0, self.dy, self.ny = float(y[0]), float(y[1] - y[0]), len(y)

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        u = np.clip((np.asarray(x, float) - self.x0) / self.dx, 0.0, self.nx - 1.000001)
        v = np.clip((np.asarray(y, float) - self.y0) / self.dy, 0.0, self.ny - 1.000001)
        i, j = u.astype(np.int64), v.astype(np.int64)
        fu, fv = u - i, v - j
        t = self.values
        return ((t[i, j] * (1.0 - fv) + t[i, j + 1] * fv) * (1.0 - fu)
                + (t[i + 1, j] * (1.0 - fv) + t[i + 1, j + 1] * fv) * fu)


class MachineTable:
    """Electric power P_e(ω, T) and the torque envelope of one machine, on arrays."""

    def __init__(self, machine, margin: float, n_speed: int = 241, n_torque: int = 241) -> None:
        w = np.linspace(-machine.max_speed_rad_s, machine.max_speed_rad_s, n_speed)
        t = np.linspace(-machine.max_torque_nm, machine.max_torque_nm, n_torque)
        self.power = GridTable(machine.electric_power_w, w, t)
        wl = np.linspace(-machine.max_speed_rad_s, machine.max_speed_rad_s, 4001)
        lim = np.array([machine.torque_limits_nm(float(x)) for x in wl])
        # the envelope × margin, tabulated: speeds rad/s, lower and upper torque N·m
        self.limit_speeds, self.limit_lower_nm, self.limit_upper_nm = wl, lim[:, 0] * margin, lim[:, 1] * margin

    def electric_power_w(self, omega: np.ndarray, torque: np.ndarray) -> np.ndarray:
        return self.power(*np.broadcast_arrays(omega, torque))

    def torque_limits_nm(self, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return (np.interp(omega, self.limit_speeds, self.limit_lower_nm),
                np.interp(omega, self.limit_speeds, self.limit_upper_nm))


def engine_fuel_table(engine, n_speed: int = 81, n_torque: int = 81) -> GridTable:
    """Fuel power P_f(ω, T), W, of the engine over its running speeds and up to its full load."""
    w_lo = max(engine.min_running_speed_rad_s, engine.firing_speed_rad_s)
    t_full = max(engine.max_torque_nm(float(x)) for x in np.linspace(w_lo, engine.max_speed_rad_s, 801))
    w = np.linspace(w_lo, engine.max_speed_rad_s, n_speed)
    return GridTable(engine.fuel_power_w, w, np.linspace(0.0, float(t_full), n_torque))


class BatteryTable:
    """Battery current I(SOC node, terminal power) for the SOC nodes of the DP grid."""

    def __init__(self, battery, soc_nodes: np.ndarray, p_min_w: float, p_max_w: float, n_power: int = 801) -> None:
        self.p = np.linspace(p_min_w, p_max_w, n_power)
        self.dp = self.p[1] - self.p[0]
        self.current = on_grid(battery.current_a, soc_nodes, self.p)  # (n_soc, n_power)
